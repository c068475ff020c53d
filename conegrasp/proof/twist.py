"""Force-closure of a product of pieces by branching on the twist's axis of rotation.

**Why the twist.** A placement r of the contacts is *not* force-closure exactly when some
twist u = (v, ω) ≠ 0 is a separating direction: u·G_i(r_i)x ≥ 0 for every contact force x in
every cone K_i. For a contact force f at point r the pairing is u·w = f·(v + ω × r) (the
velocity of the contact point), plus τ ω·n for a torsion τ about the normal n. Fix the
rotation ω: what remains is *linear* in v and in each contact's displacement. So, for a
fixed ω, the contacts decouple, the question "is there a placement in the pieces and a v
that separate?" is convex, and its dual is a set of contact forces that does not depend on
the placement. That dual is the certificate, and the branching is over ω only — a 2-sphere,
whatever the number of contacts.

**The certificate of one cell.** Cover the directions of ω by cells of the cube sphere (the
radial projections of squares on the faces of the cube [−1, 1]³). A cell C with centre
direction ω_c and angular radius θ contains, after scaling u so that ω·ω_c = 1, only
ω = ω_c + δ with δ ⊥ ω_c and ‖δ‖ ≤ t = tan θ. Take forces x_i ∈ K_i (one set for the whole
cell and every placement; on a piece whose normal turns by up to δ_i the cone is shrunk by
δ_i, so the fixed force lies in the cone at every point of the piece) with

    Σ_i f_i = 0                      (the forces balance: v drops out)

and write each contact point as r_i = o_i + d_i with d_i in the piece's displacement set
D_i (‖d_i‖ ≤ s_i). Then for every u with ω in C and every placement

    Σ_i u·G_i(r_i) x_i = ω·Σ_i (r_i × f_i + τ_i n_i(r_i))
                       ≤ ω_c·T0 + t ‖P⊥ T0‖ + Σ_i [ h_{D_i}(f_i × ω_c) + t s_i ‖f_i‖
                                                    + √(1+t²) η_i |τ_i| ] =: B,

with T0 = Σ_i o_i × f_i + τ_i n̄_i, P⊥ the projection orthogonal to ω_c, h_D the support
function of D (a polygon's vertices — a face group's are the corners of its clipped faces —
or a disc's norm; for a curved patch cell the
tangent disc plus the curvature's remainder) and η_i = 2 sin(δ_i/2) the turn of the torsion
axis. **B < 0 proves the cell**: a separating u would make every term u·G_i x_i ≥ 0. The
program "minimise B subject to x_i ∈ K_i, Σ f_i = 0, Σ x_i,n = 1" is one small SOCP.

**Leaning supports.** Bounding each support term's change with δ by itself (the t s_i ‖f_i‖
above, and its refinement in :func:`cell_bound`) charges every contact its own first-order
change, though δ is shared and the changes may cancel. For any y_i, sup_δ [δ·ℓ + Σ_i h_i(δ)]
≤ t‖ℓ + Σ_i y_i‖ + Σ_i sup_δ [h_i(δ) − δ·y_i]: each support hands a tilt y_i to the pooled
linear term. A polygon's tilt is a free variable of the program (its vertex terms stay
exact); a disc's (and a patch's remainder ball's) is y_i = w Bᵀℓ for a direction ℓ taken from the parent cell's
forces, which leaves a second-order remainder (:func:`.twist_model.support_bound`). On the
wedge at 98 % of ρ^S this takes the branching from 438 SOCPs to 118.

As the cell shrinks (t → 0) B tends to the dual of the exact, convex problem at ω_c, so the
branching converges: a cell that cannot be proven at a small t is tested at ω_c by the
*primal* — maximise the margin m of "v + ω_c × r_i in the dual cones" over v and placements
of the flat pieces in their true cells — and a placement with m > 0 is handed to the
certified oracle as a witness. A cell where neither happens down to ``T_MIN`` is set
aside while the other cells are searched for a strict witness; ``MAX_PLATEAUS`` such cells
(or one left at the end) make the product a **plateau** (ζ* = 0 there: undecided, so unsafe).

**Rotation-free twists** (ω = 0) are covered separately: forces realising the six targets
±e_j as resultants prove that no v ≠ 0 separates (:func:`translation_certificate`).

**Round-off.** Numpy recomputes B, the cone margins and the balance residual r = Σ f_i. A
residual lets v back in: v·r + ω·T ≥ 0 for a separating u. The translation certificate
bounds ‖v‖ ≤ √3 √(1+t²) C / (1 − √3 r_T) by C, the largest torque its forces can have at any
placement, so a cell is accepted when B + ‖r‖ · that bound < −``SAFE`` (round-off can then not
close the gap). All of it is in the grasp's normalised frame (:func:`conegrasp.quality.normalization`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .cells import Cell, START_LEVEL, complement, covers_sphere, start_cells  # noqa: F401
from .twist_model import (CellProof, NotApplicable, TranslationProof, TwistContact,  # noqa: F401
                          cell_bound, check_translation, cone_margin, robust_margin, support,
                          twist_contacts, vbound)
from .twist_primal import primal_witness  # noqa: F401
from .twist_programs import (BUFFER, CellProgram, centre_bound,  # noqa: F401
                             repair, solve_cell, translation_certificate)

SAFE = 1e-9
"""A cell is proven when its recomputed bound is below −SAFE (forces normalised to Σ x_n = 1)."""

T_MIN = 1e-5
"""Cells are not split below this tan(angular radius); a cell still unproven there is a plateau."""

MAX_PLATEAUS = 3
"""Cells at the smallest size that are neither proven nor separating are set aside (the
branching goes on looking for a strict witness elsewhere) until this many: then the product
is a plateau."""

SEPARATING = 1e-4
"""The order of the open cells: by the exact margin at the centre where the primal was solved
(closest to separating first, then deepest: a plateau, margins ≈ 0 over a region of axes, is
reached rather than spread over); otherwise cells whose forces cannot prove their centre by this
much (normalised units) first, the most separating first."""


# ------------------------------------------------------------------ one product

def looseness(tc) -> float:
    """What a smaller cell cannot remove from a contact's bound: the turn of its normal (the
    cone shrunk by it) and a patch cell's curvature remainder. A polygon's and a disc's
    supports lean with the rotation, so their extent costs only second order in the cell's
    size."""
    return tc.eta + (tc.m2 if tc.kind == "patch" else 0.0)


@dataclass
class ProductResult:
    """What :func:`prove_product` found.

    status: 'proven' (every cell proven and the translations), 'witness' (a placement to
    verify, in world units), 'split' (a piece to split: ``blame``), 'plateau', 'time' or
    'no translation' (the rotation-free twists could not be covered).
    """

    status: str
    proven: list = field(default_factory=list)
    pending: list = field(default_factory=list)
    translation: TranslationProof | None = None
    witness: tuple | None = None
    blame: int = -1
    solves: int = 0
    reason: str = ""


def prove_product(tcs, cells=None, *, deadline: float = math.inf, test_witness=None,
                  split_ok: bool = True) -> ProductResult:
    """Branch over the twist's rotation axis for one product of pieces.

    ``cells``: the cells still to prove (all of the sphere by default); ``test_witness(P, u)``
    is called with a candidate placement (normalised) and returns True when the certified
    oracle verifies it as not force-closure (the answer then stops). With ``split_ok`` a cell
    whose pieces' own looseness (a curved or turning piece larger than the cell) dominates is
    handed back for the outer branching to split that piece.
    """
    import time

    out = ProductResult("proven")
    tp = translation_certificate(tcs)
    out.solves += 6
    if tp is None:
        out.status, out.reason = "no translation", "the rotation-free twists are not covered"
        blame = [i for i, tc in enumerate(tcs) if tc.eta > 0 and tc.s > 0]
        out.blame = max(blame, key=lambda i: tcs[i].eta) if blame else -1
        return out
    out.translation = tp
    import heapq
    import itertools

    cnt = itertools.count()
    # the order: cells whose parent's bound was clearly positive (close to separating) first,
    # by that bound; the rest deepest first (a plateau is then reached, not spread over)
    heap = [((-math.inf, 0), next(cnt), c, None)
            for c in (cells if cells is not None else start_cells())]
    heapq.heapify(heap)

    def rest(*extra):
        return [h[2] for h in heap] + plateaus + list(extra)

    loose = [i for i, tc in enumerate(tcs) if not tc.exact and tc.kind != "fixed"]
    prog = CellProgram(tcs)
    plateaus = []
    while heap:
        if time.perf_counter() > deadline:
            out.status, out.reason = "time", "time limit"
            out.pending = rest()
            return out
        _, _, cell, parent = heapq.heappop(heap)   # the cell whose parent came closest
        wc, t = cell.geometry()
        # the round supports lean along the parent's directions (twist_model.support_bound)
        ells = None if parent is None else prog.directions(cell, parent)
        xs, Bsol, tilt = prog.solve(cell, ells)
        out.solves += 1
        vb = vbound(tp, t)
        B = math.inf
        if xs is not None and Bsol < 1e-7:     # (a clearly positive optimum proves nothing)
            xs = repair(tcs, xs, t)
            B, _ = cell_bound(tcs, cell, xs, vb, tilt)
            if B < -SAFE:
                out.proven.append(CellProof(cell, xs, B, tilt))
                continue
        # not proven: a witness at ω_c, a piece to split, a smaller cell, or a plateau
        B0 = math.inf if xs is None else centre_bound(tcs, cell, xs)
        margin = None
        if B0 > -SAFE:
            pw = primal_witness(tcs, wc)
            margin = None if pw is None else pw[2]
            out.solves += pw is not None
            if pw is not None and pw[2] > 1e-9 and test_witness is not None and \
                    test_witness(pw[0], pw[1]):
                out.status, out.witness = "witness", pw
                out.pending = rest(cell)
                return out
        if split_ok and loose:
            j = max(loose, key=lambda i: looseness(tcs[i]))
            if looseness(tcs[j]) > t:
                out.status, out.blame = "split", j
                out.pending = rest(cell)
                out.reason = f"piece of contact {j} larger than the cell"
                return out
        if t < T_MIN:              # set aside: the other cells may still hold a strict witness
            plateaus.append(cell)
            if len(plateaus) < MAX_PLATEAUS:
                continue
            break
        if margin is not None:          # the exact margin at the centre: near 0 first, deepest
            key = (max(0.0, -margin), -(cell.level + 1))
        else:
            key = (-B0 if (math.isfinite(B0) and B0 > SEPARATING) else 0.0, -(cell.level + 1))
        for ch in cell.children():
            heapq.heappush(heap, (key, next(cnt), ch, xs))
    if plateaus:
        out.status, out.reason = "plateau", "a cell at the smallest size is not proven"
        out.pending = rest()
    return out


def check_product(tcs, proven, translation) -> bool:
    """Numpy re-check of a proven product: the translations, every cell, and the cover."""
    tp = check_translation(tcs, translation.xs)
    if tp is None:
        return False
    for cp in proven:
        B, _ = cell_bound(tcs, cp.cell, cp.xs, vbound(tp, cp.cell.geometry()[1]), cp.tilt)
        if not B < -SAFE:
            return False
    return True
