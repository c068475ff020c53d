"""The per-contact margin ζ_i of Algorithm 1: its one home.

With the functional movement of contact i under a twist u = [ε; φ]
(eq. (12)–(13)):

    δ = ε + φ × r,   d_n = nᵀδ,   d_t = ‖δ − d_n n‖ = ‖(d_o, d_t)‖,   d_s = nᵀφ,

the margin is the *cone law* (:func:`cone_law`), from the dual cones (36)–(39):

    ζ_i = d_n                                       (FPC,  36)
    ζ_i = d_n − μ d_t                               (PCwF, 37)
    ζ_i = d_n − max(μ d_t, μ_s |d_s|)               (SFCl, 38)
    ζ_i = d_n − √(μ² d_t² + μ_s² d_s²)              (SFCe, 39)

with ζ_i ≥ 0 exactly when d_i lies in its dual cone. It equals the minimum of
f·d_i over the forces of the friction cone with unit normal force, which makes
ζ_i concave and positively homogeneous in d_i. It depends on the tangent
vectors o, t only through d_t, so it is computed from the normal alone.

Every caller computes ζ_i through :func:`cone_law` (and its partial
derivatives :func:`cone_law_partials`): the reference form on a movement
vector (:func:`margin_from_movement`), the vectorised form over many contacts
(:func:`contact_margins`, the searches' hot path), the gradient form for the
NLP (:func:`margin_grad`), the disc and mesh regions and the scaled conic
layout. The SCIP model of the global method encodes the same law as
constraints; a test evaluates both at the same points.

Gradients (for :func:`margin_grad`): ∂δ/∂ε = I, ∂δ/∂φ = −[r]×, ∂δ/∂r = [φ]×;
∇_δ d_n = n, ∇_n d_n = δ; ∇_δ d_t = τ, ∇_n d_t = −d_n τ with
τ = (δ − d_n n)/d_t; ∇_φ d_s = n, ∇_n d_s = φ. At d_t = 0 (or at the kink
of SFCl, or h = 0 for SFCe) a supergradient is returned (τ = 0).
"""

from __future__ import annotations

import numpy as np

from ..numerics import cross, skew
from .models import TYPE_CODES, ContactType


def _by_type(code, choices, default):
    """``np.select`` over the type code(s): ``choices[k]`` where code == k, else ``default``.

    With one code for all contacts the branch is picked directly (and
    broadcast to np.select's shape): np.select then costs far more than the
    arithmetic (single contacts of the disc and mesh-face placements, the
    NLP's gradients; all faces of one mesh contact).
    """
    if code.ndim == 0:
        k = int(code)
        pick = choices[k] if 0 <= k < len(choices) else default
        shape = np.broadcast_shapes(*(np.shape(c) for c in choices), np.shape(default))
        if not shape:
            return np.asarray(pick, dtype=float)
        return np.array(np.broadcast_to(pick, shape), dtype=float)
    return np.select([code == k for k in range(len(choices))], choices, default)


def cone_law(code, d_n, d_t, d_s, mu, mu_s):
    """ζ_i from the movement components (see the module docstring).

    Parameters
    ----------
    code : int or int array
        :data:`~conegrasp.cones.models.TYPE_CODES` of the contact(s) (FPC 0, PCwF 1,
        SFCl 2, SFCe 3).
    d_n, d_t, d_s, mu, mu_s : float or arrays broadcasting with ``code``
        d_t ≥ 0 is the tangential norm; d_s is ignored for point contacts.

    Returns
    -------
    float array of the broadcast shape (0-d for scalars).
    """
    code = np.asarray(code)
    fric = np.multiply(mu, d_t)
    tors = np.multiply(mu_s, d_s)
    h = _by_type(code, [0.0, fric, np.maximum(fric, np.abs(tors))], np.hypot(fric, tors))
    return np.subtract(d_n, h)


