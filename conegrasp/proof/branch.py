"""Branch and bound over products of region pieces (:func:`certify_regions`)."""

from __future__ import annotations

import heapq
import itertools
import math
import time

import numpy as np

from ..errors import InputError, RegionError
from ..grasp import check_kappa, check_rho
from ..oracle import Oracle
from ..quality import normalization
from . import affine, nguyen, twist
from .options import MAX_PRODUCTS, ProofOptions  # noqa: F401
from .pieces import FaceGroup, PatchPiece, Piece, UnsupportedRegion, region_pieces, split
from .results import RegionProof, TwistPart, Witness, contact_data

MIN_PIECE_REL = 1e-4
"""A piece is not split below this fraction of ρ (the product is then undecided)."""


TWIST_PLATEAU = ("undecided placement (a twist cell at the smallest size is neither proven nor "
                 "separating: a plateau)")
ORACLE_PLATEAU = "undecided placement (zeta* = 0 within the band: a plateau)"


def _witness_point(p):
    w = getattr(p, "witness", None)
    return p.center if w is None else w


def _witness_normal(p):
    w = getattr(p, "witness_normal", None)
    return p.normal if w is None else w




def certify_regions(problem, rho: float, kappa: float = 1.0, *,
                    options: ProofOptions | None = None, oracle: Oracle | None = None,
                    seed: list | None = None, **settings) -> RegionProof:
    """Prove force-closure for every placement of the regions of radius ρ (or refute it).

    Parameters
    ----------
    problem : UncertainGrasp
    rho : float
        Radius ρ ≥ 0 of the regions (eq. (11)).
    kappa : float
        Friction reduction rate κ ≥ 1.
    options : ProofOptions, optional
        ``time_limit`` (seconds of branching before the answer becomes undecided, 60),
        ``max_products`` (products examined before it becomes undecided), ``nguyen_first``,
        ``method`` (below); the same settings may be given as keywords.
    oracle : Oracle, optional
        The certified fixed-contact oracle that tests piece centres (a fresh one by default).
    seed : list of TwistPart, optional
        Cells already proven at a radius ≥ ρ (``RegionProof.twist_parts`` of an earlier
        call; nested regions keep them valid): only the rest of the sphere is branched on.
        Used when the regions are single flat pieces (plane discs).
    method (of ``options``) : {"auto", "twist", "affine"}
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
    opts = ProofOptions.build(options, settings)
    time_limit, max_products = opts.time_limit, opts.max_products
    rho = check_rho(rho)
    kappa = check_kappa(kappa)
    shift, L = normalization(problem.grasp)
    out = RegionProof(rho, kappa, "undecided", "", shift=shift, scale=L, problem=problem)
    try:
        # three or more contacts: every mesh region of several faces starts as one group
        # (products of single faces multiply; the twist branching's hull of the group's
        # clipped faces is exact for its support: examples/mesh_ring.yaml at rho = 1, one
        # product of 12 SOCPs against 216 products)
        group = 1 if len(problem.grasp.contacts) >= 3 else None
        cover = [region_pieces(i, reg, group) for i, reg in enumerate(problem.regions(rho))]
    except (UnsupportedRegion, RegionError, InputError) as exc:
        out.status, out.reason = "unsupported", str(exc)
        return out
    n_prod = math.prod(len(c) for c in cover)
    if n_prod > max_products:
        out.reason = (f"{n_prod} products of the regions' pieces exceed the product limit "
                      f"{max_products}")
        out.time = time.perf_counter() - t0
        return out
    b = _Branching(problem, kappa, out, oracle or Oracle(value=False), t0 + time_limit,
                   opts.method, opts.nguyen_first, single=n_prod == 1 and all(isinstance(c[0], Piece)
                                                            for c in cover))
    start = None
    if seed and b.single:
        start = (twist.complement([cp.cell for part in seed for cp in part.cells]), list(seed))
    b.heap = [(-math.inf, next(b.counter), tuple(prod), start)
              for prod in itertools.product(*cover)]
    heapq.heapify(b.heap)
    b.run(time_limit, max_products)
    out.plateau = bool(b.plateau)
    out.time = time.perf_counter() - t0
    return out


class _Branching:
    """The state of one :func:`certify_regions` call: the heap of products (each with the
    twist cells still to prove and the parts already proven), the answer being built."""

    def __init__(self, problem, kappa, out, oracle, deadline, method, nguyen_first, single):
        self.problem, self.kappa, self.out, self.oracle = problem, kappa, out, oracle
        self.deadline, self.method, self.single = deadline, method, single
        g = problem.grasp
        self.g, self.r0 = g, g.positions
        self.mu, mu_s = g.friction(kappa)
        self.use_nguyen = nguyen_first and nguyen.applicable(g.types, self.mu, mu_s)
        self.use_twist = method in ("auto", "twist")
        self.counter = itertools.count()
        self.heap = []
        self.plateau = ""

    def run(self, time_limit, max_products):
        out = self.out
        while self.heap:
            if time.perf_counter() > self.deadline:
                out.reason, out.time_limit_hit = f"time limit {time_limit:g} s", True
                return
            if out.products >= max_products:
                out.reason = f"product limit {max_products}"
                return
            _, _, prod, tstate = heapq.heappop(self.heap)
            out.products += 1
            mu = self.mu
            if self.use_nguyen and nguyen.proves(prod[0], prod[1], float(mu[0]), float(mu[1])):
                out.leaves.append(("nguyen", prod, (float(mu[0]), float(mu[1]))))
                continue
            tcs = self._twist_contacts(prod)
            step = self._twist(prod, tcs, tstate, time_limit) if tcs is not None else \
                self._affine(prod)
            if step is None:                   # a leaf, or a plateau recorded
                continue
            if step == "stop":
                return
            if not self._centre_or_split(prod, *step):
                return
        if self.plateau:
            out.reason = self.plateau
        else:
            out.status, out.reason = "proven", f"{len(out.leaves)} products proven"

    def _twist_contacts(self, prod):
        if not self.use_twist:
            return None
        try:
            tcs = twist.twist_contacts(self.problem, prod, self.kappa, self.out.shift,
                                       self.out.scale)
        except twist.NotApplicable:
            return None
        if self.method == "auto" and len(prod) == 2:
            # two contacts: the affine policy (after Nguyen's condition) is as tight and
            # meets witnesses sooner, splitting pieces (experiments/bench_certificate.py);
            # three or more on patch cells too since the supports lean (the pipe at 95 % of
            # rho^S: 105 s against 934 s)
            return None
        return tcs

    def _test_witness(self, P, N) -> bool:
        """The certified oracle at a placement (world units): a verified witness stops."""
        res = self.oracle.test(self.g.placed(P, N, trusted=True), self.kappa)
        if res.force_closure is False and res.verify().ok:
            disp = float(np.max(np.linalg.norm(P - self.r0, axis=1)))
            self.out.witness = Witness(P, N, res.twist, res, disp)
            return True
        return False

    def _twist(self, prod, tcs, tstate, time_limit):
        """One product by the twist branching: None (a leaf or a plateau), "stop", or what
        to split: (blame, error, the state the children inherit)."""
        out = self.out
        pending, parts = tstate if tstate is not None else (None, [])
        normals = np.array([p.normal for p in prod])
        L, shift = out.scale, out.shift
        res = twist.prove_product(tcs, pending, deadline=self.deadline,
                                  test_witness=lambda Pn, u: self._test_witness(Pn * L + shift,
                                                                                normals))
        out.solves += res.solves
        if res.proven:
            parts = parts + [TwistPart(prod, res.proven, res.translation)]
        if self.single and out.products == 1:
            out.twist_parts = parts               # valid at every smaller radius too
        if res.status == "proven":
            out.leaves.append(("twist", prod, parts))
            return None
        if res.status == "witness" and out.witness is not None:
            out.status, out.reason = "not force-closure", \
                "verified witness at the twist branching's worst placement"
            return "stop"
        if res.status == "time":
            out.reason, out.time_limit_hit = f"time limit {time_limit:g} s", True
            return "stop"
        if res.status == "plateau":
            # unsafe whatever the other products hold; they are still searched for a strict
            # witness (which lowers the upper end)
            self.plateau = TWIST_PLATEAU
            return None
        blame = res.blame if res.blame >= 0 else None
        return blame, math.inf, (res.pending if res.status == "split" else None, parts)

    def _affine(self, prod):
        """One product by the affine force policy (both models of a curved normal's turn)."""
        out = self.out
        curved = any(isinstance(p, PatchPiece) for p in prod)
        model = not curved
        args = (self.problem, prod, self.kappa, out.shift, out.scale)
        cert = affine.solve_product(contact_data(*args, turn_model=model))
        out.solves += len(cert.solutions)
        if curved and not cert.proven:          # the other model of the normal's turn
            cert2 = affine.solve_product(contact_data(*args))
            out.solves += len(cert2.solutions)
            if cert2.proven or cert2.error < cert.error:
                cert, model = cert2, True
        if cert.proven:
            out.leaves.append(("affine", cert, prod, model))
            return None
        return cert.blame, cert.error, None

    def _centre_or_split(self, prod, blame, err, nstate) -> bool:
        """The piece centres: a witness (stop), a plateau (recorded), or the blamed piece split
        (False when the answer is settled)."""
        out = self.out
        inside = all(p.inside for p in prod)
        P = np.array([_witness_point(p) for p in prod])
        N = np.array([_witness_normal(p) for p in prod])
        res = self.oracle.test(self.g.placed(P, N, trusted=True), self.kappa)
        if res.force_closure is False and res.verify().ok and inside:
            disp = float(np.max(np.linalg.norm(P - self.r0, axis=1)))
            out.witness = Witness(P, N, res.twist, res, disp)
            out.status, out.reason = "not force-closure", "verified witness at a piece centre"
            return False
        if res.force_closure is None:
            self.plateau = ORACLE_PLATEAU
            return True
        rho = out.rho
        movable = [j for j, p in enumerate(prod) if p.radius > MIN_PIECE_REL * max(rho, 1e-300)
                   or isinstance(p, FaceGroup)]
        if not movable:
            out.reason = "pieces at the smallest size and still not proven"
            return False
        j = blame if blame in movable else max(movable, key=lambda j: prod[j].radius)
        for child in split(prod[j]):
            new = prod[:j] + (child,) + prod[j + 1:]
            heapq.heappush(self.heap, (-err, next(self.counter), new, nstate))
        return True
