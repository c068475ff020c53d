"""conegrasp.data.paper: the paper's numbers and errata are consistent data."""

import math

from conegrasp.data import paper


def test_errata_name_the_printed_values():
    r6 = paper.ERRATA["wedge.r_star_rho4[5][0]"]
    i, j = r6["index"]
    assert paper.WEDGE["r_star_rho4"]["value"][i][j] == r6["printed"]
    fixed = paper.WEDGE["r_star_rho4_corrected"]["value"]
    assert fixed[i][j] == r6["correct"]
    printed = paper.WEDGE["r_star_rho4"]["value"]
    assert [(a, b) for a, b in zip(sum(printed, []), sum(fixed, [])) if a != b] == [
        (r6["printed"], r6["correct"])]
    t1 = paper.ERRATA["table1[8].rho1"]
    assert paper.TABLE1[t1["index"][0]][t1["index"][1]] == t1["printed"]
    assert t1["correct"] == paper.TABLE1[7][3]   # loop 8's rho, as the erratum says
    assert set(paper.KNOWN_TYPOS) == set(paper.ERRATA)


def test_errata_sentences_take_the_fields_the_report_gives():
    fields = {"printed": "p", "correct": "c", "dist_printed": 1.0, "zeta_printed": -1.0,
              "dist_correct": 4.0, "zeta_correct": 0.05}
    for e in paper.ERRATA.values():
        assert e["report"].format(**fields)


def test_tables_are_bisections_of_the_printed_bracket():
    for rows, d in ((paper.TABLE1, paper.WEDGE), (paper.TABLE2, paper.PIPE)):
        assert rows[0][1:3] == (0.0, d["rho_upper"])
        for k, (loop, r1, r2, rho, _) in enumerate(rows):
            assert loop == k + 1
            if (paper.TABLE1 is rows and k == paper.ERRATA["table1[8].rho1"]["index"][0]):
                r1 = paper.ERRATA["table1[8].rho1"]["correct"]
            assert r1 < rho < r2 and math.isclose(rho, 0.5 * (r1 + r2), abs_tol=1.5e-4)
