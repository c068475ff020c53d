"""The planner's phases (:mod:`conegrasp.plan`'s docstring, steps 1–6) as one run object."""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import InputError
from ..numerics import RateProgress
from ..plan_candidates import (antipodal_candidates, contact_distance, fingertip_candidates,
                               hand_body, jaw_candidate)
from .options import (FINAL_PROOF_FACTOR, PHASES, REFINE_ANGLE_DEG, REFINE_GROW,
                      REFINE_SCALE, REFINE_SHIFT_REL, REFINE_SHRINK, REFINE_TOP, REFINE_TRIALS,
                      SCREENED_STEPS)
from .scoring import Runner, fast_screening, nguyen_radius, screen_fast

RHO_SCORES = ["zeta0", "mu_min", "rho_s"]
"""The scores of a grasp whose ρ^S is proven (as the batch computes them)."""

NGUYEN_POOL = 2
"""Two pads: the Nguyen radius (:func:`~conegrasp.plan.scoring.nguyen_radius`) orders the ρ^S
phase's candidates; it is computed for the best ``NGUYEN_POOL`` × ``rho_candidates`` by
``screen_score`` and as many by the absolute predictor (the relative objective's screen_score
under-rates long grasps: a cylinder's end pinches)."""

NGUYEN_SHARE = 0.3
"""The share of the ρ^S phase's time the Nguyen radii of its candidates may take."""

NGUYEN_TRIALS = 2
"""Two pads: a refinement step's perturbations whose Nguyen radius is computed (the best by
the screening's predictor); the climb keeps a step whose Nguyen radius is larger."""

RHO_START_MARGIN = 1.25
"""ρ^S's growing ρ^U starts at this × the row's known or predicted ρ^S (one run of Algorithm 2
instead of three or four from the default start when the prediction holds)."""


def objective_value(row, relative: bool = False) -> tuple[float | None, str | None]:
    """``plan_score``: the proven lower end when the proof ran, else ρ^S (None: not scored);
    over the grasp's L (``quality_length``) when ``relative``."""
    if row.get("rho_s") is None:
        return None, None
    L = float(row["quality_length"]) if relative else 1.0
    if row.get("rho_s_certified") is not None:
        return float(row["rho_s_certified"]) / L, "proven"
    return float(row["rho_s"]) / L, "estimate"


def sort_key(row):
    """Rows with a ``plan_score`` first, largest first; then by ``screen_score``; then id."""
    ps = row.get("plan_score")
    rs = row.get("screen_score")
    return (0 if ps is not None else 1, -(ps if ps is not None else 0.0),
            -(rs if rs is not None else -math.inf), row["grasp"])


def diverse(rows: list, n: int, dmin: float) -> list:
    """Greedily the first ``n`` of ``rows`` (in order) no two within ``dmin`` in contact distance."""
    out = []
    for r in rows:
        if len(out) >= n:
            break
        p = np.asarray(r["contact_positions"], float)
        if all(contact_distance(p, np.asarray(q["contact_positions"], float)) >= dmin for q in out):
            out.append(r)
    return out


def _gain(row, best, relative: bool) -> bool:
    """Does ``row`` score a larger objective than ``best``?"""
    return (objective_value(row, relative)[0] or 0.0) > (objective_value(best, relative)[0] or 0.0)


def _estimate(row, relative: bool) -> float:
    """ρ^S's estimate ``rho_s`` (over L when ``relative``; 0 when not scored)."""
    if row.get("rho_s") is None:
        return 0.0
    return float(row["rho_s"]) / (float(row["quality_length"]) if relative else 1.0)


def _proxy(row, cap: float, relative: bool) -> float:
    """The screening's predictor of ρ^S: ``rank_score`` × ``quality_length`` capped by the
    contacts' regular radius and ρ^U (over L when ``relative``; −inf when not scored)."""
    if row.get("rank_score") is None or row.get("rho_upper_regular") is None:
        return -math.inf
    L = float(row["quality_length"])
    q = min(float(row["rank_score"]) * L, float(row["rho_upper_regular"]), cap)
    return q / L if relative else q


def _scored_fc(row) -> bool:
    return row["status"] == "scored" and row["force_closure"] is True


