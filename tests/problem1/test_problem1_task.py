"""One Algorithm-1 call as one value (conegrasp.problem1.task.Problem1Task): every method of
METHODS takes it whole; the public functions build it from their keywords or options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conegrasp.errors import InputError
from conegrasp.options import SearchOptions
from conegrasp.problem1 import METHODS, Problem1Task, solve_problem1
from conegrasp.problem1.global_ import solve_problem1_global
from conegrasp.problem1.sample import SampleBudget, solve_problem1_sample


def test_a_method_takes_the_task_whole(wedge):
    task = Problem1Task(wedge, 1.0, 1.0, SearchOptions(n_starts=2, rng=3))
    direct = METHODS["decoupled"](task)
    front = solve_problem1(wedge, 1.0, 1.0, n_starts=2, rng=3)
    assert direct.zeta_star == front.zeta_star and direct.verdict == front.verdict
    np.testing.assert_array_equal(direct.placement, front.placement)
    assert task.tol is task.options.tol
    with pytest.raises(dataclasses.FrozenInstanceError):
        task.rho = 2.0


def test_keywords_and_options_give_the_same_search(wedge):
    a = solve_problem1(wedge, 1.0, 2.0, method="nlp", n_starts=3, rng=5)
    b = solve_problem1(wedge, 1.0, 2.0, method="nlp", options=SearchOptions(n_starts=3, rng=5))
    assert a.zeta_star == b.zeta_star and a.starts == b.starts == 3


def test_the_sampler_takes_options_or_keywords_not_both(wedge):
    budget = SampleBudget(rounds=1, samples=32, per_contact=8, oracle_checks=2, refine=1,
                          random_starts=0, polish_iter=0)
    a = solve_problem1_sample(wedge, 1.0, 1.0, rng=4, budget=budget)
    b = solve_problem1_sample(wedge, 1.0, 1.0, budget=budget, options=SearchOptions(rng=4))
    assert a.zeta_star == b.zeta_star and a.method == "sample"
    with pytest.raises(InputError, match="options"):
        solve_problem1_sample(wedge, 1.0, 1.0, rng=4, options=SearchOptions(rng=4))


def test_the_global_method_refuses_a_time_limit_twice(wedge):
    with pytest.raises(InputError, match="time_limit"):
        solve_problem1_global(wedge, 1.0, 1.0, time_limit=5.0,
                              options=SearchOptions(time_limit=5.0))
