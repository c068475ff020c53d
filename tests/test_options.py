"""conegrasp.options: the searches' settings as one value, checked once when it is built."""

import dataclasses

import numpy as np
import pytest

import conegrasp as cg
from conegrasp.options import SearchOptions


def test_options_give_the_same_answer_as_the_keywords(wedge):
    kw = cg.solve_problem1(wedge, 1.0, 4.0, n_starts=2, rng=3, polish=False)
    op = cg.solve_problem1(wedge, 1.0, 4.0, options=SearchOptions(n_starts=2, rng=3, polish=False))
    assert op.zeta_star == kw.zeta_star and np.array_equal(op.twist, kw.twist)
    assert op.starts == kw.starts == 2
    kw2 = cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, root="secant", n_starts=2, recheck_boost=1)
    op2 = cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, root="secant",
                            options=SearchOptions(n_starts=2, recheck_boost=1))
    assert op2.rho_s == kw2.rho_s and op2.iterations == kw2.iterations
    assert op2.evaluations == kw2.evaluations


def test_options_or_keywords_not_both(wedge):
    with pytest.raises(cg.InputError, match="n_starts"):
        cg.solve_problem1(wedge, 1.0, 1.0, n_starts=3, options=SearchOptions(n_starts=2))
    with pytest.raises(cg.InputError, match="recheck_boost"):
        cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, recheck_boost=0, options=SearchOptions())
    with pytest.raises(cg.InputError, match="options"):
        cg.solve_problem1(wedge, 1.0, 1.0, options={"n_starts": 2})


@pytest.mark.parametrize("kw, field", [
    ({"n_starts": 0}, "starts"), ({"n_starts": 2.5}, "starts"), ({"n_starts": True}, "starts"),
    ({"n_starts_warm": -1}, "n_starts_warm"), ({"n_starts_probe": 0}, "n_starts_probe"),
    ({"recheck_boost": -2}, "recheck_boost"), ({"tol": 1e-8}, "tol"),
])
def test_options_are_checked_when_built(kw, field):
    with pytest.raises(cg.InputError, match=field):
        SearchOptions(**kw)


def test_loose_keywords_are_checked_the_same_way(wedge):
    with pytest.raises(cg.InputError, match="starts: must be an integer >= 1, got 0"):
        cg.solve_problem1(wedge, 1.0, 1.0, n_starts=0)
    with pytest.raises(cg.InputError, match="n_starts_probe"):
        cg.solve_problem2(wedge, 1.0, 4.0, 5e-2, n_starts_probe=0)


def test_options_are_a_frozen_value():
    o = SearchOptions(n_starts=4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.n_starts = 5
    assert o == SearchOptions(n_starts=4) and dataclasses.replace(o, rng=1).n_starts == 4
    assert cg.SearchOptions is SearchOptions
