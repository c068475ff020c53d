"""Cells of the sphere of rotation axes: radial projections of dyadic squares of the cube's faces."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

START_LEVEL = 0
"""Cube-face squares are split this many times before the branching starts (0: the six faces;
their forces give the first tilt directions of the supports, and the wedge at 98 % of ρ^S
needs 100 SOCPs from the faces against 118 from 24 cells)."""

_FACES = [(a, s) for a in range(3) for s in (1.0, -1.0)]


@dataclass(frozen=True)
class Cell:
    """The radial projection of a dyadic square of one face of the cube [−1, 1]³.

    ``face`` 0..5 (axis ``face // 2``, sign + for even), ``level`` the square's depth, (i, j)
    its index: the square [−1 + 2i/2^level, −1 + 2(i+1)/2^level] × (the same in j).
    """

    face: int
    level: int
    i: int
    j: int

    def _axes(self):
        a, s = _FACES[self.face]
        e = np.eye(3)
        return s * e[a], e[(a + 1) % 3], e[(a + 2) % 3]

    def _dir(self, alpha, beta):
        n, e1, e2 = self._axes()
        d = n + alpha * e1 + beta * e2
        return d / np.linalg.norm(d)

    def bounds(self):
        h = 2.0 / (1 << self.level)
        return (-1 + h * self.i, -1 + h * (self.i + 1)), (-1 + h * self.j, -1 + h * (self.j + 1))

    def geometry(self):
        """(ω_c, t): the centre direction and tan of the largest angle to a corner (every
        direction of the cell is within that angle: the cone of directions within an angle
        below 90° of ω_c is convex and holds the corners, so the whole square)."""
        return _geometry(self)

    def _geometry(self):
        (a0, a1), (b0, b1) = self.bounds()
        wc = self._dir(0.5 * (a0 + a1), 0.5 * (b0 + b1))
        cos = min(float(self._dir(a, b) @ wc) for a in (a0, a1) for b in (b0, b1))
        cos = min(1.0, max(cos, 1e-300))
        t = math.sqrt(max(0.0, 1.0 - cos * cos)) / cos
        return wc, t * (1 + 1e-12) + 1e-15

    def children(self):
        return [Cell(self.face, self.level + 1, 2 * self.i + di, 2 * self.j + dj)
                for di in (0, 1) for dj in (0, 1)]


@functools.lru_cache(maxsize=1 << 16)
def _geometry(cell: Cell):
    wc, t = cell._geometry()
    wc.setflags(write=False)
    return wc, t


def start_cells(level: int = START_LEVEL) -> list[Cell]:
    n = 1 << level
    return [Cell(f, level, i, j) for f in range(6) for i in range(n) for j in range(n)]


def complement(cells) -> list[Cell]:
    """The dyadic cells that, with ``cells`` (no two overlapping), tile the sphere."""
    have = {(c.face, c.level, c.i, c.j) for c in cells}
    anc = set()
    for c in cells:
        lv, i, j = c.level, c.i, c.j
        while lv > 0:
            lv, i, j = lv - 1, i // 2, j // 2
            anc.add((c.face, lv, i, j))
    out = []
    todo = [Cell(f, 0, 0, 0) for f in range(6)]
    while todo:
        c = todo.pop()
        key = (c.face, c.level, c.i, c.j)
        if key in have:
            continue
        if key in anc:
            todo += c.children()
        else:
            out.append(c)
    return out


def covers_sphere(cells) -> bool:
    """Do the dyadic cells tile all six cube faces (no overlaps, no gaps)?"""
    by_face = {}
    for c in cells:
        by_face.setdefault(c.face, []).append(c)
    if set(by_face) != set(range(6)):
        return False
    for cs in by_face.values():
        keys = {(c.level, c.i, c.j) for c in cs}
        if len(keys) != len(cs):
            return False
        top = max(c.level for c in cs)
        if sum(4 ** (top - c.level) for c in cs) != 4 ** top:
            return False
        for c in cs:                  # no cell inside another (then the areas tile exactly)
            lv, i, j = c.level, c.i, c.j
            while lv > 0:
                lv, i, j = lv - 1, i // 2, j // 2
                if (lv, i, j) in keys:
                    return False
    return True
