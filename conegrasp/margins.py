"""ζ_i(u, r, n) with exact gradients, for the NLP form of Algorithm 1.

With δ = ε + φ × r (12), d_n = nᵀδ, d_t = ‖δ − d_n n‖ (the tangential part,
independent of the choice of o, t), d_s = nᵀφ (13):

    ∂δ/∂ε = I,  ∂δ/∂φ = −[r]×,  ∂δ/∂r = [φ]×
    ∇_δ d_n = n,           ∇_n d_n = δ
    ∇_δ d_t = τ,           ∇_n d_t = −d_n τ,     τ = (δ − d_n n)/d_t
    ∇_φ d_s = n,           ∇_n d_s = φ

At d_t = 0 (or h = 0 for SFCe) a subgradient (τ = 0) is returned.
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import cross

from .contacts import ContactType


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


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
    eps, phi = u[:3], u[3:]
    delta = eps + cross(phi, r)
    d_n = float(n @ delta)
    # gradient pieces wrt (delta, n) for d_n
    gd_delta = n.copy()
    gd_n = delta.copy()
    gd_phi_direct = np.zeros(3)
    if ctype is not ContactType.FPC:
        tv = delta - d_n * n
        d_t = float(np.linalg.norm(tv))
        tau = tv / d_t if d_t > 0 else np.zeros(3)
        d_s = float(n @ phi)
        if ctype is ContactType.PCWF:
            gd_delta = gd_delta - mu * tau
            gd_n = gd_n + mu * d_n * tau
            zeta = d_n - mu * d_t
        elif ctype is ContactType.SFCE:
            h = math.hypot(mu * d_t, mu_s * d_s)
            zeta = d_n - h
            if h > 0:
                a, b = mu * mu * d_t / h, mu_s * mu_s * d_s / h
                gd_delta = gd_delta - a * tau
                gd_n = gd_n + a * d_n * tau - b * phi
                gd_phi_direct = -b * n
        else:  # SFCl
            if mu * d_t >= mu_s * abs(d_s):
                zeta = d_n - mu * d_t
                gd_delta = gd_delta - mu * tau
                gd_n = gd_n + mu * d_n * tau
            else:
                sg = math.copysign(1.0, d_s)
                zeta = d_n - mu_s * abs(d_s)
                gd_n = gd_n - mu_s * sg * phi
                gd_phi_direct = -mu_s * sg * n
    else:
        zeta = d_n
    g_eps = gd_delta
    g_phi = -_skew(r).T @ gd_delta + gd_phi_direct  # δ = ε − r×φ
    g_r = _skew(phi).T @ gd_delta
    return float(zeta), np.concatenate([g_eps, g_phi]), g_r, gd_n