def cone_law_partials(code, d_n, d_t, d_s, mu, mu_s):
    """ζ_i and its partial (super)derivatives ∂ζ/∂d_t and ∂ζ/∂d_s (∂ζ/∂d_n = 1).

    Returns
    -------
    zeta, dz_dt, dz_ds : arrays of the broadcast shape
    """
    code = np.asarray(code)
    zeta = cone_law(code, d_n, d_t, d_s, mu, mu_s)
    mu, mu_s = np.asarray(mu, float), np.asarray(mu_s, float)
    fric = mu * d_t
    tors = mu_s * np.asarray(d_s, float)
    h = np.hypot(fric, tors)
    safe = np.where(h > 0, h, 1.0)
    friction_side = fric >= np.abs(tors)
    dz_dt = _by_type(code, [0.0, -mu, np.where(friction_side, -mu, 0.0)],
                     np.where(h > 0, -mu * fric / safe, 0.0))
    dz_ds = _by_type(code, [0.0, 0.0, np.where(friction_side, 0.0, -mu_s * np.sign(tors))],
                     np.where(h > 0, -mu_s * tors / safe, 0.0))
    return zeta, dz_dt, dz_ds


def margin_from_movement(ctype: ContactType, d: np.ndarray, mu: float, mu_s: float) -> float:
    """Per-contact margin ζ_i from the functional movement d_i (Algorithm 1, step 2).

    Parameters
    ----------
    d : (q_i,) float
        [d_n, d_o, d_t, d_s] truncated to the contact's q_i.
    """
    d = np.asarray(d, dtype=float)
    d_t = float(np.hypot(d[1], d[2])) if d.size >= 3 else 0.0
    d_s = float(d[3]) if d.size >= 4 else 0.0
    return float(cone_law(TYPE_CODES[ctype], d[0], d_t, d_s, mu, mu_s))


def dual_cone_violation(ctype: ContactType, d: np.ndarray, mu: float, mu_s: float) -> float:
    """How far d_i is outside its dual cone (36)-(39): max(0, -ζ_i)."""
    return max(0.0, -margin_from_movement(ctype, d, mu, mu_s))


def movement(u: np.ndarray, positions: np.ndarray, normals: np.ndarray):
    """δ, d_n, d_t, d_s of many contacts under twist u (eq. (12)–(13)).

    Returns
    -------
    delta : (m, 3) float
    d_n, d_t, d_s : (m,) float
    """
    u = np.asarray(u, float)
    eps, phi = u[:3], u[3:]
    delta = eps[None, :] + cross(phi[None, :], positions)
    d_n = np.einsum("ij,ij->i", delta, normals)
    d_t = np.linalg.norm(delta - d_n[:, None] * normals, axis=1)
    d_s = normals @ phi
    return delta, d_n, d_t, d_s


def contact_margins(u: np.ndarray, positions: np.ndarray, normals: np.ndarray,
                    codes: np.ndarray, mu: np.ndarray, mu_s: np.ndarray) -> np.ndarray:
    """ζ_i(u) for many contacts at once, from positions and normals.

    Parameters
    ----------
    u : (6,) float
        Twist [ε; φ].
    positions, normals : (m, 3) float
    codes : (m,) int
        :data:`~conegrasp.cones.models.TYPE_CODES` of each contact.
    mu, mu_s : (m,) float
        Effective friction (after κ).

    Returns
    -------
    (m,) float
    """
    _, d_n, d_t, d_s = movement(u, positions, normals)
    return cone_law(codes, d_n, d_t, d_s, mu, mu_s)


#: the name this function had before (``conegrasp.contacts.margins``)
margins = contact_margins


def margin_grad(ctype: ContactType, mu: float, mu_s: float, u: np.ndarray, r: np.ndarray,
                n: np.ndarray):
    """ζ_i and its gradients with respect to u, r and n.

    Returns
    -------
    zeta : float
    g_u : (6,) float
    g_r : (3,) float
    g_n : (3,) float
    """
    u = np.asarray(u, float)
    eps, phi = u[:3], u[3:]
    delta = eps + cross(phi, r)
    d_n = float(n @ delta)
    tv = delta - d_n * n
    d_t = float(np.linalg.norm(tv))
    d_s = float(n @ phi)
    zeta, a, b = (float(x) for x in cone_law_partials(TYPE_CODES[ctype], d_n, d_t, d_s, mu, mu_s))
    tau = tv / d_t if d_t > 0 else np.zeros(3)
    # ζ = d_n + a·d_t + b·d_s locally (a = ∂ζ/∂d_t, b = ∂ζ/∂d_s)
    g_delta = n + a * tau
    g_n = delta - a * d_n * tau + b * phi
    g_phi_direct = b * n
    g_phi = -skew(r).T @ g_delta + g_phi_direct  # δ = ε − r×φ
    g_r = skew(phi).T @ g_delta
    return zeta, np.concatenate([g_delta, g_phi]), g_r, g_n
