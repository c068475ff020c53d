"""Fast screening of two-contact grasps: ζ*, its unit-free form and μ_min for many pairs at once.

The planner's hot path (:mod:`conegrasp.plan`, step 2) scores hundreds of two-pad
candidates with the fixed-contact scores ``zeta0``, ``quality_normalized`` and ``mu_min``.
The oracle (:class:`conegrasp.oracle.Oracle`) answers each with conic programs and their
certificates; for two contacts this module computes the same values from the structure of
the problem, compiled (numba) and batched over the candidates.

The problem
    With Ĝ_i = [a_i, B_i] the scaled wrench columns of contact i (a_i = (n_i, r_i × n_i),
    B_i the friction and torsion columns times μ, μ_s), ζ_i(u) = a_iᵀu − ‖B_iᵀu‖ and
    ζ* = max over ‖u‖ = 1 of min(ζ_1, ζ_2)(u) (DESIGN.md; the oracle's ``zeta_star``).

ζ* for two contacts (:func:`screen_two`; the kernels in :mod:`conegrasp.screen.kernels`)
    The maximiser has one of three shapes, each searched on its own and the best value kept
    (a twist attains it, so it is a lower bound of ζ*, as the oracle's is):

    * *an apex*: contact j sits at its cone's apex (B_jᵀu = 0: it only moves along its
      normal, with no spin) — the pivots about a contact that are the weakest motions of most
      pinches. The twists form ker B_jᵀ (3-dimensional; 4 for a contact without torsion),
      where ζ_j is linear: the unit sphere of the kernel is searched on a grid
      (:data:`APEX_GRID` points) and its best points polished by Newton
      (:func:`_apex`); a contact without torsion also gives twists with both contacts at
      their apexes (:func:`_both_apex`);
    * *both contacts sliding*: a root of the Karush–Kuhn–Tucker system in (u, λ, z)

          λ∇ζ_1(u) + (1 − λ)∇ζ_2(u) = z u,   ζ_1(u) = ζ_2(u),   ‖u‖² = 1,   λ ∈ [0, 1]

      (a symmetric Jacobian from the cones' Hessians −B(I − ŷŷᵀ)Bᵀ/‖Bᵀu‖), by damped Newton
      from :data:`N_STARTS` twists about the contact line (:func:`starts_two`);
    * *one contact alone active* (only when not force-closure; :func:`_single`).

    When force-closure (ζ* < 0) one active contact alone is never a local maximum: its set
    {ζ_i ≥ t} contains the lines of a 2-dimensional kernel, along which the norm grows.
    The raw and the normalised grasp (``quality_normalized``) move their contacts alike
    under a change of twist coordinates (:func:`_to_normalized`), so each search's best twist
    starts a local search in the other.

μ_min for two contacts (the kernel ``_mu_scale``)
    With the friction scale σ (μ, μ_s → σμ, σμ_s), ζ*(σ) falls with σ and μ_min = σ*·μ at
    ζ*(σ*) = 0: a bracket from the line-in-cone guess
    (:func:`conegrasp.problem2.two_contact_mu_hint`), then a secant (Illinois) on ζ*(σ)
    with ζ* tracked from the last twist, and the full search at the bracket's force-closure
    end (a twist with ζ ≥ 0 there moves the bracket and the secant runs again).

What is checked
    ``tests/plan/test_screen.py`` compares the values with the oracle's (``Oracle.test`` for
    ``zeta0`` and ``quality_normalized``, ``minimum_friction`` for ``mu_min``) on random
    two-contact grasps, SFCe and PCwF, the contact models of a parallel jaw's pads: the
    verdicts agree on every grasp; the values on most, the others' ζ* within 10 % (the
    misses seen: a contact without torsion whose maximiser lies on a narrow ridge of its
    apex set; μ_min far above the line-in-cone guess). ``experiments/bench_plan.py`` measures
    the agreement on the planner's own candidates. These values rank candidates; they are
    not certified: the planner scores the grasps it keeps with the oracle and the proofs.
"""

from __future__ import annotations

import numpy as np

from ..numerics import DEFAULT
from .kernels import (APEX_GRID, APEX_POLISH, KKT_TOL, LINE_SEARCH, N_STARTS,  # noqa: F401
                      NEWTON_MAX, SIGMA_MAX, SIGMA_REL_TOL, sphere_grid, sphere_grid4,
                      screen_batch)

MODELS = ("SFCe", "PCwF")
"""Contact models the screening computes (a parallel jaw's pads)."""


