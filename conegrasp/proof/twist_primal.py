"""The twist certificate's primal at a fixed rotation (:mod:`.twist`): the placement of the flat
pieces and the translation v that separate with the largest margin, handed to the certified
oracle as a candidate witness."""

from __future__ import annotations

import numpy as np

from ..cones.models import ContactType, tangent_frame
from .twist_model import cross_matrix
from .twist_programs import Rows


def primal_witness(tcs, wc) -> tuple[np.ndarray, np.ndarray, float] | None:
    """At the fixed rotation ω_c, the placement of the flat pieces and the v that separate
    with the largest margin m (exact when every piece is flat with a constant normal).
    Returns (placement (k, 3) normalised, twist (6,), m) or None."""
    if not all(tc.exact or tc.kind == "fixed" for tc in tcs):
        return None
    k = len(tcs)
    # variables: v (3), q_i (2 per movable), m
    qidx, nv = [], 3
    for tc in tcs:
        if tc.kind == "fixed":
            qidx.append(None)
        else:
            qidx.append([nv, nv + 1])
            nv += 2
    mi = nv
    nv += 1
    prog = Rows(nv)
    Wc = cross_matrix(wc)
    for tc, qi in zip(tcs, qidx):
        n = tc.normal
        o, t_ = tangent_frame(n)
        # V = v + ω_c × r, r = origin + E q (or the fixed centre)
        base = np.zeros((3, nv))
        base[:, 0:3] = np.eye(3)
        if qi is None:
            const = Wc @ tc.center
        else:
            const = Wc @ tc.origin
            base[:, qi] = Wc @ tc.E
            # q in the polygon and in the disc
            P = np.asarray(tc.poly, float) if tc.kind == "poly" else np.zeros((0, 2))
            area = 0.5 * float(np.sum(P[:, 0] * np.roll(P[:, 1], -1) -
                                      np.roll(P[:, 0], -1) * P[:, 1]))
            if area < 0:
                P = P[::-1]
            for a in range(len(P)):
                p0, p1 = P[a], P[(a + 1) % len(P)]
                ed = p1 - p0
                nrm = np.array([ed[1], -ed[0]])          # outward for a ccw polygon
                if np.linalg.norm(nrm) == 0:
                    continue
                # nrm·(q − p0) ≤ 0
                prog.nn.append(prog.dense_row(qi, -nrm, float(nrm @ p0)))
            prog.soc.append([(np.zeros(nv), tc.dr * (1 - 1e-7))] +
                            [prog.dense_row([qi[r_]], [1.0], -float(tc.dc[r_])) for r_ in range(2)])
        an = (n @ base, float(n @ const))
        ao = (o @ base, float(o @ const))
        at = (t_ @ base, float(t_ @ const))
        a_s = float(wc @ n)
        head = (an[0].copy(), an[1])
        head[0][mi] -= 1.0
        mu, mus = tc.raw_mu, tc.raw_mu_s
        if tc.type is ContactType.FPC or mu <= 0:
            prog.nn.append(head)
        elif tc.type is ContactType.PCWF:
            prog.soc.append([head, (mu * ao[0], mu * ao[1]), (mu * at[0], mu * at[1])])
        elif tc.type is ContactType.SFCE:
            prog.soc.append([head, (mu * ao[0], mu * ao[1]), (mu * at[0], mu * at[1]),
                             (np.zeros(nv), mus * a_s)])
        else:                                            # SFCl: max(μ‖a_t‖, μ_s|a_s|) ≤ a_n
            prog.soc.append([head, (mu * ao[0], mu * ao[1]), (mu * at[0], mu * at[1])])
            h2 = (head[0].copy(), head[1] - mus * abs(a_s))
            prog.nn.append(h2)
    prog.soc.append([(np.zeros(nv), 1e3)] + [prog.row({r_: 1.0}) for r_ in range(3)])
    prog.nn.append(prog.row({mi: -1.0}, 1.0))            # m ≤ 1
    c = np.zeros(nv)
    c[mi] = -1.0
    z = prog.solution(c)
    if z is None:
        return None
    P = np.zeros((k, 3))
    for i, (tc, qi) in enumerate(zip(tcs, qidx)):
        if qi is None:
            P[i] = tc.center
            continue
        q = z[qi]
        off = float(np.linalg.norm(q - tc.dc))
        if off > tc.dr:                   # the solver's tolerance: back into the disc
            q = tc.dc + (q - tc.dc) * (tc.dr / off) * (1 - 1e-12)
        P[i] = tc.origin + tc.E @ q
    return P, np.concatenate([z[:3], wc]), float(z[mi])
