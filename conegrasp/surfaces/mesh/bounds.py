"""Upper bounds of ζ_i over the faces of a mesh region, to order and prune them.

ζ_i is concave on each face's plane with the face's flat normal, so a supergradient at
any point of the plane bounds it above (:func:`flat_supergradient`); with smooth normals
the bound adds how much ζ_i can change when the normal moves (:func:`normal_change`),
refined on a regular split of each face (:data:`SMOOTH_BOUND_SPLIT`). :class:`FaceBounds`
is a part of :class:`~conegrasp.surfaces.mesh.region.MeshRegion`.
"""

from __future__ import annotations

import numpy as np

from ...cones.margin import cone_law_partials
from ...cones.models import TYPE_CODES, ContactType
from ...numerics import cross

SMOOTH_BOUND_SPLIT = 4
"""Before a face is polished with interpolated normals, its bound is refined on the
``SMOOTH_BOUND_SPLIT²`` sub-triangles of a regular split (:meth:`FaceBounds._split_bounds`):
each sub-triangle's own reference normal makes the normal-change term about
``SMOOTH_BOUND_SPLIT`` times smaller, so fewer faces need the polish, for about
``SMOOTH_BOUND_SPLIT²`` times the bound's work (measured by
``experiments/bench_mesh_scaling.py``)."""


def split_weights(n: int) -> np.ndarray:
    """(n², 3, 3) barycentric weights of the corners of the n² sub-triangles of a
    regular split of a triangle (sub-corner = weights @ corners)."""
    def w(i, k):
        return np.array([n - i - k, i, k], float) / n
    tris = []
    for i in range(n):
        for k in range(n - i):
            tris.append([w(i, k), w(i + 1, k), w(i, k + 1)])
            if i + k <= n - 2:
                tris.append([w(i + 1, k), w(i + 1, k + 1), w(i, k + 1)])
    return np.array(tris)


SPLIT_WEIGHTS = split_weights(SMOOTH_BOUND_SPLIT)
"""The barycentric corner weights of the split of :data:`SMOOTH_BOUND_SPLIT`."""


def flat_supergradient(ctype: ContactType, mu: float, mu_s: float, phi, delta, n, D):
    """ζ_i with the fixed normals n at movements δ, and a supergradient in the in-face
    coordinates p2 (``D`` = dδ/dp2, shape (..., 2, 3)); leading axes broadcast.

    With a fixed normal n, d_s = nᵀφ does not depend on p2, ∂d_n/∂p2 = Dᵀn and
    ∂d_t/∂p2 = Dᵀ(δ − d_n n)/d_t, so ∂ζ/∂p2 = ∂d_n/∂p2 + (∂ζ/∂d_t) ∂d_t/∂p2
    (:func:`~conegrasp.cones.margin.cone_law_partials`). At d_t = 0 the second
    term is dropped (0 is a supergradient of −μ d_t there).

    Returns
    -------
    zeta, g, d_n, d_t
    """
    dn = np.einsum("...j,...j->...", delta, n)
    tv = delta - dn[..., None] * n                                           # tangential δ
    dt = np.linalg.norm(tv, axis=-1)
    zeta, dz_dt, _ = cone_law_partials(TYPE_CODES[ctype], dn, dt, n @ phi, mu, mu_s)
    w = np.where(dt > 0, dz_dt / np.where(dt > 0, dt, 1.0), 0.0)           # ∂ζ/∂d_t / d_t
    g = np.einsum("...kj,...j->...k", D, n) + w[..., None] * np.einsum("...kj,...j->...k", D, tv)
    return zeta, g, dn, dt