# ---------------------------------------------------------------------------
# the scaled wrench columns of many two-contact grasps
# ---------------------------------------------------------------------------

def scaled_columns(positions, normals, mu, mu_s) -> np.ndarray:
    """Ĝ of many two-contact grasps, as the oracle builds it (tangents aside, which ζ ignores).

    Parameters
    ----------
    positions, normals : (g, 2, 3) float
        Contact points and unit inward normals.
    mu : float, (g,) or (g, 2) float
    mu_s : float, (g,) or (g, 2) float
        Torsional friction (a length; 0 for PCwF).

    Returns
    -------
    (g, 6, 8) float
        Per contact four columns: the normal wrench a_i, μ × two tangent wrenches,
        μ_s × the torsion wrench.
    """
    P = np.asarray(positions, float)
    N = np.asarray(normals, float)
    if P.ndim != 3 or P.shape[1:] != (2, 3) or N.shape != P.shape:
        raise ValueError("positions and normals must be (g, 2, 3)")
    g = P.shape[0]
    mu = _per_contact(mu, g)
    mu_s = _per_contact(mu_s, g)
    helper = np.zeros_like(N)
    use_x = np.abs(N[..., 0]) < 0.9
    helper[use_x, 0] = 1.0
    helper[~use_x, 1] = 1.0
    O = np.cross(helper, N)
    O /= np.linalg.norm(O, axis=-1, keepdims=True)
    T = np.cross(N, O)
    A = np.zeros((g, 6, 8))
    for i in range(2):
        k = 4 * i
        p, n, o, t = P[:, i], N[:, i], O[:, i], T[:, i]
        A[:, :3, k], A[:, 3:, k] = n, np.cross(p, n)
        m = mu[:, i, None]
        A[:, :3, k + 1], A[:, 3:, k + 1] = m * o, m * np.cross(p, o)
        A[:, :3, k + 2], A[:, 3:, k + 2] = m * t, m * np.cross(p, t)
        A[:, 3:, k + 3] = mu_s[:, i, None] * n
    return A


def _per_contact(v, g: int) -> np.ndarray:
    v = np.asarray(v, float)
    if v.ndim == 1:
        v = v[:, None]
    return np.broadcast_to(v, (g, 2)).astype(float)


