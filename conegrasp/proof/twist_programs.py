"""The second-order cone programs of the twist certificate (:mod:`.twist`), solved by Clarabel.

:class:`CellProgram` minimises a cell's bound over the contact forces and
:func:`translation_certificate` realises the six unit forces ±e_j (:func:`.twist_primal.
primal_witness` maximises the separating margin at a fixed rotation over the flat pieces, with
:class:`Rows`). Their answers are never trusted: :mod:`.twist_model` recomputes them in numpy.
"""

from __future__ import annotations

import math

import numpy as np

from ..cones.models import ContactType, tangent_frame
from ..errors import SolverError
from ..solvers.clarabel_ import (CSC, NonnegativeCone, SecondOrderCone, ZeroCone, settings,
                                 status_of)
from .twist_model import (ContactTilt, TranslationProof, cross_matrix, force_rows, nrm, round_parts,
                          support_bound, torsion,
                          check_translation, cone_margin, robust_margin)

_EYE3 = np.eye(3)

BUFFER = 1e-10
"""Slack demanded of each cone inequality in the programs (normalised force units)."""

_SETTINGS = settings(1e-8, max_iter=100, refine=False)


def _cone_rows(prog, tc, X, aux):
    """x ∈ K (the contact's cone, shrunk where the normal turns) with a small buffer."""
    n = X[0]
    if not tc.groups:
        prog.nn.append(prog.row({n: 1.0}, -BUFFER))
        return
    if tc.type is ContactType.SFCL and len(tc.groups) == 2:
        coefs = {n: 1.0}
        for (idx, fac), a in zip(tc.groups, aux):
            coefs[a] = coefs.get(a, 0.0) - fac
            if len(idx) == 1:
                prog.nn.append(prog.row({a: 1.0, X[idx[0]]: -1.0}))
                prog.nn.append(prog.row({a: 1.0, X[idx[0]]: 1.0}))
            else:
                prog.soc.append([prog.row({a: 1.0})] + [prog.row({X[r]: 1.0}) for r in idx])
        prog.nn.append(prog.row(coefs, -BUFFER))
        return
    blk = [prog.row({n: 1.0}, -BUFFER)]
    for idx, fac in tc.groups:
        blk += [prog.row({X[r]: fac}) for r in idx]
    prog.soc.append(blk)


def _layout_vars(tcs):
    """Variable indices of the translation program: per contact x and SFCl auxiliaries."""
    k = 0
    lay = []
    for tc in tcs:
        d = {"x": list(range(k, k + tc.q))}
        k += tc.q
        if tc.type is ContactType.SFCL and len(tc.groups) == 2:
            d["aux"] = [k, k + 1]
            k += 2
        else:
            d["aux"] = []
        lay.append(d)
    return lay, k


class Rows:
    """Dense rows of Clarabel's s = b − A z, by cone (zero, nonnegative, second-order): each
    row is (coefficients, constant), meaning the cone's entry const + coefficients·z."""

    def __init__(self, n):
        self.n = n
        self.zero, self.nn, self.soc = [], [], []

    def row(self, coefs: dict, const: float = 0.0):
        a = np.zeros(self.n)
        for k, v in coefs.items():
            a[k] += v
        return a, const

    def vec(self, pairs, const=0.0):
        return self.row(dict_sum(pairs), const)

    def dense_row(self, cols, vec, const=0.0):
        a = np.zeros(self.n)
        np.add.at(a, np.asarray(cols, int), np.asarray(vec, float))
        return a, const

    def block(self, head, rows):
        """SOC: head ≥ ‖rows‖ (head and rows as (vector, const))."""
        self.soc.append([head] + rows)

    def solve(self, c):
        import clarabel

        rows = self.zero + self.nn + [r for blk in self.soc for r in blk]
        A = -np.array([r[0] for r in rows])
        b = np.array([r[1] for r in rows], float)
        cones = []
        if self.zero:
            cones.append(ZeroCone(len(self.zero)))
        if self.nn:
            cones.append(NonnegativeCone(len(self.nn)))
        cones += [SecondOrderCone(len(blk)) for blk in self.soc]
        solver = clarabel.DefaultSolver(CSC.empty(self.n), np.asarray(c, float),
                                        CSC.from_dense(A), b, cones, _SETTINGS)
        sol = solver.solve()
        return status_of(sol), np.asarray(sol.x)

    def solution(self, c):
        """The minimiser of c·z, or None when Clarabel has no solution (or fails)."""
        try:
            st, z = self.solve(c)
        except SolverError:
            return None
        return z if st in ("Solved", "AlmostSolved") else None


