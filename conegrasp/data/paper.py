"""Every number Zheng & Qian print for their two examples, as data.

Source: "Coping with the Grasping Uncertainties in Force-closure Analysis",
Section 6 (Numerical Examples), Tables 1 and 2 (text of
``/work/shared/paper/zheng-qian-grasping-uncertainties.md``). Each entry says
where it comes from. Values are copied as printed, typos included; the known
typos are in :data:`ERRATA` (printed value, correct value, why, and the
sentence the reproduction report prints). What the report says about the paper
(its machine, its words quoted, its errata) is here too. These are
expectations for tests and the reports only; the library algorithms never read
them; only the tests, :mod:`conegrasp.report.reproduce` and
:mod:`conegrasp.report.bench` do.

Units: lengths in mm for the wedge (the paper gives μs0 = 0.2 mm); the pipe's
coordinates are in the same (unstated) length unit. ζ* is for a unit twist
‖u‖ = 1.
"""

from __future__ import annotations

import math

S3 = math.sqrt(3.0)

#: Machine of the paper's timings (Section 6: "We implement the presented algorithms using the
#: optimization toolbox of MATLAB on Pentium-IV PC.").
PAPER_MACHINE = "MATLAB optimization toolbox on a Pentium-IV PC (Section 6)"
#: The same, as the report's tables and timing note say it.
PAPER_MACHINE_SHORT = "MATLAB on a Pentium IV"
PAPER_TIMES_KIND = "CPU seconds of MATLAB's optimization toolbox on a Pentium-IV PC (about 2003)"

WEDGE = {
    "source": "Section 6, Example 1 (Figures 7-10, Table 1)",
    "mu0": 0.2, "mus0": 0.2,
    "rho_upper": 4.0, "eps_rho": 1e-4,
    # Algorithm 1, kappa = 1 (text after Fig. 8)
    "zeta_rho0": {"value": -6.1697e-2, "where": "Section 6, Ex. 1, text before Fig. 8",
                  "note": "the paper's last digit looks truncated rather than rounded (the "
                          "difference is below the printed precision)"},
    "zeta_rho4": {"value": 5.6618e-2, "where": "Section 6, Ex. 1, text before Fig. 8"},
    "r_star_rho4": {
        "where": "Section 6, Ex. 1, r_i* after Fig. 9 (rho = 4)",
        "value": [[-25.0000, 24.2974, 11.0622],
                  [25.0000, 28.5222, 23.1580],
                  [25.0000, 50.7033, 18.9377],
                  [-1.0000, 0.0, 15.0003],
                  [-1.0000, 25.0002, 0.0],
                  [-2.5999, 25.9808, 35.0000],
                  [-4.0000, 60.6219, 14.9999]],
    },
    "u_star_rho4": {"where": "Section 6, Ex. 1, u* (x 1e-1)",
                    "value": [0.99138, 0.06496, 0.10336, 0.0, -0.04674, 0.00834]},
    "cpu_alg1": {"value": 1.02, "where": "Section 6, Ex. 1: 'running Algorithm 1 once is 1.02 s'"},
    # Algorithm 2
    "rho_s": {"value": 2.5000, "where": "Section 6, Ex. 1, text after Fig. 9"},
    "rho1_final": {"value": 2.4999, "where": "Section 6, Ex. 1: terminates at rho1 = 2.4999"},
    "rho2_final": {"value": 2.5000, "where": "Section 6, Ex. 1: and rho2 = 2.5000"},
    "zeta_at_rho_s": {"value": -0.0002e-2, "where": "Section 6, Ex. 1: 'for which zeta* = -0.0002e-2'"},
    "cpu_alg2": {"value": 13.84, "where": "Section 6, Ex. 1: 'The required CPU time is 13.84 s'"},
    # Algorithm 3 / form-closure
    "rho_s_limit": {"value": 1.3175, "tol": 1e-4, "kappa_min": 1e4,
                    "where": "Section 6, Ex. 1: |rho^S(kappa) - 1.3175| < 1e-4 for kappa > 1e4",
                    "claim": "|ρ^S(κ) − 1.3175| < 1e-4 for κ > 1e4"},
    "form_closure": {"value": True, "where": "Section 6, Ex. 1: 'G0 is ... also form-closure'"},
    "monotone": {"value": True, "where": "Section 6, Ex. 1 / Fig. 10: rho^S decreasing in kappa",
                 "quote": "monotonically decreasing"},
    "slope_change_rho": {"value": 2.5, "where": "Section 6, Ex. 1 / Figs. 8-9: slope change around rho = 2.5"},
}

