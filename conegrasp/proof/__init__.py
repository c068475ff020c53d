"""Proofs of force-closure over whole regions: branch and bound over products of pieces.

:func:`certify_regions` answers Problem 1 *with a proof* at one radius ρ: every region R_i
is covered by flat convex pieces (:mod:`.pieces`); for each product of one piece per contact
a certificate is sought —

1. for two contacts with friction, one of them soft, Nguyen's geometric condition
   (:mod:`.nguyen`: the segment between the contacts inside both cones at every placement);
2. otherwise, or where that fails, the affine-force-policy SOCP of :mod:`.affine` (contact
   forces that adapt linearly to the placement realise 12 wrenches around the origin with an
   error bound below the inradius).

A product that neither proves is tested at its centre placement by the certified
fixed-contact oracle: a verified not-force-closure there is a **witness** (the placement lies
in the regions: the answer is "not force-closure", proven); an undecided centre (ζ* = 0
within the band, as where contacts can merge into an antipodal pair) makes the answer
**undecided** (a plateau counts as unsafe); otherwise the piece that contributes most to the
error bound is split in two (:func:`.pieces.split`) and both products are queued, the worst
first. The answer is **proven** when every product is; ``time_limit`` and ``max_products``
bound the work (the answer is then undecided, with the reason).

How many-contact grasps are handled: a product is split one piece at a time (the piece the
error bound blames), so the work grows with how close ρ is to ρ^S, not as pieces^m; the
affine policy makes the error second order in the piece size on flat pieces, so few splits
are needed away from ρ^S.

:func:`prove_radius` finds the largest radius it can prove below a given upper end (the
local search's ρ^S or its witness radius), lowering that upper end whenever the branching
meets a witness below it.

Evidence (:meth:`RegionProof.verify`) is re-checked in numpy: each leaf product's Nguyen
margin or (x0, K) with its error bound and residuals, and the witness's twist against the
dual cones at its placement (the oracle's own check).
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, RegionError
from ..grasp import check_kappa, check_rho
from ..cones.models import ContactType
from ..oracle import Oracle
from ..quality import normalization
from . import affine, nguyen, twist
from .pieces import (FaceGroup, PatchPiece, Piece, UnsupportedRegion, rebuild, region_pieces,
                     split)

log = logging.getLogger(__name__)

MIN_PIECE_REL = 1e-4
"""A piece is not split below this fraction of ρ (the product is then undecided)."""

FIRST_GAP = 0.02
""":func:`prove_radius` first tries this fraction below the upper end on plane grasps of three or
more contacts (the twist branching), then bisects upwards."""

TIGHTEN_SHARE = 0.3
"""The tightening attempts above the proven radius get this share of a regular attempt's time."""

MAX_PRODUCTS = 4000
"""Products examined by one :func:`certify_regions` call unless told otherwise."""


@dataclass
class Witness:
    """A verified not-force-closure placement found by the branching."""

    placement: np.ndarray
    normals: np.ndarray
    twist: np.ndarray
    oracle: object
    displacement: float

    def verify(self) -> bool:
        return bool(self.oracle.verify().ok)


@dataclass
class TwistPart:
    """Cells of the twist branching proven on one product of pieces (a superset of the leaf's
    product when the pieces were split later), with that product's translation certificate."""

    pieces: tuple
    cells: list
    translation: object