def dict_sum(pairs) -> dict:
    out = {}
    for k, v in pairs:
        out[k] = out.get(k, 0.0) + v
    return out


class CellProgram:
    """The cell SOCP of one product: minimise the bound B of :func:`cell_bound` over the
    forces (x0, x1, x2) of every contact, subject to the robust cone inequalities of
    :func:`robust_margin`, Σ f_k = 0 (k = 0, 1, 2) and Σ x0_n = 1.

    The supports lean with the rotation (:func:`.twist_model.support_bound`): a polygon's tilt
    y_i is a free variable; a round part's is w Bᵀℓ for a direction ℓ given per cell (from the
    parent cell's forces: ``solve(cell, ells)``), with its multiplier λ and the epigraph
    w_t ≥ ‖B‖²_F/(2λ) (a rotated cone). Without ``ells`` the round parts are untilted (λ = 0).

    The rows that do not depend on the cell (cones, balance, norm epigraphs) are built once;
    the cone heads' t-dependent coefficients are set per cell, and only the support and
    torque rows are built per cell. One Clarabel solver per mode (tilted or not) is kept and
    updated in place.
    """

    def __init__(self, tcs):
        self.tcs = tcs
        idx = []
        n = 0

        def new(k):
            nonlocal n
            out = list(range(n, n + k))
            n += k
            return out

        for tc in tcs:
            d = {"x": [new(tc.q) for _ in range(3)], "an": new(1)[0]}
            d["ag"] = new(len(tc.groups)) if tc.type is ContactType.SFCL else new(1)
            d["w"] = new(len(tc.groups)) if tc.type is ContactType.SFCL else []
            if tc.kind != "fixed":
                d["ff"] = new(1)[0]
            if tc.kind == "poly":
                d["h"], d["y"] = new(1), new(2)
            elif tc.kind != "fixed":
                d["parts"] = [(slot, M, wt, new(1)[0], new(1)[0], new(1)[0], new(1)[0])
                              for slot, M, wt in round_parts(tc)]   # (…, h0, h1, λ, w_t)
            if tc.eta > 0 and tc.idx("s") is not None:
                d["a"] = new(2)
            idx.append(d)
        self.e1, self.e2 = new(1)[0], new(1)[0]
        self.n, self.idx = n, idx
        P = Rows(n)
        self.tslots = []                 # (row array, column, coefficient of t)
        T = [np.zeros((3, n)) for _ in range(3)]
        Fr = [np.zeros((3, n)) for _ in range(3)]
        norm = np.zeros(n)
        for tc, d in zip(tcs, idx):
            X = d["x"]
            for k in range(3):
                T[k][:, X[k]] += tc.Gh[3:]
                Fr[k][:, X[k]] += tc.F
            norm[X[0][0]] = 1.0
            self._cone(P, tc, d)
            if tc.kind != "fixed":
                P.block(P.vec([(d["ff"], 1.0)]), [P.vec([(X[k][r], 1.0)]) for k in (1, 2)
                                                  for r in force_rows(tc)])
            if "a" in d:
                a0, a1 = d["a"]
                s_ = X[0][tc.idx("s")]
                P.nn.append(P.vec([(a0, 1.0), (s_, -1.0)]))
                P.nn.append(P.vec([(a0, 1.0), (s_, 1.0)]))
                P.block(P.vec([(a1, 1.0)]), [P.vec([(d["x"][1][tc.idx("s")], 1.0)]),
                                             P.vec([(d["x"][2][tc.idx("s")], 1.0)])])
        for k in range(3):
            for r in range(3):
                P.zero.append((Fr[k][r].copy(), 0.0))
        P.zero.append((norm, -1.0))
        self.T = T
        self.static = P
        # the static rows stacked once; the t-dependent coefficients located in the stack
        rows = [r for r in P.zero + P.nn] + [r for blk in P.soc for r in blk]
        self.S = np.array([r[0] for r in rows])
        self.Sb = np.array([r[1] for r in rows], float)
        where = {id(r[0]): k for k, r in enumerate(rows)}
        self.tslot_idx = [(where[id(row)], col, coef) for row, col, coef in self.tslots]
        self.P0 = CSC.empty(n)
        for d in idx:                       # index arrays (faster fancy indexing)
            d["x"] = [np.asarray(xk) for xk in d["x"]]
        self.cones0 = [ZeroCone(len(P.zero))] + \
            ([NonnegativeCone(len(P.nn))] if P.nn else []) + \
            [SecondOrderCone(len(blk)) for blk in P.soc]
        self._mode = {}                     # tilted? -> dict(nd, b, cones, pat, solver)

    def _cone(self, P, tc, d):
        """Robust cone rows of :func:`robust_margin` (the t coefficients are slots)."""
        X0, X1, X2 = d["x"]
        n_ = P.n
        an = d["an"]
        P.block(P.vec([(an, 1.0)]), [P.vec([(X1[0], 1.0)]), P.vec([(X2[0], 1.0)])])
        head = np.zeros(n_)
        head[X0[0]] = 1.0
        self.tslots.append((head, an, -1.0))
        if not tc.groups:
            P.nn.append((head, -BUFFER))
            return
        if tc.type is ContactType.SFCL and len(tc.groups) == 2:
            for (gidx, f), ag, w in zip(tc.groups, d["ag"], d["w"]):
                P.block(P.vec([(ag, 1.0)]), [P.vec([(X[r], f)]) for X in (X1, X2) for r in gidx])
                P.block(P.vec([(w, 1.0)]), [P.vec([(X0[r], f)]) for r in gidx])
                self.tslots.append((head, ag, -1.0))
                head[w] -= 1.0
            P.nn.append((head, -BUFFER))
            return
        ag = d["ag"][0]
        P.block(P.vec([(ag, 1.0)]), [P.vec([(X[r], f)]) for X in (X1, X2)
                                      for gidx, f in tc.groups for r in gidx])
        self.tslots.append((head, ag, -1.0))
        P.block((head, -BUFFER), [P.vec([(X0[r], f)]) for gidx, f in tc.groups for r in gidx])

    def _dyn_rows(self, tilted: bool) -> int:
        """Rows of the per-cell blocks (supports and torques), in :meth:`matrices`' order."""
        rows = 8
        for tc, d in zip(self.tcs, self.idx):
            if tc.kind == "poly":
                rows += 3 * len(tc.verts)
            for _, M, _, *_ in d.get("parts", ()):
                k = M.shape[0]
                rows += (2 + 3 * k) + (3 if tilted else 2)
        return rows

    def matrices(self, cell, ells=None):
        """The cell's program in Clarabel's form: (c, A dense, b, cones); ``ells`` per contact
        the directions ℓ of its round parts by slot (tilted mode), or None (untilted)."""
        wc, t = cell.geometry()
        b1, b2 = tangent_frame(wc)
        Wc, W1, W2 = cross_matrix(wc), cross_matrix(b1), cross_matrix(b2)
        n = self.n
        nS = len(self.S)
        tilted = ells is not None
        mode = self._mode.setdefault(tilted, {})
        if "nd" not in mode:
            mode["nd"] = self._dyn_rows(tilted)
        Amat = np.zeros((nS + mode["nd"], n))
        S = Amat[:nS]
        S[:] = self.S
        for k, col, coef in self.tslot_idx:
            S[k, col] = coef * t
        c = np.zeros(n)
        pool1, pool2 = np.zeros(n), np.zeros(n)         # Σ_i y_i, by component
        sizes = []                                      # per-cell cone blocks, in row order
        r0 = nS
        for i, (tc, d) in enumerate(zip(self.tcs, self.idx)):
            X = d["x"]
            if "a" in d:
                wgt = math.sqrt(1 + t * t) * tc.eta
                c[d["a"][0]] += wgt
                c[d["a"][1]] += wgt * t
            if tc.kind == "fixed":
                continue
            c[d["ff"]] = tc.s * t * t
            G0 = -Wc @ tc.F                             # x ↦ f × ω_c  (3, q)
            A1, A2 = -W1 @ tc.F, -W2 @ tc.F             # g_k = A_k x0 + G0 x_k
            if tc.kind == "poly":
                V = tc.verts @ tc.E.T                   # (m, 3)
                h = d["h"][0]
                y1, y2 = d["y"]
                c[h] = 1.0
                VG0, VA1, VA2 = V @ G0, V @ A1, V @ A2
                for v in range(len(V)):
                    Amat[r0, h] = 1.0
                    Amat[r0, X[0]] = -VG0[v]
                    Amat[r0 + 1, X[0]] = t * VA1[v]
                    Amat[r0 + 1, X[1]] = t * VG0[v]
                    Amat[r0 + 1, y1] = -t
                    Amat[r0 + 2, X[0]] = t * VA2[v]
                    Amat[r0 + 2, X[2]] = t * VG0[v]
                    Amat[r0 + 2, y2] = -t
                    r0 += 3
                    sizes.append(("q", 3))
                pool1[y1] += 1.0
                pool2[y2] += 1.0
                continue
            for slot, M, wt, h0, h1, lam, wq in d["parts"]:
                k = M.shape[0]
                MG0 = M @ G0
                c[h0] += wt
                Amat[r0, h0] = 1.0
                Amat[r0 + 1:r0 + 1 + k, X[0]] = MG0
                ell = None if not tilted else ells[i][slot]
                if ell is not None:
                    Amat[r0 + 1:r0 + 1 + k, lam] = -t * ell
                r0 += 1 + k
                Amat[r0, h1] = 1.0
                Amat[r0 + 1:r0 + 1 + k, X[0]] = M @ A1
                Amat[r0 + 1:r0 + 1 + k, X[1]] = MG0
                Amat[r0 + 1 + k:r0 + 1 + 2 * k, X[0]] = M @ A2
                Amat[r0 + 1 + k:r0 + 1 + 2 * k, X[2]] = MG0
                r0 += 1 + 2 * k
                sizes += [("q", 1 + k), ("q", 1 + 2 * k)]
                if not tilted:                          # λ = w_t = 0
                    c[h1] += wt * t
                    Amat[r0, lam] = 1.0
                    Amat[r0 + 1, wq] = 1.0
                    r0 += 2
                    sizes.append(("z", 2))
                    continue
                c[lam] += wt * t                        # w(‖a − tλℓ‖ + tλ + t w_t)
                c[wq] += wt * t
                Amat[r0, wq] = Amat[r0, lam] = 1.0      # w_t + λ ≥ ‖(√2 β, w_t − λ)‖
                Amat[r0 + 1, h1] = math.sqrt(2.0)
                Amat[r0 + 2, wq], Amat[r0 + 2, lam] = 1.0, -1.0
                r0 += 3
                sizes.append(("q", 3))
                if ell is not None:                     # y = w (ℓ·M g1, ℓ·M g2)
                    u = wt * (ell @ M)
                    pool1[X[0]] += u @ A1
                    pool1[X[1]] += u @ G0
                    pool2[X[0]] += u @ A2
                    pool2[X[2]] += u @ G0
        T = self.T
        c[self.e1] = t
        c[self.e2] = t * t
        Amat[r0, self.e1] = 1.0
        Amat[r0 + 1] = b1 @ T[0] + wc @ T[1] + pool1
        Amat[r0 + 2] = b2 @ T[0] + wc @ T[2] + pool2
        Amat[r0 + 3, self.e2] = 1.0
        Amat[r0 + 4:r0 + 8] = [b @ T[k] for b in (b1, b2) for k in (1, 2)]
        sizes += [("q", 3), ("q", 5)]
        c += wc @ T[0]
        np.negative(Amat, out=Amat)
        if "b" not in mode:
            mode["b"] = np.concatenate([self.Sb, np.zeros(mode["nd"])])
            mode["cones"] = self.cones0 + [SecondOrderCone(k) if kind == "q" else ZeroCone(k)
                                           for kind, k in sizes]
        return c, Amat, mode["b"], mode["cones"]

    def _pattern(self, tilted: bool):
        """The union of the nonzero positions of A over generic cells (column-major), so that
        one cached solver serves every cell of the product (values updated in place)."""
        rng = np.random.default_rng(0)
        mask = None
        for _ in range(3):
            w = rng.normal(size=3)
            cell = _GenericCell(w / np.linalg.norm(w), 0.5)
            ells = None
            if tilted:
                ells = [[None, None] for _ in self.tcs]
                for e, d in zip(ells, self.idx):
                    for slot, M, *_ in d.get("parts", ()):
                        v = rng.normal(size=M.shape[0])
                        e[slot] = 0.5 * v / np.linalg.norm(v)
            m = self.matrices(cell, ells)[1] != 0
            mask = m if mask is None else mask | m
        cols, rows = np.nonzero(mask.T)
        indptr = np.searchsorted(cols, np.arange(self.n + 1))
        return mask, rows, cols, indptr

    def directions(self, cell, xs) -> list:
        """The tilt directions ℓ for ``cell`` from forces ``xs`` (its parent's): per contact
        and round part, the unit direction of a = M (f0 × ω_c) (zero when f0 × ω_c vanishes)."""
        wc, _ = cell.geometry()
        Wc = cross_matrix(wc)
        out = []
        for tc, d, X in zip(self.tcs, self.idx, xs):
            e = [None, None]
            for slot, M, *_ in d.get("parts", ()):
                a = M @ (-Wc @ (tc.F @ np.asarray(X[0], float)))
                na = nrm(a)
                e[slot] = a * ((1.0 - 1e-12) / na) if na > 1e-300 else np.zeros(M.shape[0])
            out.append(e)
        return out

    def solve(self, cell, ells=None) -> tuple[list | None, float, list | None]:
        """Minimise the cell's bound: per contact (x0, x1, x2), the optimal value and the
        tilts (:class:`ContactTilt` per contact); (None, inf, None) when Clarabel gives no
        solution. Each mode's solver is built at its first cell and updated in place for the
        others (the sparsity pattern is the same)."""
        import clarabel

        c, Amat, bvec, cones = self.matrices(cell, ells)
        mode = self._mode[ells is not None]
        if mode.get("pat") is None:
            mode["pat"] = self._pattern(ells is not None)
        mask, rows, cols, indptr = mode["pat"]
        try:
            if np.any(Amat[~mask]):            # a value outside the pattern: a fresh solver
                mode["solver"] = None
                solver = clarabel.DefaultSolver(self.P0, c, CSC.from_dense(Amat), bvec, cones,
                                                _SETTINGS)
            elif mode.get("solver") is None:
                mode["solver"] = solver = clarabel.DefaultSolver(
                    self.P0, c, CSC(Amat[rows, cols], rows, indptr, Amat.shape), bvec, cones,
                    _SETTINGS)
            else:
                solver = mode["solver"]
                solver.update(q=c, A=np.ascontiguousarray(Amat[rows, cols]))
            sol = solver.solve()
            st = status_of(sol)
        except SolverError:
            mode["solver"] = None
            return None, math.inf, None
        if st not in ("Solved", "AlmostSolved"):
            mode["solver"] = None
            return None, math.inf, None
        z = np.asarray(sol.x)
        tilts = []
        for i, d in enumerate(self.idx):
            tl = ContactTilt()
            if "y" in d:
                tl.y = z[d["y"]].copy()
            if ells is not None and d.get("parts"):
                e, lam = [None, None], [0.0, 0.0]
                for slot, _, _, _, _, lv, _ in d["parts"]:
                    e[slot], lam[slot] = ells[i][slot], max(float(z[lv]), 0.0)
                tl.ells, tl.lams = tuple(e), tuple(lam)
            tilts.append(tl)
        return [[z[xk] for xk in d["x"]] for d in self.idx], float(c @ z), tilts