#: Table 1 (Example 1): loop, rho1, rho2, rho, zeta* (x 1e-2), as printed.
TABLE1 = [
    (1, 0.0, 4.0, 2.0000, -1.1853),
    (2, 2.0000, 4.0, 3.0000, 1.8513),
    (3, 2.0000, 3.0000, 2.5000, 0.0000),
    (4, 2.0000, 2.5000, 2.2500, -0.5891),
    (5, 2.2500, 2.5000, 2.3750, -0.2936),
    (6, 2.3750, 2.5000, 2.4375, -0.1466),
    (7, 2.4375, 2.5000, 2.4688, -0.0776),
    (8, 2.4688, 2.5000, 2.4844, -0.0387),
    (9, 2.8444, 2.5000, 2.4922, -0.0184),
    (10, 2.4922, 2.5000, 2.4961, -0.0092),
    (11, 2.4961, 2.5000, 2.4980, -0.0049),
    (12, 2.4980, 2.5000, 2.4990, -0.0024),
    (13, 2.4990, 2.5000, 2.4995, -0.0012),
    (14, 2.4995, 2.5000, 2.4998, -0.0006),
    (15, 2.4998, 2.5000, 2.4999, -0.0003),
]
TABLE1_ZETA_SCALE = 1e-2

PIPE = {
    "source": "Section 6, Example 2 (Figures 11-13, Table 2)",
    "surfaces": "S1, S3 cylinders of radius 10, S2 the quarter torus with R = 40, a = 10",
    "mu0": 0.4,
    "rho_upper": 3.0, "eps_rho": 1e-4,
    "r0": {"where": "Section 6, Ex. 2, desired contact positions",
           "value": [[0.0, 30.0, 50.0], [0.0, -21.2132, 21.2132], [0.0, -50.0, -40.0]],
           "params": [[math.pi / 2, 30.0], [math.pi, 3 * math.pi / 4], [-math.pi / 2, -40.0]]},
    "zeta_rho0": {"value": -1.4525e-1, "where": "Section 6, Ex. 2: rho = 0 yields zeta* = -1.4525e-1"},
    "zeta_rho3": {"value": 1.4032e-1, "where": "Section 6, Ex. 2: rho = 3 ... zeta* = 1.4032e-1"},
    "params_star_rho3": {"where": "Section 6, Ex. 2, (phi_i*, varphi_i*) at rho = 3",
                         "value": [[1.8675, 30.5122], [2.8405, 2.3573], [-1.8656, -40.6085]]},
    "r_star_rho3": {"where": "Section 6, Ex. 2, r_i* at rho = 3",
                    "value": [[-2.9235, 30.5122, 49.5631],
                              [2.9659, -21.5549, 21.5078],
                              [-2.9058, -49.5685, -40.6085]]},
    "u_star_rho3": {"where": "Section 6, Ex. 2, u* (x 1e-1)",
                    "value": [0.99371, -0.05496, -0.04416, 0.00267, -0.05870, -0.06413]},
    "cpu_alg1": {"value": 1.52, "where": "Section 6, Ex. 2: 'found with the CPU time of 1.52 s'"},
    "rho_s": {"value": 1.8880, "where": "Section 6, Ex. 2: 'Then rho^s = 1.8880'"},
    "rho1_final": {"value": 1.8879, "where": "Section 6, Ex. 2: terminates at rho1 = 1.8879"},
    "rho2_final": {"value": 1.8880, "where": "Section 6, Ex. 2: and rho2 = 1.8880"},
    "zeta_at_rho_s": {"value": (-0.0001e-1, 0.0), "printed": "(−0.0001e-1, 0)",
                      "where": "Section 6, Ex. 2: '-0.0001e-1 < zeta* < 0'"},
    "cpu_alg2": {"value": 24.81, "where": "Section 6, Ex. 2: 'The required CPU time is 24.81 s'"},
    "kappa_zero": {"value": 13.0, "where": "Section 6, Ex. 2 / Fig. 13: 'As kappa increases to 13, "
                                           "rho^s decreases to 0'",
                   "quote": "as κ increases to 13, ρ^S decreases to 0"},
    "form_closure": {"value": False, "where": "Section 6, Ex. 2: 'hence G0 is not form-closure'"},
}