def normal_change(ctype: ContactType, mu: float, mu_s: float, movement, reach,
                  phi_norm: float, e):
    """Upper bound of how much ζ_i changes on a piece when its normal moves from a
    reference n to any n' with ‖n' − n‖ ≤ e.

    Every cone law is ζ_i = d_n − h(d_t, d_s) with h Lipschitz (μ in d_t, μ_s in
    d_s), so the change is at most
    |Δd_n| + μ|Δd_t| + μ_s|Δd_s| ≤ (|d_n| e/2 + d_t) e + μ ‖δ‖ e + μ_s ‖φ‖ e
    (|δ·Δn| = |d_n (n·n' − 1) + t·n'|, 1 − n·n' = e²/2, |t·n'| ≤ d_t e; the two
    tangent projectors differ by sin θ ≤ e in norm). ``movement`` = (d_n, d_t, ‖δ‖) is
    taken at one point of the piece; ``reach`` = ‖φ‖ × the piece's
    distance from it bounds how much each of them moves over the piece.
    """
    dn, dt, dnorm = movement
    lip = (np.abs(dn) + reach) * 0.5 * e + (dt + reach)
    if ctype is not ContactType.FPC:
        lip = lip + mu * (dnorm + reach) + (mu_s * phi_norm if ctype.is_soft else 0.0)
    return lip * e