class _GenericCell:
    """A stand-in cell of a given centre and tan-radius (for the sparsity pattern)."""

    def __init__(self, wc, t):
        self._g = (wc, t)

    def geometry(self):
        return self._g


def solve_cell(tcs, cell, ells=None) -> tuple[list | None, float, list | None]:
    """Minimise the cell's bound B over forces (see :class:`CellProgram`)."""
    return CellProgram(tcs).solve(cell, ells)


def centre_bound(tcs, cell, xs) -> float:
    """The part of the bound that stays at t = 0 (the forces' value at ω_c alone)."""
    wc, _ = cell.geometry()
    Wc = cross_matrix(wc)
    B = 0.0
    T0 = np.zeros(3)
    for tc, X in zip(tcs, xs):
        f = tc.F @ X[0]
        T0 += tc.Gh[3:] @ X[0]
        B += support_bound(tc, -Wc @ f, np.zeros(3), np.zeros(3), 0.0)[0] + \
            tc.eta * abs(torsion(tc, X[0]))
    return B + float(wc @ T0)


def repair(tcs, xs, t) -> list:
    """Raise normal forces whose robust cone inequality round-off left short, then cancel
    the balance residuals on the friction contact with the largest margin."""
    xs = [[np.array(x, float) for x in X] for X in xs]
    margins = []
    for tc, X in zip(tcs, xs):
        m = robust_margin(tc, X, t)
        if m < 0:
            X[0][0] += -m * (1 + 1e-9) + 1e-15 * max(1.0, abs(X[0][0]))
            m = robust_margin(tc, X, t)
        margins.append(m)
    cand = [i for i, tc in enumerate(tcs) if "o" in tc.comps]
    if not cand:
        return xs
    j = max(cand, key=lambda i: margins[i])
    fi = force_rows(tcs[j])
    trial = [x.copy() for x in xs[j]]
    changed = False
    for k in range(3):
        r = sum(tc.F @ X[k] for tc, X in zip(tcs, xs))
        if nrm(r) > 0:
            trial[k][fi] -= tcs[j].F[:, fi].T @ r
            changed = True
    if changed and robust_margin(tcs[j], trial, t) >= 0:
        xs[j] = trial
    return xs