#: Table 2 (Example 2): loop, rho1, rho2, rho, zeta* (x 1e-1), as printed.
TABLE2 = [
    (1, 0.0, 3.0, 1.5000, -0.4673),
    (2, 1.5000, 3.0, 2.2500, 0.4778),
    (3, 1.5000, 2.2500, 1.8750, -0.0214),
    (4, 1.8750, 2.2500, 2.0625, 0.2344),
    (5, 1.8750, 2.0625, 1.9688, 0.1096),
    (6, 1.8750, 1.9688, 1.9219, 0.0463),
    (7, 1.8750, 1.9219, 1.8984, 0.0144),
    (8, 1.8750, 1.8984, 1.8867, -0.0020),
    (9, 1.8867, 1.8984, 1.8926, 0.0063),
    (10, 1.8867, 1.8926, 1.8896, 0.0023),
    (11, 1.8867, 1.8896, 1.8882, 0.0003),
    (12, 1.8867, 1.8882, 1.8875, -0.0008),
    (13, 1.8875, 1.8882, 1.8878, -0.0003),
    (14, 1.8878, 1.8882, 1.8880, 0.0001),
    (15, 1.8878, 1.8880, 1.8879, -0.0001),
]
TABLE2_ZETA_SCALE = 1e-1

#: Typos in the printed numbers and words, found by recomputation. Each entry: where, the
#: index into the printed data (if a number), what is printed, what it must be, why, and the
#: sentence the reproduction report prints ("report"; the fields in braces are filled in by
#: the report: the printed and correct values, and for the r6* typo the recomputed distances
#: and margins).
ERRATA = {
    "wedge.r_star_rho4[5][0]": {
        "where": "Section 6, Ex. 1, r_6* after Fig. 9 (rho = 4), x coordinate",
        "index": (5, 0), "printed": -2.5999, "correct": -4.0000,
        "why": "r6* x = -2.5999 is a typo for -4.0000: with -2.5999 contact 6 has zeta_6 < 0 under "
               "the paper's own u*, with -4.0000 zeta_6 = zeta*",
        "report": "**typo in the paper**: with x = {printed} contact 6 is {dist_printed:.4f} from r06 "
                  "(outside the ball ρ = 4) and ζ_6(u*_paper) = {zeta_printed:.4e} < 0; with x = "
                  "{correct} it lies on the ball (distance {dist_correct:.4f}) and ζ_6(u*_paper) = "
                  "{zeta_correct:.4e} = ζ*",
    },
    "table1[8].rho1": {
        "where": "Table 1, loop 9, rho1",
        "index": (8, 1), "printed": 2.8444, "correct": 2.4844,
        "why": "loop 9 rho1 = 2.8444 is a typo for 2.4844 (loop 8's rho; bisection keeps "
               "rho1 < rho2 = 2.5)",
        "report": "The paper's loop 9 prints ρ1 = {printed}; it must be {correct} (loop 8's ρ, since "
                  "ζ*({correct}) < 0 and bisection keeps ρ1 < ρ2 = 2.5) — a transposition typo.",
    },
    "pipe.S2.range": {
        "where": "Section 6, Ex. 2, the parametrisation of S2",
        "printed": "π/2 ≤ φ2 ≤ π", "correct": "π/2 ≤ ϕ2 ≤ π",
        "why": "the second parameter range of S2 is printed 'pi/2 <= phi_2 <= pi'; it is the "
               "sweep angle varphi_2 (the first line already gives phi_2 in [0, 2 pi))",
        "report": "The paper prints the range of S2's sweep angle as “{printed}”; it is ϕ2 (the "
                  "tube angle φ2 already runs over [0, 2π)).",
    },
}

#: The errata in one line each (their "why").
KNOWN_TYPOS = {key: e["why"] for key, e in ERRATA.items()}


def _corrected(points, erratum):
    out = [list(p) for p in points]
    i, j = erratum["index"]
    out[i][j] = erratum["correct"]
    return out


WEDGE["r_star_rho4_corrected"] = {
    "where": "Section 6, Ex. 1, r_i* after Fig. 9 (rho = 4), with ERRATA['wedge.r_star_rho4[5][0]']",
    "value": _corrected(WEDGE["r_star_rho4"]["value"], ERRATA["wedge.r_star_rho4[5][0]"]),
}

#: The paper's CPU times (seconds) in one place, for the timing table.
PAPER_TIMES = {
    "wedge: Algorithm 1 once (rho = 4)": WEDGE["cpu_alg1"]["value"],
    "wedge: Algorithm 2 (Table 1)": WEDGE["cpu_alg2"]["value"],
    "pipe: Algorithm 1 once (rho = 3)": PIPE["cpu_alg1"]["value"],
    "pipe: Algorithm 2 (Table 2)": PIPE["cpu_alg2"]["value"],
}