class FaceBounds:
    """The face bounds of a :class:`~conegrasp.surfaces.mesh.region.MeshRegion`."""

    def _face_bounds(self, u, ctype: ContactType, mu: float, mu_s: float,
                     smooth: bool | None = None) -> np.ndarray:
        """(k,) upper bounds of ζ_i(u, ·) over each face's piece: the flat bound of
        :meth:`_face_bound_parts`, plus its normal-change term with smooth normals
        (``smooth``: default the region's mode; False gives the flat bound)."""
        flat, change = self._face_bound_parts(u, ctype, mu, mu_s,
                                              self.smooth if smooth is None else smooth)
        return flat if change is None else flat + change

    def _face_bound_parts(self, u, ctype: ContactType, mu: float, mu_s: float, smooth: bool):
        """((k,) flat bounds, (k,) normal-change terms or None): supergradient bounds of
        ζ_i(u, ·) over each face's piece with the face's flat normal, and (``smooth``)
        how much the smooth normal can add to them.

        ζ_i is concave on each face's plane, so its linearisation at any point
        of the plane bounds it above. Two bounds are taken and the smaller
        kept: at the disc centre c_f over the disc (ζ + ‖g‖ a_f), and at the
        triangle's centroid over the triangle (ζ + max over the three corners
        of g·(v − centroid)) — the second is what makes pruning work on fine
        meshes, where a face is much smaller than the disc.
        """
        u = np.asarray(u, float)
        eps, phi = u[:3], u[3:]
        X, rel, R_tri = self._bound_geometry()
        # both linearisation points of every face in one pass: [disc centres, centroids]
        delta = eps + cross(phi, X)                                              # (2, k, 3)
        D = cross(phi[None, None, :], np.transpose(self.frames, (0, 2, 1)))      # (k, 2, 3)
        zeta, g, dn, dt = flat_supergradient(ctype, mu, mu_s, phi, delta, self.normals, D)
        bound_disc = zeta[0] + np.linalg.norm(g[0], axis=1) * self.disc_radius
        bound_tri = zeta[1] + np.max(np.einsum("kvj,kj->kv", rel, g[1]), axis=1)
        use_tri = bound_tri < bound_disc
        bound = np.where(use_tri, bound_tri, bound_disc)
        if not smooth:
            return bound, None
        # the smooth normal n' of a face is within normal_dev of its flat normal
        # (normal_change), with d_n, d_t, ‖δ‖ taken where the bound was linearised
        d0 = np.where(use_tri[:, None], delta[1], delta[0])
        reach = np.linalg.norm(phi) * np.where(use_tri, R_tri, self.disc_radius)
        at = (np.where(use_tri, dn[1], dn[0]), np.where(use_tri, dt[1], dt[0]),
              np.linalg.norm(d0, axis=1))
        return bound, normal_change(ctype, mu, mu_s, at, reach, np.linalg.norm(phi),
                                    self.normal_dev)

    def _bound_geometry(self):
        """The linearisation points of :meth:`_face_bound_parts`, built on first use:
        X (2, k, 3) the disc centres and the triangles' centroids, the corners relative
        to the centroid (k, 3, 2) in-face, and the largest corner distance (k,)."""
        if self._bound_geo is None:
            P = self._tri2d                                                      # (k, 3, 2)
            p0 = P.mean(axis=1)                                                  # (k, 2)
            x_t = self.disc_center + np.einsum("kij,kj->ki", self.frames, p0)
            rel = P - p0[:, None, :]
            self._bound_geo = (np.stack([self.disc_center, x_t]), rel,
                               np.max(np.linalg.norm(rel, axis=2), axis=1))
        return self._bound_geo

    def _split_geometry(self):
        """Per face and sub-triangle (:data:`SMOOTH_BOUND_SPLIT`), built on first use:
        centroid s (in-face), its point x, its smooth normal n_S, the largest corner
        distance e_S of the smooth normal from n_S, and the corners relative to s."""
        if self._split is None:
            V = np.einsum("svc,kcx->ksvx", SPLIT_WEIGHTS, self._tri2d)              # (k, m, 3, 2)
            s0 = V.mean(axis=2)                                                # (k, m, 2)

            def nrm(p):   # smooth normal at in-face points p (k, ..., 2)
                m = (np.einsum("kxd,k...d->k...x", self._mA, p)
                     + self._mb.reshape((len(p),) + (1,) * (p.ndim - 2) + (3,)))
                return m / np.linalg.norm(m, axis=-1, keepdims=True)
            n = nrm(s0)
            e = np.max(np.linalg.norm(nrm(V) - n[:, :, None, :], axis=3), axis=2)
            x = self.disc_center[:, None, :] + np.einsum("kjx,kmx->kmj", self.frames, s0)
            rel = V - s0[:, :, None, :]
            self._split = (s0, x, n, e, rel, np.max(np.linalg.norm(rel, axis=3), axis=2))
        return self._split

    def _split_bounds(self, u, ctype: ContactType, mu: float, mu_s: float) -> np.ndarray:
        """(k,) upper bounds of the smooth-normal ζ_i over each face ∩ disc, finer than
        :meth:`_face_bounds`.

        Each face is split into sub-triangles S (:data:`SMOOTH_BOUND_SPLIT`). On
        each, with its reference normal n_S (the smooth normal at its centroid
        s), ζ_i(x, n_S) is concave on the face's plane, so ζ_i(s) + g·(p − s)
        bounds it (g a supergradient, p over S and over the disc); the smooth
        normal n' differs from n_S by at most e_S, the largest corner distance
        (the normals of S form a spherical triangle in a small cap), and the
        change of ζ_i with the normal is bounded as in :meth:`_face_bounds`
        with e_S in place of the face's normal deviation.
        """
        s0, x, n, e, rel, R = self._split_geometry()
        eps, phi = u[:3], u[3:]
        delta = eps + cross(phi, x)                                        # (k, m, 3)
        D = cross(phi, np.transpose(self.frames, (0, 2, 1)))[:, None]      # (k, 1, 2, 3)
        zeta, g, dn, dt = flat_supergradient(ctype, mu, mu_s, phi, delta, n, D)  # g (k, m, 2)
        lin_tri = np.max(np.einsum("kmvx,kmx->kmv", rel, g), axis=2)
        lin_disc = (-np.einsum("kmx,kmx->km", g, s0)
                    + np.linalg.norm(g, axis=2) * self.disc_radius[:, None])
        change = normal_change(ctype, mu, mu_s, (dn, dt, np.linalg.norm(delta, axis=2)),
                               np.linalg.norm(phi) * R, np.linalg.norm(phi), e)
        return np.max(zeta + np.minimum(lin_tri, lin_disc) + change, axis=1)

    def _zeta_grad_at(self, u, ctype: ContactType, mu: float, mu_s: float, p2):
        """ζ_i with each face's flat normal at in-face points p2 (k, 2), a supergradient
        in p2 (k, 2) (:func:`flat_supergradient`) and the movement δ (k, 3) there."""
        eps, phi = u[:3], u[3:]
        x = self.disc_center + np.einsum("kij,kj->ki", self.frames, p2)
        delta = eps[None, :] + cross(phi[None, :], x)                         # (k, 3)
        D = cross(phi[None, None, :], np.transpose(self.frames, (0, 2, 1)))    # (k, 2, 3)
        zeta, g, _, _ = flat_supergradient(ctype, mu, mu_s, phi, delta, self.normals, D)
        return zeta, g, delta