def translation_certificate(tcs) -> TranslationProof | None:
    """Forces realising ±e_j as resultants (None if some target is not realisable)."""
    lay, nv = _layout_vars(tcs)
    xs_all = []
    for j in range(3):
        for sgn in (1.0, -1.0):
            prog = Rows(nv)
            c = np.zeros(nv)
            for tc, d in zip(tcs, lay):
                _cone_rows(prog, tc, d["x"], d["aux"])
                c[d["x"][0]] = 1.0
            Fr = np.zeros((3, nv))
            for tc, d in zip(tcs, lay):
                Fr[:, d["x"]] += tc.F
            for r_ in range(3):
                prog.zero.append((Fr[r_].copy(), -sgn * float(r_ == j)))
            # unused auxiliaries of the layout are pinned to 0
            used = {i for d in lay for i in d["x"] + d["aux"]}
            for i in range(nv):
                if i not in used:
                    prog.zero.append(prog.row({i: 1.0}))
            z = prog.solution(c)
            if z is None:
                return None
            xs = [z[d["x"]].copy() for d in lay]
            for tc, x in zip(tcs, xs):
                m = cone_margin(tc, x)
                if m < 0:
                    x[0] += -m * (1 + 1e-9) + 1e-15 * max(1.0, abs(x[0]))
            xs_all.append(xs)
    return check_translation(tcs, xs_all)