@dataclass
class RegionProof:
    """The answer of :func:`certify_regions` at one radius.

    Attributes
    ----------
    rho, kappa : float
    status : str
        ``"proven"`` (force-closure at every placement), ``"not force-closure"`` (a
        verified witness), ``"undecided"`` (time, product limit, a plateau or an
        unresolvable piece: counts as unsafe) or ``"unsupported"`` (a region the proof
        cannot cover).
    reason : str
        Why, in words.
    leaves : list
        The proven products: ``("nguyen", pieces, friction)``, ``("twist", pieces, parts)``
        (:class:`TwistPart` s whose cells tile the sphere of rotation axes) or ``("affine",
        certificate, pieces, turn_model)``; :meth:`verify` rebuilds each leaf's program data
        from its pieces' geometry (:func:`.pieces.rebuild`) before re-checking the forces.
    witness : Witness or None
    products, solves : int
        Products examined and SOCPs solved.
    plateau : bool
        A product held a placement that is neither proven nor strictly separating (ζ* = 0):
        the grasp is not safely force-closure at this radius.
    time : float
    """

    rho: float
    kappa: float
    status: str
    reason: str
    leaves: list = field(default_factory=list, repr=False)
    witness: Witness | None = None
    products: int = 0
    solves: int = 0
    time: float = 0.0
    time_limit_hit: bool = False
    twist_parts: list = field(default_factory=list, repr=False)
    plateau: bool = False
    shift: np.ndarray | None = field(default=None, repr=False)
    scale: float = 1.0
    problem: object = field(default=None, repr=False)

    @property
    def proven(self) -> bool:
        return self.status == "proven"

    def verify(self) -> bool:
        """Re-check every leaf's evidence (and the witness) in numpy."""
        if self.status == "not force-closure":
            return self.witness is not None and self.witness.verify()
        if self.status != "proven":
            return True        # nothing is claimed
        for leaf in self.leaves:
            if leaf[0] == "twist":
                if not _verify_twist(self, leaf[2], leaf[1]):
                    return False
                continue
            if leaf[0] == "nguyen":
                _, pcs, mus = leaf
                if not nguyen.margin(pcs[0], pcs[1], mus[0], mus[1]) > nguyen.STRICT:
                    return False
            else:
                cert, prod, model = leaf[1], leaf[2], leaf[3]
                # the program's data re-derived from the pieces' geometry (not taken from the
                # certificate): each piece rebuilt from what defines it, its bounds recomputed
                try:
                    pieces = tuple(rebuild(p) for p in prod)
                except (ValueError, UnsupportedRegion):
                    return False
                if any(q is None for q in pieces):
                    return False
                contacts = _contact_data(self.problem, pieces, self.kappa, self.shift,
                                         self.scale, turn_model=model)
                lays = affine.layout_all(contacts)
                if len(cert.solutions) != len(affine.TARGETS):
                    return False
                errs = [affine.check_solution(contacts, lays, sol.target, sol.x0, sol.K)[0]
                        for sol in cert.solutions]
                if not affine.target_budget([s.target for s in cert.solutions], errs) < \
                        affine.SAFETY:
                    return False
        return True

    def to_dict(self) -> dict:
        """JSON-ready summary (the CLI's ``certificate`` object)."""
        out = {"status": self.status, "reason": self.reason, "rho": self.rho,
               "kappa": self.kappa, "products": self.products, "solves": self.solves,
               "proven_products": len(self.leaves), "time": self.time,
               "time_limit_hit": self.time_limit_hit, "plateau": self.plateau,
               "certificates": {k: sum(1 for leaf in self.leaves if leaf[0] == k)
                                for k in ("nguyen", "twist", "affine")},
               "twist_cells": sum(len(part.cells) for leaf in self.leaves
                                  if leaf[0] == "twist" for part in leaf[2]),
               "verified": self.verify()}
        if self.witness is not None:
            w = self.witness
            out["witness"] = {"contacts": w.placement.tolist(), "normals": w.normals.tolist(),
                              "twist": np.asarray(w.twist).tolist(),
                              "displacement": w.displacement, "verified": w.verify()}
        return out

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (±inf as ``"inf"``/``"-inf"``, as the CLI writes it)."""
        return _json(self.to_dict(), indent)

    def _repr_html_(self) -> str:
        from ..display import html_table

        return html_table("RegionProof", [
            ("status", self.status), ("reason", self.reason), ("ρ", self.rho), ("κ", self.kappa),
            ("products", self.products), ("SOCPs", self.solves), ("time (s)", self.time)])

    def __repr__(self) -> str:
        return (f"RegionProof({self.status}, rho={self.rho:.6g}, kappa={self.kappa:g}, "
                f"{self.products} products, {self.solves} SOCPs, time={self.time:.3g} s)")


def _contains(big, small) -> bool:
    """Does piece ``big`` hold every point of piece ``small`` (same contact)? Flat pieces: the
    same plane, the small polygon inside the big one and its disc inside the big disc; patch
    cells: parameter boxes; face groups: face sets."""
    if big.contact != small.contact:
        return False
    tol = 1e-9
    if isinstance(big, Piece) and isinstance(small, Piece):
        if big.radius == 0.0 and big.disc_radius == 0.0:
            return small.radius == 0.0 and bool(np.allclose(big.origin, small.origin))
        E = big.E
        n = np.cross(E[:, 0], E[:, 1])
        scale = max(1.0, float(np.max(np.abs(big.poly))))
        if small.radius == 0.0 and small.disc_radius == 0.0:
            pts3 = small.origin[None, :]
        else:
            pts3 = small.origin[None, :] + small.poly @ small.E.T
        if np.any(np.abs((pts3 - big.origin) @ n) > tol * scale):
            return False
        q = (pts3 - big.origin) @ E
        P = big.poly
        area = float(np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]))
        P = P if area > 0 else P[::-1]
        for a in range(len(P)):
            e = P[(a + 1) % len(P)] - P[a]
            cross = e[0] * (q[:, 1] - P[a, 1]) - e[1] * (q[:, 0] - P[a, 0])
            if np.any(cross < -tol * scale * max(1.0, float(np.hypot(*e)))):
                return False
        if small.disc_radius > 0:
            dc_s = (small.origin + small.E @ small.disc_center - big.origin) @ E
            return float(np.linalg.norm(dc_s - big.disc_center)) + small.disc_radius <= \
                big.disc_radius * (1 + tol) + tol
        return True
    if isinstance(big, PatchPiece) and isinstance(small, PatchPiece):
        return big.region is small.region and bool(np.all(big.lo <= small.lo) and
                                                     np.all(small.hi <= big.hi))
    if isinstance(big, FaceGroup):
        faces = set(int(f) for f in big.faces)
        if isinstance(small, FaceGroup):
            return big.region is small.region and set(int(f) for f in small.faces) <= faces
        if isinstance(small, Piece):
            local = {int(big.region.faces[f]) for f in faces}
            return small.face in local
    return False


def _verify_twist(proof, parts, leaf_pieces=None) -> bool:
    """A twist leaf: each part's cells re-checked against its rebuilt pieces (which must hold
    the leaf's pieces: cells proven on larger pieces stay proven), and the cells of all parts
    tiling the sphere of rotation axes."""
    cells = []
    for part in parts:
        if leaf_pieces is not None and not all(
                _contains(b, s_) for b, s_ in zip(part.pieces, leaf_pieces)):
            return False
        try:
            pieces = tuple(rebuild(p) for p in part.pieces)
        except (ValueError, UnsupportedRegion):
            return False
        if any(q is None for q in pieces):
            return False
        try:
            tcs = twist.twist_contacts(proof.problem, pieces, proof.kappa, proof.shift,
                                       proof.scale)
        except twist.NotApplicable:
            return False
        if not twist.check_product(tcs, part.cells, part.translation):
            return False
        cells += [cp.cell for cp in part.cells]
    return twist.covers_sphere(cells)


def _contact_data(problem, pieces, kappa, shift, L, turn_model: bool = True):
    """The affine program's view of a product of pieces, in the normalised frame."""
    mu, mu_s = problem.grasp.friction(kappa)
    out = []
    for p in pieces:
        c = problem.grasp.contacts[p.contact]
        m, ms = float(mu[p.contact]), float(mu_s[p.contact]) / L
        ctr = (p.center - shift) / L
        if isinstance(p, PatchPiece) and not turn_model:
            # the normal's turn by the cone's shrink (first order, no linear model)
            eta = 2.0 * math.sin(0.5 * p.normal_dev)
            out.append(affine.ContactData(c.type, m, ms, ctr, p.normal, p.E, p.qradius / L, eta,
                                          M2=p.M2 * L, shrink=eta > 0))
        elif isinstance(p, PatchPiece):
            # scaled parameters q (length units): r = c + E q + e_r, R = I + [W q]× + Q
            r = p.qradius / L
            rho2 = 0.5 * p.normal_dev ** 2 + 0.5 * p.N2 * p.qradius ** 2
            if c.type is not ContactType.FPC and m > 0:
                # a friction force is a vector in space; only its cone turns (world model)
                Nmat = np.cross(p.W, p.normal[:, None], axis=0) * L   # (n̄ × N) × n̄ = N (tangent)
                out.append(affine.ContactData(c.type, m, ms, ctr, p.normal, p.E, r, 0.0,
                                              W=p.W * L, rho2=rho2, M2=p.M2 * L, world=True,
                                              N=Nmat, N2=p.N2 * L * L))
            else:
                out.append(affine.ContactData(c.type, m, ms, ctr, p.normal, p.E, r, 0.0,
                                              W=p.W * L, rho2=rho2, M2=p.M2 * L))
        else:                  # flat pieces, and face groups (3-D displacements, E = I)
            eta = 2.0 * math.sin(0.5 * p.normal_dev)
            out.append(affine.ContactData(c.type, m, ms, ctr, p.normal, p.E, p.radius / L, eta,
                                          shrink=eta > 0))
    return out