def starts_two(positions) -> np.ndarray:
    """:data:`N_STARTS` unit starting twists per grasp, (g, N_STARTS, 6).

    In the frame of the contact line (x from contact 1 to 2, y, z perpendicular), about the
    contacts' centroid c (a rotation φ about c is the twist (−φ × c, φ)): the rotations ±x
    about the contact line, and that rotation mixed with a translation along ±x. The
    maximisers where both contacts slide (not at an apex, :func:`_apex`) were reached from
    these on the test grasps (``tests/plan/test_screen.py``).
    """
    P = np.asarray(positions, float)
    g = P.shape[0]
    c = P.mean(axis=1)
    x = P[:, 1] - P[:, 0]
    L = np.linalg.norm(x, axis=1)
    x /= np.where(L > 0, L, 1.0)[:, None]
    helper = np.where((np.abs(x[:, :1]) < 0.9), np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    y = np.cross(x, helper)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z = np.cross(x, y)
    h = 0.5 * np.where(L > 0, L, 1.0)[:, None]

    def rot(w):
        return np.concatenate([-np.cross(w, c), w], axis=1)

    def trans(v):
        return np.concatenate([v, np.zeros_like(v)], axis=1)

    S = [rot(x), rot(-x), trans(x) + rot(x), trans(x) - rot(x)]
    S = np.stack(S, axis=1)
    assert S.shape == (g, N_STARTS, 6)
    return S / np.linalg.norm(S, axis=2, keepdims=True)



# public front
# ---------------------------------------------------------------------------

def screen_two(positions, normals, mu, mu_s, *, zeta0: bool = True, quality: bool = True,
               mu_min: bool = True) -> dict:
    """The screening scores of many two-contact grasps (module docstring).

    Parameters
    ----------
    positions, normals : (g, 2, 3) float
        Contact points and unit inward normals.
    mu, mu_s : float, (g,) or (g, 2) float
        Friction μ and torsional friction μ_s (a length; 0 for PCwF).
    zeta0, quality, mu_min : bool
        Which scores to compute.

    Returns
    -------
    dict of (g,) float arrays
        ``zeta0`` (ζ*; with ``twist`` (g, 6), its unit twist), ``quality_normalized`` (ζ* of
        the grasp in units of L from the contacts' centroid, :mod:`conegrasp.quality`),
        ``mu_min`` (inf when never force-closure) and ``force_closure`` (ζ* below minus the
        oracle's zero margin, :class:`~conegrasp.numerics.Tolerances`; from
        ``quality_normalized`` when ``zeta0`` is off), as asked.
    """
    P = np.asarray(positions, float)
    N = np.asarray(normals, float)
    A = scaled_columns(P, N, mu, mu_s)
    g = len(P)
    C = P.mean(axis=1)
    Ls = np.max(np.linalg.norm(P - C[:, None], axis=2), axis=1)
    Ls = np.where(Ls > 0, Ls, 1.0)
    muc = _per_contact(mu, g)
    msc = _per_contact(mu_s, g)
    Pn, msn = normalized(P, msc)
    An = scaled_columns(Pn, N, muc, msn)
    mu_ref = muc.max(axis=1)
    guess = _hint(P, N) / np.where(mu_ref > 0, mu_ref, 1.0)
    OUT = np.full((g, 9), np.nan)
    want = np.array([zeta0, quality or mu_min, mu_min])
    if g:
        AA = np.ascontiguousarray(np.stack([A, An], axis=1))
        SS = np.ascontiguousarray(np.stack([starts_two(P), starts_two(Pn)], axis=1))
        screen_batch(AA, SS, np.ascontiguousarray(C), Ls, guess, 2.0 * DEFAULT.zero_margin,
                     want, OUT)
    Z, QN, MU, U = OUT[:, 0], OUT[:, 1], OUT[:, 2], OUT[:, 3:9]
    out = {}
    if zeta0:
        out["zeta0"], out["twist"] = Z, U
    if quality:
        out["quality_normalized"] = QN
    if mu_min:
        no_torsion = ~np.any(msc > 0, axis=1)      # two point contacts: never force-closure
        out["mu_min"] = np.where(no_torsion | (mu_ref <= 0), np.inf, MU * mu_ref)
    # the oracle's zero margin: ζ ≥ −zero_margin × scale is a consistent motion
    size = 1.0 + np.max(np.linalg.norm(P - P.mean(axis=1, keepdims=True), axis=2), axis=1)
    out["force_closure"] = (Z < -DEFAULT.zero_margin * size if zeta0
                            else QN < -2.0 * DEFAULT.zero_margin)
    return out


def zeta_two(positions, normals, mu, mu_s) -> tuple[np.ndarray, np.ndarray]:
    """ζ* of many two-contact grasps and its unit twists: ((g,), (g, 6)) (:func:`screen_two`)."""
    r = screen_two(positions, normals, mu, mu_s, quality=False, mu_min=False)
    return r["zeta0"], r["twist"]


def mu_min_two(positions, normals, mu, mu_s) -> np.ndarray:
    """μ_min of many two-contact grasps (:func:`screen_two`): the smallest μ of the contact
    with the largest μ0, all μ and μ_s scaled together, at which the grasp is force-closure
    (as :func:`conegrasp.batch.minimum_friction`); inf when never."""
    return screen_two(positions, normals, mu, mu_s, zeta0=False, quality=False)["mu_min"]


def _hint(P, N) -> np.ndarray:
    """max_i tan θ_i, θ_i between n_i and the line to the other contact (inf if a normal
    points away): :func:`conegrasp.batch.two_contact_mu_hint`, batched."""
    d = P[:, 1] - P[:, 0]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    c = np.stack([np.einsum("ij,ij->i", N[:, 0], d), -np.einsum("ij,ij->i", N[:, 1], d)], 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(c > 0, np.sqrt(np.maximum(0.0, 1 - c * c)) / np.where(c > 0, c, 1.0), np.inf)
    return t.max(axis=1)


def normalized(positions, mu_s) -> tuple[np.ndarray, np.ndarray]:
    """Positions and μ_s in units of L from the contacts' centroid
    (:func:`conegrasp.quality.normalized_grasp`, batched): ((g, 2, 3), (g, 2))."""
    P = np.asarray(positions, float)
    c = P.mean(axis=1, keepdims=True)
    L = np.max(np.linalg.norm(P - c, axis=2), axis=1)
    L = np.where(L > 0, L, 1.0)
    return (P - c) / L[:, None, None], _per_contact(mu_s, len(P)) / L[:, None]
