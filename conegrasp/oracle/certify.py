"""Plain-numpy checks of the oracle's evidence: force-closure forces and consistent twists.

Nothing here calls a solver: a certificate is re-checked from the grasp
matrix (rebuilt block by block), the friction cones (16)–(19) and the dual
cones (36)–(39) (:mod:`conegrasp.cones.margin`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cones.conic import Layout, layout_of
from ..cones.margin import margin_from_movement
from ..grasp import Grasp
from ..numerics import DEFAULT, Tolerances
from .build import SIMPLEX, SIMPLEX_INRADIUS

@dataclass
class Verification:
    """Outcome of re-checking a certificate in plain numpy.

    Attributes
    ----------
    ok : bool
        The certificate proves the verdict.
    kind : str
        ``"forces"`` (force-closure), ``"twist"`` (not force-closure) or ``"none"``.
    wrench_residual : float
        max_j ‖G f^(j) - v_j‖ after lifting each f^(j) into its cone (forces).
    cone_violation : float
        Largest cone violation of the raw certificate forces, relative to Σ f_n.
    twist_margin : float
        min_i ζ_i(u) of the unit certificate twist, from d = Gᵀu (twist).
    twist_norm_error : float
        |‖u‖ - 1|.
    message : str
    """

    ok: bool
    kind: str
    wrench_residual: float = math.nan
    cone_violation: float = math.nan
    twist_margin: float = math.nan
    twist_norm_error: float = math.nan
    message: str = ""


def cone_violations(layout: Layout, F: np.ndarray, mu: np.ndarray, mu_s: np.ndarray) -> np.ndarray:
    """Vectorised :func:`conegrasp.cones.models.friction_cone_violation` (cones (16)-(19)).

    Parameters
    ----------
    layout : Layout
    F : (k, q) float
        k force vectors in physical components [f_n, f_o, f_t(, f_s)] per contact.
    mu, mu_s : (m,) float
        Effective friction.

    Returns
    -------
    (k, m) float
        max(0, −f_n, need − f_n) per contact, need the normal force the
        tangential/torsional components require (inf if μ = 0 and they are not 0).
    """
    ix = layout.index
    F = np.atleast_2d(np.asarray(F, dtype=float))
    fn = F[:, ix.qn]
    viol = np.maximum(0.0, -fn)
    if ix.fric.size:
        ft = np.hypot(F[:, ix.qo], F[:, ix.qt])
        muf = np.asarray(mu, dtype=float)[ix.fric]
        with np.errstate(divide="ignore", invalid="ignore"):
            need = np.where(muf > 0, ft / np.where(muf > 0, muf, 1.0), np.where(ft > 0, np.inf, 0.0))
            if ix.soft.size:
                fs = np.abs(F[:, ix.qs])
                mus = np.asarray(mu_s, dtype=float)[ix.soft]
                b = np.where(mus > 0, fs / np.where(mus > 0, mus, 1.0), np.where(fs > 0, np.inf, 0.0))
                e, l_ = ix.soft_in_fric_e, ix.soft_in_fric_l
                need[:, e] = np.hypot(need[:, e], b[:, ix.e_in_soft])
                need[:, l_] = need[:, l_] + b[:, ix.l_in_soft]
        viol[:, ix.fric] = np.maximum(viol[:, ix.fric], need - fn[:, ix.fric])
    return viol


def verify_certificate(grasp: Grasp, kappa: float, force_closure, twist, forces,
                       tol: Tolerances = DEFAULT, *, G: np.ndarray | None = None) -> Verification:
    """Plain-numpy check of a force-closure or consistent-twist certificate.

    Force-closure: the forces, lifted into their cones, must realise wrenches
    within half the simplex inradius of each simplex vertex, so that the
    origin lies inside their convex hull. Not force-closure: the unit twist
    must give min_i ζ_i(u) ≥ -zero_margin·scale, computed from d = Gᵀu.

    Parameters
    ----------
    G : (6, q) float, optional
        The grasp matrix, if already at hand (the oracle passes the one it
        assembled); by default it is rebuilt block by block with
        :meth:`Grasp.grasp_matrix`, independently of the solver path.
    """
    if G is None:
        G = grasp.grasp_matrix()
    mu, mu_s = grasp.friction(kappa)
    layout = layout_of(grasp)
    ix = layout.index
    if force_closure is True:
        if forces is None:
            return Verification(False, "forces", message="no forces given")
        F = np.asarray(forces, dtype=float)
        if F.shape != (SIMPLEX.shape[0], ix.q):
            return Verification(False, "forces", message=f"forces must be {(SIMPLEX.shape[0], ix.q)}, "
                                f"got {F.shape}")
        viol = cone_violations(layout, F, mu, mu_s)              # (J, m)
        total = F[:, ix.qn].sum(axis=1)                          # Σ_i f_in per vertex
        worst_cone = float(np.max(viol / np.maximum(total, 1e-300)[:, None]))
        Fl = F.copy()
        Fl[:, ix.qn] += viol                                     # lift into the cones
        W = Fl @ G.T                                             # (J, 6) realised wrenches
        res = np.linalg.norm(W - SIMPLEX, axis=1)
        worst_res = float(np.max(res)) if np.all(np.isfinite(res)) else math.inf
        ok = bool(worst_res < tol.equilibrium * SIMPLEX_INRADIUS)
        msg = "origin inside the realised simplex"
        if not ok and np.all(np.isfinite(W)):
            # evidence mapped from another frame: the realised wrenches need not be the
            # reference simplex; the origin must still have positive barycentric coordinates
            lam = barycentric_origin(W)
            if lam is not None and float(np.min(lam)) > tol.barycentric:
                ok, msg = True, (f"origin inside the realised simplex (barycentric coordinates "
                                 f">= {float(np.min(lam)):.2e})")
        return Verification(ok, "forces", wrench_residual=worst_res, cone_violation=worst_cone,
                            message=msg if ok else "realised wrenches too far from the simplex")
    if force_closure is False:
        u = np.asarray(twist, dtype=float) if twist is not None else np.full(6, np.nan)
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            return Verification(False, "twist", message="twist must be 6 finite numbers")
        nerr = abs(float(np.linalg.norm(u)) - 1.0)
        d = G.T @ u
        z = min(margin_from_movement(c.type, d[sl], mu[i], mu_s[i])
                for i, (c, sl) in enumerate(zip(grasp.contacts, grasp.block_slices())))
        ok = z >= -tol.zero_margin * grasp.scale() and nerr < tol.twist_norm
        return Verification(ok, "twist", twist_margin=float(z), twist_norm_error=nerr,
                            message="G^T u lies in the dual cones" if ok else
                            "twist is not consistent")
    return Verification(False, "none", message="undecided: no certificate either way")


def barycentric_origin(W: np.ndarray) -> np.ndarray | None:
    """Barycentric coordinates of the origin w.r.t. the simplex with vertices W (7, 6).

    Solves [Wᵀ; 1ᵀ] λ = [0; 1]; None when the vertices are affinely dependent
    (condition number past 1e12) so the coordinates mean nothing.
    """
    M = np.vstack([W.T, np.ones(W.shape[0])])
    try:
        if np.linalg.cond(M) > 1e12:
            return None
        return np.linalg.solve(M, np.concatenate([np.zeros(W.shape[1]), [1.0]]))
    except np.linalg.LinAlgError:
        return None
