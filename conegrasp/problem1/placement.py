"""What the Algorithm-1 methods share: ζ_i of contacts placed by region parameters,
unit twists, random and cold starts, progress lines."""

from __future__ import annotations


import numpy as np

from ..cones.margin import contact_margins
from ..grasp import Grasp
from ..uncertain import UncertainGrasp


class Evaluator:
    """ζ_i for contacts placed by region parameters; caches the friction arrays."""

    def __init__(self, problem: UncertainGrasp, kappa: float, regions):
        self.problem = problem
        self.grasp = problem.grasp
        self.regions = regions
        self.mu, self.mu_s = self.grasp.friction(kappa)
        self.codes = self.grasp.codes
        self.types = self.grasp.types
        self.dims = [rg.dim for rg in regions]
        self.offsets = np.concatenate([[0], np.cumsum(self.dims)]).astype(int)
        self.np = int(self.offsets[-1])

    def split(self, p):
        return [p[self.offsets[i]:self.offsets[i + 1]] for i in range(len(self.regions))]

    def placement(self, ps):
        R, N = [], []
        for rg, p in zip(self.regions, ps):
            r, n, _, _ = rg.evaluate(p)
            R.append(r); N.append(n)
        return np.array(R), np.array(N)

    def zetas(self, u, ps):
        R, N = self.placement(ps)
        return contact_margins(u, R, N, self.codes, self.mu, self.mu_s)


def unit(v) -> np.ndarray:
    """v / ‖v‖ as a float array."""
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def cold_set(grasp: Grasp, n_starts: int, rng, nominal_twist) -> list:
    """The cold starts: the nominal fixed-contact ζ* twist, then random twists from ``rng``
    (:func:`random_twist`), ``n_starts`` in all (at least the nominal one)."""
    starts = [np.asarray(nominal_twist, float)]
    while len(starts) < n_starts:
        starts.append(random_twist(grasp, rng))
    return starts


def cold_starts(ev: Evaluator, n_starts: int, rng, warm, nominal_twist) -> list:
    """Initial twists: the cold set (:func:`cold_set`), with the warm twists *added*
    (never replacing a cold start)."""
    starts = cold_set(ev.grasp, n_starts, rng, nominal_twist)
    for w in warm or []:
        w = np.asarray(w, float)
        nw = float(np.linalg.norm(w))
        if nw > 0 and all(abs(float(w @ s)) / (nw * np.linalg.norm(s)) < 1 - 1e-9 for s in starts):
            starts.append(w / nw)
    return starts


def random_twist(grasp: Grasp, rng) -> np.ndarray:
    """A random unit twist, drawn isotropically in the grasp's own frame.

    The velocity at the contacts' centroid c and the rotation (times the
    grasp's characteristic length L) are standard normal; the twist is then
    expressed at the origin (ε = v_c − φ × c). Starts drawn this way do not
    depend on where the user put the origin.
    """
    c = grasp.positions.mean(axis=0)
    L = grasp.scale()
    v_c, w = rng.standard_normal(3), rng.standard_normal(3) / L
    return unit(np.concatenate([v_c - np.cross(w, c), w]))
