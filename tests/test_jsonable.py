"""conegrasp.jsonable: the one numpy → JSON conversion."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from conegrasp.jsonable import jsonable, none_if_inf
from conegrasp.verdict import Verdict


@dataclasses.dataclass
class _Rec:
    verdict: Verdict
    twist: np.ndarray
    where: Path


def test_types_become_json_types():
    x = {"a": np.arange(3), "b": (np.float32(0.5), np.int64(7), np.bool_(True)),
         "v": Verdict.NOT_FORCE_CLOSURE, "r": _Rec(Verdict.UNDECIDED, np.zeros((2, 1)), Path("a/b")),
         "n": None, "s": "x", "i": 3, "t": True, "c": np.complex128(1 + 2j)}
    y = jsonable(x)
    assert y == {"a": [0, 1, 2], "b": [0.5, 7, True], "v": "not force-closure",
                 "r": {"verdict": "undecided", "twist": [[0.0], [0.0]], "where": "a/b"},
                 "n": None, "s": "x", "i": 3, "t": True, "c": 1 + 2j}
    assert type(y["b"][0]) is float and type(y["b"][1]) is int and type(y["b"][2]) is bool
    assert type(y["v"]) is str and type(y["a"][0]) is int
    assert isinstance(x["a"], np.ndarray)  # the input is not modified


def test_nonfinite_policies():
    x = [math.nan, math.inf, -math.inf, np.float64(-np.inf), np.array([np.nan, 1.0])]
    assert jsonable(x) == [None, "inf", "-inf", "-inf", [None, 1.0]]
    kept = jsonable(x, nonfinite="float")
    assert math.isnan(kept[0]) and kept[1:4] == [math.inf, -math.inf, -math.inf]
    assert json.loads(json.dumps(kept))[1] == math.inf  # results.json reads its floats back
    with pytest.raises(ValueError, match="nonfinite"):
        jsonable(x, nonfinite="null")


def test_unknown_objects_are_left_for_json_to_reject():
    obj = object()
    assert jsonable([obj])[0] is obj
    with pytest.raises(TypeError):
        json.dumps(jsonable({"x": obj}))


def test_none_if_inf():
    assert none_if_inf(math.inf) is None and none_if_inf(-math.inf) is None
    assert none_if_inf(None) is None and none_if_inf(2.5) == 2.5 and none_if_inf("inf") == "inf"
    assert none_if_inf(np.float64(np.inf)) is None


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float64, hnp.array_shapes(max_dims=3, max_side=4),
                  elements=st.floats(allow_nan=True, allow_infinity=True)))
def test_tagged_output_is_strict_json_and_keeps_finite_values(a):
    y = jsonable({"a": a})
    back = json.loads(json.dumps(y, allow_nan=False))  # strict JSON: no NaN / Infinity tokens
    flat = np.asarray(back["a"], dtype=object).ravel() if a.size else []
    for v, w in zip(a.ravel(), flat):
        if math.isnan(v):
            assert w is None
        elif math.isinf(v):
            assert w == ("inf" if v > 0 else "-inf")
        else:
            assert w == v