class PlanRun:
    """One run of the planner on an object with checked, resolved options.

    ``execute()`` returns the final rows (ranked, not yet numbered); the counts of each phase
    are attributes (``cands``, ``screened``, ``fc``, ``rho_rows``, ``steps``, ``cut``,
    ``tried``).
    """

    def __init__(self, obj, opts, t0: float, progress: bool):
        self.obj, self.opts, self.progress = obj, opts, progress
        self.deadline = t0 + opts.time_limit
        self.rng = np.random.default_rng(opts.seed)
        self.tried: dict = {}
        self.cands, self.screened, self.fc, self.rho_rows = [], [], [], []
        self.steps, self.cut, self.next_id = 0, False, 0
        self.phase_times: dict = {}
        self.runner = Runner(opts.workers)
        self.base = {"object": obj.spec, "units": obj.units, "contact": opts.contact,
                     "mu": opts.mu, "mu_s": opts.mu_s, "rho_cap": _rho_cap(opts),
                     "rho_start": 0.01 * obj.diag, "rho_method": opts.rho_method}

    # -- helpers -------------------------------------------------------------------------------
    def _tasks(self, cands: list, scores, certify_time: float, chunk: int = 1) -> list:
        return [{**self.base, "cands": cands[i:i + chunk], "scores": list(scores),
                 "certify_time": certify_time} for i in range(0, len(cands), chunk)]

    def _rho_tasks(self, rows: list, certify_time: float, like=None) -> list:
        """Tasks of ρ^S (with its proof when ``certify_time`` > 0) for the rows' candidates
        (or the candidates ``like`` gives, row by row), each starting its growing ρ^U
        (:func:`conegrasp.problem2.growing_problem2`) at :data:`RHO_START_MARGIN` × what is
        known of the row's ρ^S: its estimate, else the screening's predictor; within the
        default start and the cap."""
        out = []
        for k, r in enumerate(rows):
            cand = r["candidate"] if like is None else like[k]
            task = self._tasks([cand], RHO_SCORES, certify_time)[0]
            guess = r.get("rho_s")
            if guess is None:
                guess = _proxy(r, self.base["rho_cap"], False)
            if guess is not None and math.isfinite(guess) and guess > 0:
                task["rho_start"] = min(max(RHO_START_MARGIN * float(guess),
                                            self.base["rho_start"]), self.base["rho_cap"])
            out.append(task)
        return out

    def _map(self, label: str, tasks: list, deadline: float) -> list:
        bar = RateProgress(f"plan: {label}", len(tasks), self.progress)
        rows, cut = self.runner.map(tasks, deadline, bar)
        bar.update(0, force=True)
        self.cut = self.cut or cut
        return rows

    def phase_end(self, k: int) -> float:
        """The end of phase k (0 candidates, 1 screening, 2 ρ^S, 3 refinement) starting now:
        its share :data:`PHASES` of the time left."""
        now = time.perf_counter()
        return now + PHASES[k] * max(0.0, self.deadline - now)

    def tried_text(self) -> str:
        if not self.tried:
            return "nothing sampled"
        return ", ".join(f"{k} {v}" for k, v in self.tried.items())

    # -- the phases ----------------------------------------------------------------------------
    def execute(self) -> list:
        t = time.perf_counter()

        def lap(name):
            nonlocal t
            now = time.perf_counter()
            self.phase_times[name] = now - t
            t = now

        self.candidates()
        lap("candidates")
        self.runner.start({**self.base, "cands": [], "scores": ["zeta0"], "certify_time": 0.0})
        try:
            self.screening()
            lap("screening")
            self.rho_rows = self._map("rho_s", self._rho_tasks(self.choose(),
                                                               self.opts.certify_time),
                                      self.phase_end(2))
            for r in self.rho_rows:
                r["stage"] = "rho_s"
            lap("rho_s")
            refined = self.refine()
            lap("refine")
            final = self.rescore_fast(self.select(refined))
            final = self.final_proofs(final)
            lap("final")
            return final
        finally:
            self.runner.close()

    def candidates(self) -> None:
        """Step 1: the candidates (at most ``n_candidates``, until the first phase's end)."""
        gen = fingertip_candidates if self.opts.fingers else antipodal_candidates
        end = self.phase_end(0)
        self.cands = gen(self.obj, self.opts, self.rng, end, self.tried)
        for k, cand in enumerate(self.cands):
            cand["id"] = k
        self.next_id = len(self.cands)
        self.cut = (time.perf_counter() >= end
                    and len(self.cands) < self.opts.n_candidates)
        if not self.cands:
            raise InputError("object", f"no grasp found: no candidate ({self.tried_text()})")

    def screening(self) -> None:
        """Step 2: the fast fixed-contact scores; the force-closure candidates into ``fc``."""
        opts, cands = self.opts, self.cands
        bar = RateProgress("plan: screening", len(cands), self.progress)
        end = self.phase_end(1)
        if fast_screening(opts):
            chunk = 256
            for i in range(0, len(cands), chunk):
                if time.perf_counter() >= end:
                    self.cut = True
                    break
                rows = screen_fast(self.obj.surface, cands[i:i + chunk], opts.contact, opts.mu,
                                   opts.mu_s)
                self.screened.extend(rows)
                bar.update(len(rows))
        else:
            rows, cut = self.runner.map(self._tasks(cands, ["zeta0"], 0.0, chunk=16), end, bar)
            self.screened = rows
            self.cut = self.cut or cut
        bar.update(0, force=True)
        self.fc = [r for r in self.screened if _scored_fc(r)]
        for r in self.fc:
            if r.get("screen_score") is not None:
                # ρ^S is at most the cap ρ^U (as the batch computes it); in units of the
                # grasp's L with the relative objective
                q = min(float(r["screen_score"]), self.base["rho_cap"])
                r["screen_score"] = q / float(r["quality_length"]) if opts.relative else q
        if not self.fc:
            raise InputError("object", f"no grasp found: {len(cands)} candidates, "
                             f"{len(self.screened)} screened, none force-closure "
                             f"({self.tried_text()})")

    def choose(self) -> list:
        """Step 3's candidates: by ``screen_score`` (two pads: by the Nguyen radius of the best
        by the screening, :meth:`rank_by_nguyen`, then the others by ``screen_score``), the
        first ``n`` mutually distant ones first (so that ``n`` diverse grasps are proven), then
        the others in order."""
        fc = self.fc
        fc.sort(key=sort_key)
        if self.nguyen:
            fc = self.rank_by_nguyen(fc)
        first = diverse(fc, self.opts.n, self.opts.diversity)
        ids = {r["grasp"] for r in first}
        return (first + [r for r in fc if r["grasp"] not in ids])[:self.opts.rho_candidates]

    @property
    def nguyen(self) -> bool:
        """Two soft pads with friction: Nguyen radii rank the candidates and the climbs."""
        o = self.opts
        return o.fingers is None and o.contact == "SFCe" and o.mu > 0 and (o.mu_s or 0) > 0

    def nguyen_value(self, row) -> tuple:
        """A two-pad row's value for the ρ^S phase's order and the climbs: its Nguyen radius
        (over L when relative; computed once, kept on its candidate), then the screening's
        predictor."""
        cand = row["candidate"]
        if "rho_nguyen" not in cand:
            o = self.opts
            cand["rho_nguyen"] = nguyen_radius(self.obj.surface, cand, o.contact, o.mu, o.mu_s,
                                               self.obj.units, self.base["rho_cap"])
        rn = cand["rho_nguyen"]
        row["rho_nguyen"] = rn
        L = float(row["quality_length"]) if self.opts.relative else 1.0
        return (-math.inf if rn is None else rn / L,
                _proxy(row, self.base["rho_cap"], self.opts.relative))

    def rank_by_nguyen(self, fc: list) -> list:
        """``fc`` (by ``screen_score``) with the best :data:`NGUYEN_POOL` × ``rho_candidates``
        by it, and as many by the absolute predictor (the two orders interleaved), first, by
        their Nguyen radius (:meth:`nguyen_value`), within :data:`NGUYEN_SHARE` of the ρ^S
        phase's time."""
        m = NGUYEN_POOL * self.opts.rho_candidates
        by_abs = sorted(fc, key=lambda r: (-_proxy(r, self.base["rho_cap"], False), r["grasp"]))
        pool, seen = [], set()
        # the two orders interleaved, so that a time cut leaves some of both
        for r in (r for pair in zip(fc[:m], by_abs[:m]) for r in pair):
            if r["grasp"] not in seen:
                seen.add(r["grasp"])
                pool.append(r)
        now = time.perf_counter()
        end = now + NGUYEN_SHARE * PHASES[2] * max(0.0, self.deadline - now)
        bar = RateProgress("plan: Nguyen radii", len(pool), self.progress)
        valued = []
        for r in pool:
            if time.perf_counter() >= end:
                self.cut = True
                break
            valued.append((self.nguyen_value(r), r))
            bar.update(1)
        bar.update(0, force=True)
        valued.sort(key=lambda vr: (-vr[0][0], -vr[0][1], vr[1]["grasp"]))
        ids = {r["grasp"] for _, r in valued}
        return [r for _, r in valued] + [r for r in fc if r["grasp"] not in ids]

    def refine(self) -> list:
        """Step 4: hill climbs from the best ρ^S rows (:meth:`climb`), then the end of each
        climb scored with ρ^S and its proof; with ``fill_time`` climbs and proofs again from
        the best proven rows while the time allows. The proven rows that improved on their
        start."""
        opts, rel = self.opts, self.opts.relative
        cur = sorted([r for r in self.rho_rows if _scored_fc(r)],
                     key=lambda r: -(objective_value(r, rel)[0] or 0.0))[:REFINE_TOP]
        if not cur or opts.refine_steps == 0:
            return []
        out = {}
        while True:
            ends = self.climb(cur)
            redo = [(k, r) for k, r in ends.items() if r is not cur[k]]
            # a climb on ρ^S's estimate without a proof asked for has its answer already
            done = opts.certify_time <= 0
            scored = [r for _, r in redo if done and r.get("rho_s") is not None]
            todo = [r for _, r in redo if not (done and r.get("rho_s") is not None)]
            if todo:
                scored += self._map("refine proofs", self._rho_tasks(todo, opts.certify_time),
                                    self.deadline)
            by_id = {r["grasp"]: r for r in scored}
            for k, r in redo:
                row = by_id.get(r["grasp"])
                if row is not None and _scored_fc(row) and _gain(row, cur[k], rel):
                    row["stage"] = "refined"
                    cur[k] = out[k] = row
            if not opts.fill_time or time.perf_counter() >= self.deadline - self.reserve(cur):
                break
        return list(out.values())

    def climb(self, tops: list) -> dict:
        """Hill climbs from ``tops``, rounds of one step per worker per grasp (:meth:`step`),
        each step scored by ρ^S's estimate (no proof: several times cheaper) and kept when
        the estimate (over L with the relative objective) is larger; each step's scale grows
        after a gain and shrinks after none. ``refine_steps`` rounds (by the refinement's
        share of the time), and with ``fill_time`` more, for the leading grasp alone, until
        the time left is what proving the climbs' ends and the final proofs take
        (:meth:`reserve`). The end of each climb, by index."""
        opts, rel = self.opts, self.opts.relative
        if fast_screening(opts):
            return self.climb_screened(tops)
        best, scale = dict(enumerate(tops)), dict.fromkeys(range(len(tops)), 1.0)
        per_round = max(1, self.runner.workers)
        rounds = max(1, math.ceil(opts.refine_steps / per_round))
        bar = RateProgress("plan: refine", rounds * per_round * len(best), self.progress)
        end, tried, done = self.phase_end(3), {}, 0
        while done < rounds or opts.fill_time:
            if opts.fill_time:
                end = self.deadline - self.reserve(tops)
            if time.perf_counter() >= end:
                self.cut = self.cut or done < rounds
                break
            done += 1
            tasks, owner = [], {}
            # past the steps asked for, the time left goes to the leading grasp alone
            leader = max(best, key=lambda k: (_estimate(best[k], rel), -k))
            for k, r in best.items():
                for _ in range(per_round if done <= rounds or k == leader else 0):
                    cand = self.step(r, scale[k], tried)
                    if cand is None:
                        bar.update(1)
                        scale[k] = max(REFINE_SCALE[0], scale[k] * REFINE_SHRINK)
                        continue
                    tasks += self._rho_tasks([r], 0.0, like=[cand])
                    owner[cand["id"]] = k
            rows, c = self.runner.map(tasks, end, bar)
            self.cut = self.cut or (c and done <= rounds)
            self.steps += len(rows)
            gained = set()
            for row in rows:
                k = owner[row["grasp"]]
                if _scored_fc(row) and _estimate(row, rel) > _estimate(best[k], rel):
                    best[k] = row
                    gained.add(k)
            for k in set(owner.values()):
                scale[k] = (min(REFINE_SCALE[1], scale[k] * REFINE_GROW) if k in gained
                            else max(REFINE_SCALE[0], scale[k] * REFINE_SHRINK))
        bar.update(0, force=True)
        return best

    def climb_screened(self, tops: list) -> dict:
        """:meth:`climb` for two pads: each step (:meth:`step`, the best of
        :data:`REFINE_TRIALS` perturbations by the fast screening) kept when its
        ``screen_score`` (capped by ρ^U; over L with the relative objective) is larger;
        :data:`SCREENED_STEPS` × ``refine_steps`` steps per grasp (the screening costs
        milliseconds, a step's pad closings a few hundredths of a second) within the
        refinement's share of the time. The end of each climb, by index."""
        opts, rel = self.opts, self.opts.relative
        best, scale = dict(enumerate(tops)), dict.fromkeys(range(len(tops)), 1.0)
        end = self.phase_end(3)
        if opts.fill_time:
            end = min(end, self.deadline - self.reserve(tops))
        tried = {}
        bar = RateProgress("plan: refine", SCREENED_STEPS * opts.refine_steps * len(best),
                           self.progress)
        for _ in range(SCREENED_STEPS * opts.refine_steps):
            for k in best:
                if time.perf_counter() >= end:
                    bar.update(0, force=True)
                    return best
                row = self.step(best[k], scale[k], tried, row_out=True)
                bar.update(1)
                self.steps += 1
                if row is not None and self.climb_value(row) > self.climb_value(best[k]):
                    best[k] = row
                    scale[k] = min(REFINE_SCALE[1], scale[k] * REFINE_GROW)
                else:
                    scale[k] = max(REFINE_SCALE[0], scale[k] * REFINE_SHRINK)
        bar.update(0, force=True)
        return best

    def climb_value(self, row) -> tuple:
        """What a screened climb maximises: the Nguyen radius (two soft pads), else the
        screening's predictor."""
        if self.nguyen:
            return self.nguyen_value(row)
        return (_proxy(row, self.base["rho_cap"], self.opts.relative),)

    def reserve(self, tops: list) -> float:
        """Seconds kept back from the climbs: a proof of each climb's end, and the final
        proofs of those whose proof stopped at its time limit (their count estimated from
        ``tops``), within the final phase's share of the time left."""
        redo = sum("time limit" in str(r.get("rho_s_certificate") or "") for r in tops)
        need = self.opts.certify_time * (len(tops) + FINAL_PROOF_FACTOR * redo)
        return min(need, (1.0 - PHASES[3]) * max(0.0, self.deadline - time.perf_counter()))

    def step(self, row: dict, scale: float, tried: dict, row_out: bool = False):
        """A refinement step from a row, numbered as a new candidate: one perturbation
        (:meth:`perturb`), or for two pads with the fast screening the best by the screening's
        predictor of :data:`REFINE_TRIALS` (its screening row when ``row_out``); None if none
        is feasible (or force-closure, screened)."""
        opts = self.opts
        trials = REFINE_TRIALS if fast_screening(opts) else 1
        cands = [self.perturb(row["candidate"], tried, scale) for _ in range(trials)]
        cands = [c for c in cands if c is not None]
        if not cands:
            return None
        top = None
        if fast_screening(opts):
            for c in cands:
                c["id"] = -1
            rows = screen_fast(self.obj.surface, cands, opts.contact, opts.mu, opts.mu_s)
            fc = [r for r in rows if r["force_closure"] and r["screen_score"] is not None]
            if not fc:
                return None
            fc.sort(key=lambda r: -_proxy(r, self.base["rho_cap"], opts.relative))
            top = (max(fc[:NGUYEN_TRIALS], key=self.nguyen_value) if self.nguyen else fc[0])
            cands = [top["candidate"]]
        cand = cands[0]
        cand["id"] = self.next_id
        self.next_id += 1
        if row_out and top is not None:
            top["grasp"] = cand["id"]
            return top
        return cand

    def perturb(self, cand: dict, tried: dict, scale: float = 1.0) -> dict | None:
        """A local-search step from a candidate (step 4), its size ``scale`` × the defaults;
        None if infeasible."""
        obj, opts, rng = self.obj, self.opts, self.rng
        sigma = scale * REFINE_SHIFT_REL * obj.diag
        if opts.fingers is None:
            from scipy.spatial.transform import Rotation

            T = np.asarray(cand["pose"], float).reshape(4, 4)
            centre = np.asarray(cand["positions"], float).mean(axis=0)
            w = rng.standard_normal(3) * math.radians(scale * REFINE_ANGLE_DEG)
            R = Rotation.from_rotvec(w).as_matrix()
            T2 = np.eye(4)
            T2[:3, :3] = R @ T[:3, :3]
            T2[:3, 3] = centre + R @ (T[:3, 3] - centre) + sigma * rng.standard_normal(3)
            return jaw_candidate(obj, opts.gripper, hand_body(opts.gripper), T2, tried)
        out = []
        for i, (p, nrm) in enumerate(zip(cand["positions"], cand["normals"])):
            nrm = np.asarray(nrm, float)
            d = sigma * rng.standard_normal(3)
            d -= (d @ nrm) * nrm
            try:
                out.append(obj.surface.snap(np.asarray(p) + d, where=f"contacts[{i}]"))
            except InputError:
                return None
        return {"positions": [q[0].tolist() for q in out], "normals": [q[1].tolist() for q in out],
                "faces": list(cand["faces"]), "torsion_scale": list(cand["torsion_scale"]),
                "fraction": None, "pose": None, "width": None}

    def select(self, refined: list) -> list:
        """Step 5: every scored force-closure row by ``plan_score``, diverse, the best ``n``."""
        by_id = {r["grasp"]: r for r in self.fc}
        for r in self.rho_rows + refined:
            by_id[r["grasp"]] = r
        pool = [r for r in by_id.values() if _scored_fc(r)]
        for r in pool:
            r.setdefault("stage", "screened")
            r["plan_score"], r["plan_score_source"] = objective_value(r, self.opts.relative)
        pool.sort(key=sort_key)
        return diverse(pool, self.opts.n, self.opts.diversity)

    def rescore_fast(self, final: list) -> list:
        """Rows of the fast screening among the returned grasps, scored again by the oracle
        (``zeta0``, ``mu_min``, ``quality_normalized`` as the batch computes them), so that
        every returned row carries the batch's values; their plan keys are kept."""
        redo = [r for r in final if r.get("stage_scores") == "fast"]
        if not redo:
            return final
        tasks = self._tasks([r["candidate"] for r in redo], ["zeta0", "mu_min"], 0.0)
        rows, _ = self.runner.map(tasks, math.inf, RateProgress("plan: rescore", len(tasks), False))
        new = {r["grasp"]: r for r in rows}
        out = []
        for r in final:
            n = new.get(r["grasp"])
            if r.get("stage_scores") == "fast" and n is not None and n["status"] == "scored":
                for k in ("stage", "plan_score", "plan_score_source"):
                    n[k] = r.get(k)
                r = n
            out.append(r)
        return out

    def final_proofs(self, final: list) -> list:
        """Step 6: the returned grasps whose proof stopped at its time limit, proven again
        with :data:`FINAL_PROOF_FACTOR` × the proof budget; a new row kept when it proves
        more. Re-sorted."""
        opts, rel = self.opts, self.opts.relative
        redo = [r for r in final if "time limit" in str(r.get("rho_s_certificate") or "")]
        if not redo or opts.certify_time <= 0 or time.perf_counter() >= self.deadline:
            return final
        rows = self._map("final proofs",
                         self._rho_tasks(redo, FINAL_PROOF_FACTOR * opts.certify_time),
                         self.deadline)
        new = {r["grasp"]: r for r in rows if _scored_fc(r)}
        out = []
        for r in final:
            n = new.get(r["grasp"])
            if n is not None and _gain(n, r, rel):
                n["stage"] = r["stage"]
                n["plan_score"], n["plan_score_source"] = objective_value(n, rel)
                r = n
            out.append(r)
        out.sort(key=sort_key)
        return out


def _rho_cap(opts) -> float:
    """The ρ^U cap of the ρ^S searches: ``opts.rho_upper``, else none (inf: each grasp's
    regular radius, :func:`conegrasp.problem2.rho_upper_cap`)."""
    return math.inf if opts.rho_upper is None else float(opts.rho_upper)
