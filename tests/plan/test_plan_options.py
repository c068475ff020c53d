"""conegrasp.plan.options: the planner's settings as one value, checked once."""

import pytest

from conegrasp.errors import InputError
from conegrasp.gripper import Gripper
from conegrasp.plan import PlanOptions, plan


def test_keywords_replace_the_fields_of_an_options_value():
    base = PlanOptions(gripper="franka-mm", n=3)
    got = PlanOptions.from_keywords(base, {"n": 5, "mu": 0.7})
    assert (got.gripper, got.n, got.mu) == ("franka-mm", 5, 0.7)
    assert PlanOptions.from_keywords(None, {}) == PlanOptions()
    with pytest.raises(TypeError, match="n_cands"):
        PlanOptions.from_keywords(None, {"n_cands": 3})
    with pytest.raises(TypeError):
        plan("x.stl", None, n_cands=3)


def test_checked_resolves_the_gripper_units_and_counts():
    c = PlanOptions(gripper="franka-mm", contact="sfce").checked()
    assert isinstance(c.gripper, Gripper) and c.units == "mm" and c.contact == "SFCe"
    assert c.hand == "parallel-jaw" and not c.relative
    r = c.resolved(100.0)
    assert r.spread == pytest.approx(2.0) and r.diversity == pytest.approx(8.0)
    assert r.mu_s == pytest.approx(2 / 3 * 0.5 * 8.0)
    assert PlanOptions(gripper="franka-mm", contact="PCwF").checked().resolved(1.0).mu_s == 0.0
    f = PlanOptions(fingers=3, gripper=None, objective="relative").checked()
    assert f.hand == "fingertips" and f.relative and f.gripper is None
    assert f.resolved(100.0).mu_s == pytest.approx(2 / 3 * 0.5 * 2.0)
    meta = c.to_meta()
    assert meta["hand"] == "parallel-jaw" and meta["gripper"]["name"] == "franka-mm"


@pytest.mark.parametrize("field, value", [
    ("time_limit", 0), ("fingers", 1), ("mu", -1.0), ("gripper", "nope"), ("contact", "FPC"),
    ("n", 0), ("workers", -1), ("seed", 1.5), ("screen", "slow"), ("objective", "best"),
    ("fill_time", "yes"), ("certify_time", -1.0), ("rho_method", "global"),
    ("rho_upper", 0.0), ("rho_upper", float("inf")), ("rho_upper", "big"),
])
def test_a_bad_value_names_its_field(field, value):
    with pytest.raises(InputError) as e:
        PlanOptions(**{"gripper": "franka-mm", field: value}).checked()
    assert e.value.field == field
