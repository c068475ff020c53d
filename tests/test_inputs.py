"""Grasp files as people type them: YAML 1.2 numbers, strict numbers, units, bounded planes,
and the unit- and origin-free quality."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conegrasp.errors import InputError, RegionError
from conegrasp.io import parse_text, problem_from_dict

BASE = """
contacts:
  - {type: PCwF, position: [0, 0, 1], normal: [0, 0, -1], mu: MU, surface: plane}
  - {type: PCwF, position: [0, 0, -1], normal: [0, 0, 1], mu: 0.5, surface: plane}
  - {type: PCwF, position: [1, 0, 0], normal: [-1, 0, 0], mu: 0.5}
  - {type: PCwF, position: [-1, 0, 0], normal: [1, 0, 0], mu: 0.5}
"""


def load(text, suffix=".yaml"):
    return problem_from_dict(parse_text(text, suffix))


def test_yaml12_numbers():
    P = load(BASE.replace("MU", "1e-3"))
    assert P.grasp.contacts[0].mu == pytest.approx(1e-3)
    assert load(BASE.replace("MU", "5E-1")).grasp.contacts[0].mu == 0.5
    assert parse_text("a: 017\nb: yes\nc: true", ".yaml") == {"a": 17, "b": "yes", "c": True}


@pytest.mark.parametrize("mu, field, words", [
    ("'1e5'", "contacts[0].mu", "string"),
    ("1" + "0" * 400, "contacts[0].mu", "too large"),
    (".nan", "contacts[0].mu", "finite"),
    ("1e200", "contacts[0].mu", "too large"),
])
def test_strict_numbers(mu, field, words):
    with pytest.raises(InputError) as exc:
        load(BASE.replace("MU", mu))
    assert exc.value.field == field and words in str(exc.value)


def test_numeric_strings_in_vectors_refused():
    with pytest.raises(InputError) as exc:
        load(BASE.replace("MU", "0.5").replace("[1, 0, 0], normal", "[1, '0', 0], normal"))
    assert exc.value.field == "contacts[2].position" and "element [1]" in str(exc.value)


def test_duplicate_keys_refused_yaml_and_json():
    with pytest.raises(InputError, match="duplicate key"):
        load(BASE.replace("mu: MU", "mu: 0.5, mu: 0.3"))
    with pytest.raises(InputError, match="duplicate key"):
        parse_text('{"contacts": [], "contacts": []}', ".json")


def test_deep_nesting_is_an_input_error():
    for suffix, text in ((".yaml", "contacts: " + "[" * 5000 + "]" * 5000),
                         (".json", '{"contacts": ' + "[" * 5000 + "]" * 5000 + "}")):
        with pytest.raises(InputError, match="nested too deeply"):
            load(text, suffix)


def test_mu_on_fpc_refused():
    with pytest.raises(InputError) as exc:
        load(BASE.replace("MU", "0.5").replace("{type: PCwF, position: [1, 0, 0], normal: [-1, 0, 0], mu: 0.5}",
                                               "{type: FPC, position: [1, 0, 0], normal: [-1, 0, 0], mu: 0.5}"))
    assert exc.value.field == "contacts[2].mu"


def test_units_declared_and_printed():
    P = load("units: m\n" + BASE.replace("MU", "0.5"))
    assert P.units == "m"
    with pytest.raises(RegionError) as exc:
        load("units: cm\n" + BASE.replace("MU", "0.5").replace(
            "surface: plane}", "surface: {type: plane, polygon: [[-1,-1,1],[1,-1,1],[1,1,1],[-1,1,1]]}}", 1)
        ).regions(2.0)
    assert "2 cm" in str(exc.value) and "rho^U = 1 cm" in str(exc.value)
    with pytest.raises(InputError, match="units"):
        load("units: furlong\n" + BASE.replace("MU", "0.5"))


@pytest.mark.parametrize("polygon, field, words", [
    ("abc", "contacts[0].surface.polygon", "list"),
    ("[[0,0,1],[1,0,1]]", "contacts[0].surface.polygon", "at least 3"),
    ("[[0,0],[1,0],[0,1]]", "contacts[0].surface.polygon[0]", "3 components"),
    ("[[-1,-1,1],[1,-1,1],[0,1,3]]", "contacts[0].surface.polygon[2]", "off the contact's plane"),
    ("[[2,2,1],[3,2,1],[3,3,1]]", "contacts[0].surface.polygon", "does not contain"),
    ("[[0,0,1],[1,0,1],[2,0,1]]", "contacts[0].surface.polygon", "zero area"),
])
def test_bad_polygons_named(polygon, field, words):
    text = BASE.replace("MU", "0.5").replace("surface: plane}",
                                             f"surface: {{type: plane, polygon: {polygon}}}}}", 1)
    with pytest.raises(InputError) as exc:
        load(text)
    assert exc.value.field == field and words in str(exc.value)


def test_bounded_plane_rho_upper_and_source():
    square = "surface: {type: plane, polygon: [[-1,-1,S],[1,-1,S],[1,1,S],[-1,1,S]]}}"
    text = BASE.replace("MU", "0.5").replace("surface: plane}", square.replace("S", "1"), 1)
    text = text.replace("surface: plane}", square.replace("S", "-1"), 1)
    P = load(text)
    assert P.rho_upper_regular() == pytest.approx(1.0)
    assert P.rho_upper_source() == "surfaces"
    assert load(BASE.replace("MU", "0.5")).rho_upper_source() == "grasp size"
    with pytest.raises(RegionError):                       # never past an edge
        problem_from_dict({**parse_text(text, ".yaml"), "allow_singular": True}).regions(1.5)


def test_quality_normalized_is_unit_and_origin_free():
    from conegrasp.oracle import Oracle
    from conegrasp.uncertain import UncertainGrasp
    from conegrasp.quality import normalized_quality

    P = load(BASE.replace("MU", "0.5"))
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    raw, qs = [], []
    for s, t in ((1.0, [0, 0, 0]), (1e-3, [0, 0, 0]), (25.4, [100, -7, 3])):
        g = P.grasp.transformed(s * R, np.array(t, float))
        raw.append(Oracle().test(g).zeta_star)
        qs.append(normalized_quality(UncertainGrasp(g), g.positions, g.normals, 1.0)
                  ["quality_normalized"])
    assert max(raw) - min(raw) > 0.1                       # raw zeta* moves with unit and origin
    assert np.allclose(qs, qs[0], atol=1e-7) and qs[0] < 0  # the normalised one does not
    assert math.copysign(1, qs[0]) == math.copysign(1, raw[0])