def _witness_point(p):
    w = getattr(p, "witness", None)
    return p.center if w is None else w


def _witness_normal(p):
    w = getattr(p, "witness_normal", None)
    return p.normal if w is None else w


def certify_regions(problem, rho: float, kappa: float = 1.0, *, time_limit: float = 60.0,
                    max_products: int = MAX_PRODUCTS, oracle: Oracle | None = None,
                    nguyen_first: bool = True, method: str = "auto",
                    seed: list | None = None) -> RegionProof:
    """Prove force-closure for every placement of the regions of radius ρ (or refute it).

    Parameters
    ----------
    problem : UncertainGrasp
    rho : float
        Radius ρ ≥ 0 of the regions (eq. (11)).
    kappa : float
        Friction reduction rate κ ≥ 1.
    time_limit : float
        Seconds of branching before the answer becomes undecided.
    max_products : int
        Products examined before the answer becomes undecided.
    seed : list of TwistPart, optional
        Cells already proven at a radius ≥ ρ (``RegionProof.twist_parts`` of an earlier
        call; nested regions keep them valid): only the rest of the sphere is branched on.
        Used when the regions are single flat pieces (plane discs).
    method : {"auto", "twist", "affine"}
        The certificate of a product that Nguyen's condition does not prove: the twist
        branching of :mod:`.twist` (``"twist"``: wherever it applies; ``"auto"``: for three
        or more contacts on planes and meshes, the affine policy for two contacts, where it
        is as tight and meets witnesses sooner, and on patch cells of cylinders, tori and
        spheres, where its models of the normal's turn are the tighter), or the affine force
        policy of :mod:`.affine` only (``"affine"``).

    Returns
    -------
    RegionProof
    """
    t0 = time.perf_counter()
    rho = check_rho(rho)
    kappa = check_kappa(kappa)
    shift, L = normalization(problem.grasp)
    oracle = oracle or Oracle(value=False)
    out = RegionProof(rho, kappa, "undecided", "", shift=shift, scale=L, problem=problem)
    try:
        regions = problem.regions(rho)
        cover = [region_pieces(i, reg) for i, reg in enumerate(regions)]
    except UnsupportedRegion as exc:
        out.status, out.reason = "unsupported", str(exc)
        return out
    except (RegionError, InputError) as exc:
        out.status, out.reason = "unsupported", str(exc)
        return out
    g = problem.grasp
    mu, mu_s = g.friction(kappa)
    use_nguyen = nguyen_first and nguyen.applicable(g.types, mu, mu_s)
    use_twist = method in ("auto", "twist")
    r0 = g.positions
    counter = itertools.count()
    n_prod = math.prod(len(c) for c in cover)
    if n_prod > max_products:
        out.status = "undecided"
        out.reason = (f"{n_prod} products of the regions' pieces exceed the product limit "
                      f"{max_products}")
        out.time = time.perf_counter() - t0
        return out
    single = n_prod == 1 and all(isinstance(c[0], Piece) for c in cover)
    start = None
    if seed and single:
        start = (twist.complement([cp.cell for part in seed for cp in part.cells]), list(seed))
    heap = [(-math.inf, next(counter), tuple(prod), start)
            for prod in itertools.product(*cover)]
    heapq.heapify(heap)
    deadline = t0 + time_limit
    plateau = ""

    def test_witness(P, N):
        """The certified oracle at a placement (world units): a verified witness stops."""
        res = oracle.test(g.placed(P, N, trusted=True), kappa)
        if res.force_closure is False and res.verify().ok:
            disp = float(np.max(np.linalg.norm(P - r0, axis=1)))
            out.witness = Witness(P, N, res.twist, res, disp)
            return True
        return False

    while heap:
        if time.perf_counter() > deadline:
            out.reason, out.time_limit_hit = f"time limit {time_limit:g} s", True
            break
        if out.products >= max_products:
            out.reason = f"product limit {max_products}"
            break
        _, _, prod, tstate = heapq.heappop(heap)
        out.products += 1
        if use_nguyen and nguyen.proves(prod[0], prod[1], float(mu[0]), float(mu[1])):
            out.leaves.append(("nguyen", prod, (float(mu[0]), float(mu[1]))))
            continue
        blame, err = None, math.inf
        tcs = None
        if use_twist:
            try:
                tcs = twist.twist_contacts(problem, prod, kappa, shift, L)
            except twist.NotApplicable:
                tcs = None
            if tcs is not None and method == "auto" and (
                    len(prod) == 2 or any(isinstance(p, PatchPiece) for p in prod)):
                # two contacts: the affine policy (after Nguyen's condition) is as tight and
                # meets witnesses sooner, splitting pieces (experiments/bench_certificate.py);
                # patch cells: its models of the normal's turn are the tighter (the pipe)
                tcs = None
        if tcs is not None:
            pending, parts = tstate if tstate is not None else (None, [])
            normals = np.array([p.normal for p in prod])

            def tw(Pn, u, normals=normals):
                return test_witness(Pn * L + shift, normals)

            res = twist.prove_product(tcs, pending, deadline=deadline, test_witness=tw)
            out.solves += res.solves
            if res.proven:
                parts = parts + [TwistPart(prod, res.proven, res.translation)]
            if single and out.products == 1:
                out.twist_parts = parts           # valid at every smaller radius too
            if res.status == "proven":
                out.leaves.append(("twist", prod, parts))
                continue
            if res.status == "witness" and out.witness is not None:
                out.status, out.reason = "not force-closure", \
                    "verified witness at the twist branching's worst placement"
                out.time = time.perf_counter() - t0
                return out
            if res.status == "time":
                out.reason, out.time_limit_hit = f"time limit {time_limit:g} s", True
                break
            if res.status == "plateau":
                # unsafe whatever the other products hold; they are still searched for a
                # strict witness (which lowers the upper end)
                plateau = ("undecided placement (a twist cell at the smallest size is "
                           "neither proven nor separating: a plateau)")
                continue
            blame = res.blame if res.blame >= 0 else None
            nstate = (res.pending if res.status == "split" else None, parts)
        else:
            curved = any(isinstance(p, PatchPiece) for p in prod)
            model = not curved
            cert = affine.solve_product(_contact_data(problem, prod, kappa, shift, L,
                                                      turn_model=model))
            out.solves += len(cert.solutions)
            if curved and not cert.proven:      # the other model of the normal's turn
                cert2 = affine.solve_product(_contact_data(problem, prod, kappa, shift, L))
                out.solves += len(cert2.solutions)
                if cert2.proven or cert2.error < cert.error:
                    cert, model = cert2, True
            if cert.proven:
                out.leaves.append(("affine", cert, prod, model))
                continue
            blame, err, nstate = cert.blame, cert.error, None
        # the centre placement: a witness, a plateau, or a reason to split
        inside = all(p.inside for p in prod)
        P = np.array([_witness_point(p) for p in prod])
        N = np.array([_witness_normal(p) for p in prod])
        res = oracle.test(g.placed(P, N, trusted=True), kappa)
        if res.force_closure is False and res.verify().ok and inside:
            disp = float(np.max(np.linalg.norm(P - r0, axis=1)))
            out.witness = Witness(P, N, res.twist, res, disp)
            out.status, out.reason = "not force-closure", "verified witness at a piece centre"
            out.time = time.perf_counter() - t0
            return out
        if res.force_closure is None:
            plateau = "undecided placement (zeta* = 0 within the band: a plateau)"
            continue
        movable = [j for j, p in enumerate(prod) if p.radius > MIN_PIECE_REL * max(rho, 1e-300)
                   or isinstance(p, FaceGroup)]
        if not movable:
            out.reason = "pieces at the smallest size and still not proven"
            break
        j = blame if blame in movable else max(movable, key=lambda j: prod[j].radius)
        for child in split(prod[j]):
            new = prod[:j] + (child,) + prod[j + 1:]
            heapq.heappush(heap, (-err, next(counter), new, nstate))
    else:
        if plateau:
            out.reason = plateau
        else:
            out.status, out.reason = "proven", f"{len(out.leaves)} products proven"
    out.plateau = bool(plateau)
    out.time = time.perf_counter() - t0
    return out


