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

import math

import numpy as np

from ..numerics import cross, skew
from .models import TYPE_CODES, ContactType


def _penalty(k: int, fric, tors):
    """h of the law ζ = d_n − h for contact code k, from μ d_t and μ_s d_s (floats or arrays)."""
    if k == 0:
        return np.zeros_like(fric) if np.ndim(fric) else 0.0
    if k == 1:
        return fric
    if k == 2:
        return np.maximum(fric, np.abs(tors)) if np.ndim(fric) else max(fric, abs(tors))
    return np.hypot(fric, tors) if np.ndim(fric) else math.hypot(fric, tors)


def _penalty_partials(k: int, fric, tors, mu, mu_s):
    """(∂h/∂d_t, ∂h/∂d_s) of :func:`_penalty` (a supergradient of −h at its kinks)."""
    if k == 0:
        z = np.zeros_like(fric) if np.ndim(fric) else 0.0
        return z, z
    if k == 1:
        return mu + 0.0 * fric, 0.0 * fric
    if k == 2:
        if not np.ndim(fric):
            return (mu, 0.0) if fric >= abs(tors) else (0.0, mu_s * math.copysign(1.0, tors) * (tors != 0))
        side = fric >= np.abs(tors)
        return np.where(side, mu, 0.0), np.where(side, 0.0, mu_s * np.sign(tors))
    if not np.ndim(fric):
        h = math.hypot(fric, tors)
        return (mu * fric / h, mu_s * tors / h) if h > 0 else (0.0, 0.0)
    h = np.hypot(fric, tors)
    safe = np.where(h > 0, h, 1.0)
    return np.where(h > 0, mu * fric / safe, 0.0), np.where(h > 0, mu_s * tors / safe, 0.0)


def _one_code(code):
    """The code if every element of ``code`` is the same (the common case: one contact type
    for all contacts), else None."""
    first = int(code.flat[0]) if code.size else None
    return first if first is not None and bool(np.all(code == first)) else None


def _full(x, shape):
    """x as an array of ``shape`` (broadcast, writable)."""
    x = np.asarray(x, float)
    return x if x.shape == shape else np.array(np.broadcast_to(x, shape))


def _select(code, values):
    """values[k] where code == k (values computed for every k)."""
    return np.select([code == k for k in range(len(values))], values)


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
    float, or a float array of the broadcast shape. One code for all contacts picks
    its branch directly (no per-element selection: the single-contact calls of the
    placements and the NLP's gradients are the hot path).
    """
    fric = mu * d_t
    tors = mu_s * d_s
    if np.ndim(code) == 0:
        return d_n - _penalty(int(code), fric, tors)
    code = np.asarray(code)
    fric, tors = np.broadcast_arrays(fric, tors)
    k = _one_code(code)
    if k is not None:   # the same values as the selection below, without computing all four
        return _full(d_n - _penalty(k, fric, tors),
                     np.broadcast_shapes(code.shape, fric.shape, np.shape(d_n)))
    return d_n - _select(code, [_penalty(k, fric, tors) for k in range(4)])


def cone_law_partials(code, d_n, d_t, d_s, mu, mu_s):
    """ζ_i and its partial (super)derivatives ∂ζ/∂d_t and ∂ζ/∂d_s (∂ζ/∂d_n = 1).

    Returns
    -------
    zeta, dz_dt, dz_ds : floats or arrays of the broadcast shape
    """
    zeta = cone_law(code, d_n, d_t, d_s, mu, mu_s)
    fric = mu * d_t
    tors = mu_s * d_s
    if np.ndim(code) == 0:
        a, b = _penalty_partials(int(code), fric, tors, mu, mu_s)
        return zeta, -a, -b
    code = np.asarray(code)
    fric, tors = np.broadcast_arrays(fric, tors)
    k = _one_code(code)
    if k is not None:
        a, b = _penalty_partials(k, fric, tors, mu, mu_s)
        shape = np.broadcast_shapes(code.shape, fric.shape)
        return zeta, -_full(a, shape), -_full(b, shape)
    parts = [_penalty_partials(k, fric, tors, mu, mu_s) for k in range(4)]
    return (zeta, -_select(code, [np.broadcast_to(p[0], fric.shape) for p in parts]),
            -_select(code, [np.broadcast_to(p[1], fric.shape) for p in parts]))


def margin_from_movement(ctype: ContactType, d: np.ndarray, mu: float, mu_s: float) -> float:
    """Per-contact margin ζ_i from the functional movement d_i (Algorithm 1, step 2).

    Parameters
    ----------
    d : (q_i,) float
        [d_n, d_o, d_t, d_s] truncated to the contact's q_i.
    """
    d = np.asarray(d, dtype=float).tolist()
    d_t = math.hypot(d[1], d[2]) if len(d) >= 3 else 0.0
    d_s = d[3] if len(d) >= 4 else 0.0
    return float(cone_law(TYPE_CODES[ctype], d[0], d_t, d_s, float(mu), float(mu_s)))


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


def point_margin(ctype: ContactType, mu: float, mu_s: float, u, r, n) -> float:
    """ζ_i of one contact at point r with inward unit normal n under twist u, on Python
    floats (the regions' placements evaluate single points in their inner loops); the
    same movement and :func:`cone_law` as :func:`contact_margins`, to round-off."""
    e0, e1, e2, f0, f1, f2 = np.asarray(u, float).tolist()
    rx, ry, rz = np.asarray(r, float).tolist()
    nx, ny, nz = np.asarray(n, float).tolist()
    dx, dy, dz = e0 + (f1 * rz - f2 * ry), e1 + (f2 * rx - f0 * rz), e2 + (f0 * ry - f1 * rx)
    d_n = dx * nx + dy * ny + dz * nz
    tx, ty, tz = dx - d_n * nx, dy - d_n * ny, dz - d_n * nz
    return float(cone_law(TYPE_CODES[ctype], d_n, math.sqrt(tx * tx + ty * ty + tz * tz),
                          nx * f0 + ny * f1 + nz * f2, mu, mu_s))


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
