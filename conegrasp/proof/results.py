"""The answers of the proofs over whole regions and their numpy re-check.

:class:`RegionProof` (one radius, :func:`conegrasp.proof.certify_regions`) and
:class:`RadiusProof` (the largest proven radius, :func:`conegrasp.proof.prove_radius`) carry
their evidence; ``verify()`` rebuilds every leaf's pieces from their geometry and re-checks the
leaf's certificate in numpy (Nguyen's margin, the twist cells' bounds and their tiling, the
affine policy's error bound) and the witness's twist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cones.models import ContactType
from . import affine, nguyen, twist
from .pieces import FaceGroup, PatchPiece, Piece, UnsupportedRegion, rebuild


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
        checked = {}      # a part shared by several leaves (an ancestor's cells) checked once
        for leaf in self.leaves:
            if leaf[0] == "twist":
                if not verify_twist_leaf(self, leaf[2], leaf[1], checked):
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
                contacts = contact_data(self.problem, pieces, self.kappa, self.shift,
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
        return to_json_text(self.to_dict(), indent)

    def _repr_html_(self) -> str:
        from ..display import html_table

        return html_table("RegionProof", [
            ("status", self.status), ("reason", self.reason), ("ρ", self.rho), ("κ", self.kappa),
            ("products", self.products), ("SOCPs", self.solves), ("time (s)", self.time)])

    def __repr__(self) -> str:
        return (f"RegionProof({self.status}, rho={self.rho:.6g}, kappa={self.kappa:g}, "
                f"{self.products} products, {self.solves} SOCPs, time={self.time:.3g} s)")


def contains(big, small) -> bool:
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


def verify_twist_leaf(proof, parts, leaf_pieces=None, checked: dict | None = None) -> bool:
    """A twist leaf: each part's cells re-checked against its rebuilt pieces (which must hold
    the leaf's pieces: cells proven on larger pieces stay proven), and the cells of all parts
    tiling the sphere of rotation axes. ``checked`` (by the part's identity) keeps the answer
    for a part that several leaves share: a deep branching hands its ancestors' parts to every
    leaf below them, and each is re-checked once, not once per leaf."""
    cells = []
    for part in parts:
        if leaf_pieces is not None and not all(
                contains(b, s_) for b, s_ in zip(part.pieces, leaf_pieces)):
            return False
        if checked is not None and id(part) in checked:
            if not checked[id(part)][1]:
                return False
            cells += [cp.cell for cp in part.cells]
            continue
        ok = _check_part(proof, part)
        if checked is not None:
            checked[id(part)] = (part, ok)      # (the part kept alive: its id stays unique)
        if not ok:
            return False
        cells += [cp.cell for cp in part.cells]
    return twist.covers_sphere(cells)


def _check_part(proof, part) -> bool:
    """One part's cells and translations against its rebuilt pieces."""
    try:
        pieces = tuple(rebuild(p) for p in part.pieces)
    except (ValueError, UnsupportedRegion):
        return False
    if any(q is None for q in pieces):
        return False
    try:
        tcs = twist.twist_contacts(proof.problem, pieces, proof.kappa, proof.shift, proof.scale)
    except twist.NotApplicable:
        return False
    return bool(twist.check_product(tcs, part.cells, part.translation))


def contact_data(problem, pieces, kappa, shift, L, turn_model: bool = True):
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
        return to_json_text(self.to_dict(), indent)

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


def to_json_text(d: dict, indent) -> str:
    import json

    from ..jsonable import jsonable

    return json.dumps(jsonable(d), indent=indent)