@dataclass
class RadiusProof:
    """The answer of :func:`prove_radius`.

    Attributes
    ----------
    rho_proven : float
        The largest radius proven (every placement force-closure); 0 when only the nominal
        grasp is, None when not even that is proven.
    proof : RegionProof or None
        The certificate at ``rho_proven``.
    witness : Witness or None
        The smallest-displacement witness the branching met (it lowers the upper end).
    upper : float
        The upper end after the branching (the given one, or a witness radius below it).
    plateau : float
        The smallest radius tried where a placement was neither proven nor strictly
        separating (ζ* = 0: unsafe), inf if none; ρ^S is reported below it.
    attempts : list of (rho, status)
    status : str
    time : float
    """

    rho_proven: float | None
    proof: RegionProof | None
    witness: Witness | None
    upper: float
    attempts: list
    status: str
    time: float
    plateau: float = math.inf

    @property
    def ratio(self) -> float:
        """upper / rho_proven (inf when nothing above 0 is proven)."""
        if not self.rho_proven:
            return math.inf
        return self.upper / self.rho_proven

    def to_dict(self) -> dict:
        """JSON-ready summary (the CLI's ``certificate`` object of ``tolerance``)."""
        return {"status": self.status, "rho_proven": self.rho_proven,
                "plateau": None if math.isinf(self.plateau) else self.plateau,
                "upper": None if math.isinf(self.upper) else self.upper,
                "ratio": None if math.isinf(self.ratio) else self.ratio,
                "time": self.time, "attempts": [{"rho": r, "status": s} for r, s in self.attempts],
                "witness": None if self.witness is None else {
                    "contacts": self.witness.placement.tolist(),
                    "twist": np.asarray(self.witness.twist).tolist(),
                    "displacement": self.witness.displacement,
                    "verified": self.witness.verify()},
                "verified": self.verify()}

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (±inf as ``"inf"``/``"-inf"``, as the CLI writes it)."""
        return _json(self.to_dict(), indent)

    def _repr_html_(self) -> str:
        from ..display import html_table

        return html_table("RadiusProof", [
            ("status", self.status), ("ρ proven", self.rho_proven), ("upper", self.upper),
            ("upper / proven", self.ratio), ("radii tried", len(self.attempts)),
            ("time (s)", self.time)])

    def verify(self) -> bool:
        ok = self.proof is None or self.proof.verify()
        if self.witness is not None:
            ok = ok and self.witness.verify()
        return ok


def _json(d: dict, indent) -> str:
    import json

    from ..jsonable import jsonable

    return json.dumps(jsonable(d), indent=indent)


def prove_radius(problem, kappa: float = 1.0, upper: float | None = None, *,
                 time_limit: float = 60.0, rel_tol: float = 2e-3,
                 attempt_limit: float | None = None, tighten: bool = True,
                 method: str = "auto", ceiling: float | None = None) -> RadiusProof:
    """The largest radius below ``upper`` at which :func:`certify_regions` proves force-closure.

    Tries ``upper·(1 − rel_tol)`` first (``upper·(1 − 0.02)`` on plane grasps of three or
    more contacts, where a proof costs more the closer it is to ρ^S and the cells it proves
    seed the attempts below), steps
    down when a proof fails (to a witness radius when the branching finds one below), then
    bisects between the largest proven and the smallest failed radius until they are within
    ``rel_tol`` of each other or ``time_limit`` is spent. With ``tighten`` it then branches
    at 1.005, 1.02 and 1.05 times the proven radius, where a witness at a piece centre
    lowers the upper end (``upper``) towards the proven one.

    Parameters
    ----------
    upper : float
        An upper end of ρ^S (the local Algorithm 2's ρ^S or witness radius).
    method : str
        The certificate of the products (:func:`certify_regions`).
    ceiling : float, optional
        A verified witness radius above ``upper`` (``rho_s_upper_certified`` when ``upper``
        is the local ρ^S): the tightening branches up to it, so a witness between the two
        lowers the upper end.
    """
    t0 = time.perf_counter()
    kappa = check_kappa(kappa)
    upper = check_rho(upper, "upper")
    oracle = Oracle(value=False)
    attempts = []
    best, best_proof, witness = None, None, None
    hi = upper
    fail = upper
    seeds = []
    plateau = math.inf
    # plane regions of three or more contacts: one product, proven by the twist branching,
    # whose cells seed the attempts below
    seedable = problem.m >= 3 and all(getattr(sf, "kind", None) == "plane" or sf is None
                                      for sf in problem.surfaces)

    def left():
        return time_limit - (time.perf_counter() - t0)

    def attempt(rho, cap_scale=1.0):
        nonlocal witness, hi, fail, plateau
        # the first radius below the upper end gets half the time: its proven cells seed
        # every attempt below it, so a failure there is not wasted
        first = len(attempts) == 1 and rho > 0 and seedable
        cap = attempt_limit if attempt_limit is not None else \
            max(0.5, time_limit / (2 if first else 6))
        cap *= cap_scale
        budget = max(0.05, min(left(), cap))
        # cells proven at the smallest larger radius tried stay proven here
        above = [(r, parts) for r, parts in seeds if r >= rho and parts]
        seed = min(above, key=lambda x: x[0])[1] if above else None
        pr = certify_regions(problem, rho, kappa, time_limit=budget, oracle=oracle, seed=seed,
                             method=method)
        if pr.twist_parts:
            seeds.append((rho, pr.twist_parts))
        attempts.append((rho, pr.status))
        log.info("proof at rho = %.6g: %s (%s)", rho, pr.status, pr.reason)
        if pr.status == "not force-closure":
            if witness is None or pr.witness.displacement < witness.displacement:
                witness = pr.witness
            hi = min(hi, pr.witness.displacement)
        if not pr.proven:
            fail = min(fail, rho)
        if pr.plateau:
            plateau = min(plateau, rho)
        return pr

    pr0 = attempt(0.0)
    if not pr0.proven:
        return RadiusProof(None, None, witness, 0.0 if witness else upper, attempts,
                           f"nominal grasp not proven: {pr0.reason}", time.perf_counter() - t0)
    best, best_proof = 0.0, pr0
    if upper <= 0:
        return RadiusProof(0.0, pr0, witness, upper, attempts, "proven", time.perf_counter() - t0)
    # first just below the upper end (a proof there costs more the closer it is: the twist
    # branching's cells shrink with the gap), then bisect upwards
    gap = max(rel_tol, FIRST_GAP) if seedable else rel_tol
    rho = hi * (1 - gap)
    # (failures that stop at their time limit cost a whole attempt each: step down fast, the
    # bisection brings the proven radius back up)
    steps = (0.95, 0.85, 0.6, 0.3, 0.1, 0.03) if seedable else (0.99, 0.9, 0.6, 0.3, 0.1, 0.03)
    k = 0
    while left() > 0:
        pr = attempt(rho)
        if pr.status == "unsupported":
            return RadiusProof(0.0, pr0, witness, hi, attempts, f"unsupported: {pr.reason}",
                               time.perf_counter() - t0)
        if pr.proven:
            best, best_proof = rho, pr
            break
        if pr.status == "not force-closure":
            rho = hi * (1 - gap)
            if rho <= best:
                break
            continue
        if k >= len(steps):
            break
        rho = hi * steps[k]
        k += 1
    # bisect between the largest proven and the smallest failed radius
    while left() > 0 and best is not None:
        top = min(fail, hi)
        if top - best <= 1.01 * rel_tol * top:
            break
        rho = 0.5 * (best + top)
        pr = attempt(rho)
        if pr.proven:
            best, best_proof = rho, pr
    # close the bracket from above: the branching just past the proven radius meets a
    # witness at a piece centre (its displacement lowers the upper end)
    if best and best > 0 and tighten:
        top_t = hi
        if ceiling is not None and ceiling > hi:      # up to the verified witness radius
            top_t = min(ceiling, witness.displacement if witness is not None else math.inf)
        for f in (1.005, 1.02, 1.05):
            rho = best * f
            if rho >= top_t * (1 - rel_tol) or left() <= 0:
                break
            # a short look: the witness, when there is one, sits at a piece centre or a cell
            # centre the first splits reach
            pr = attempt(rho, TIGHTEN_SHARE)
            if pr.proven:                     # (cells kept from the attempts above it)
                best, best_proof = rho, pr
            elif pr.status == "not force-closure":
                break
    status = "proven" if best and best > 0 else "only the nominal grasp proven"
    if left() <= 0:
        status += " (time limit)"
    return RadiusProof(best, best_proof, witness, hi, attempts, status, time.perf_counter() - t0,
                       plateau)
