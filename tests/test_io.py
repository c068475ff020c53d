"""Grasp files: the wedge as a file gives the built-in results; bad files name the field."""

import json

import numpy as np
import pytest
import yaml

from conegrasp.errors import InputError
from conegrasp.data.examples import wedge_problem
from conegrasp.io import load_spec, problem_from_dict
from conegrasp.problem1 import solve_problem1


def wedge_dict():
    P = wedge_problem()
    out = {"name": "wedge-file", "rho_upper": 4.0, "contacts": []}
    for c in P.grasp.contacts:
        item = {"type": c.type.value, "position": c.position.tolist(),
                "normal": c.normal.tolist(), "surface": "plane"}
        if c.type.has_friction:
            item["mu"] = c.mu
        if c.type.is_soft:
            item["mu_s"] = 0.2
        out["contacts"].append(item)
    return out


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_file_round_trip(tmp_path, suffix):
    d = wedge_dict()
    path = tmp_path / f"w{suffix}"
    path.write_text(json.dumps(d) if suffix == ".json" else yaml.safe_dump(d))
    P = load_spec(str(path))
    assert P.m == 7 and P.name == "wedge-file"
    assert P.default_rho_upper() == 4.0
    res = solve_problem1(P, 1.0, 4.0)
    assert res.zeta_star == pytest.approx(5.6618e-2, abs=2e-5)
    # unbounded planes: the file does not give the face outlines
    assert np.isinf(P.rho_upper_regular())


def test_fixed_contact_without_surface():
    d = wedge_dict()
    for c in d["contacts"]:
        del c["surface"]
    P = problem_from_dict(d)
    res = solve_problem1(P, 1.0, 4.0)  # nothing moves: the nominal grasp
    assert res.zeta_star == pytest.approx(-6.1697e-2, abs=2e-5)


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d["contacts"][0].update(type="XYZ"), "contacts[0].type"),
    (lambda d: d["contacts"][1].update(normal=[0, 0, 0]), "contacts[1].normal"),
    (lambda d: d["contacts"][1].update(normal=[1, 0]), "contacts[1].normal"),
    (lambda d: d["contacts"][2].update(position=[0, float("nan"), 0]), "contacts[2].position"),
    (lambda d: d["contacts"][2].update(mu=-0.1), "contacts[2].mu"),
    (lambda d: d["contacts"][0].update(mu_s="a"), "contacts[0].mu_s"),
    (lambda d: d["contacts"][0].pop("position"), "contacts[0].position"),
    (lambda d: d["contacts"][0].update(colour="red"), "contacts[0].colour"),
    (lambda d: d["contacts"][0].update(surface="blob"), "contacts[0].surface.type"),
    (lambda d: d.update(contacts=[]), "contacts"),
    (lambda d: d.update(rho_upper=-1), "rho_upper"),
])
def test_bad_fields_are_named(mutate, field):
    d = wedge_dict()
    mutate(d)
    with pytest.raises(InputError) as exc:
        problem_from_dict(d)
    assert exc.value.field == field
    assert "\n" not in str(exc.value)


def test_unreadable_and_malformed(tmp_path):
    with pytest.raises(InputError, match="spec"):
        load_spec(str(tmp_path / "missing.yaml"))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="malformed JSON"):
        load_spec(str(bad))
    bad = tmp_path / "bad.yaml"
    bad.write_text("contacts: [\n  - {type: FPC,\n")
    with pytest.raises(InputError, match="malformed YAML"):
        load_spec(str(bad))
    with pytest.raises(InputError, match="directory"):
        load_spec(str(tmp_path))


# ---------------------------------------------------------------------------
# bounded work for any file: alias bombs, recursive aliases, size caps
# ---------------------------------------------------------------------------

def _alias_bomb(levels=9, width=10) -> str:
    """A YAML list standing for width**(levels + 1) numbers in about 60 bytes per level."""
    cur = "&b0 [" + ", ".join(["1"] * width) + "]"
    for i in range(1, levels + 1):
        cur = f"&b{i} [{cur}, " + ", ".join([f"*b{i - 1}"] * (width - 1)) + "]"
    return cur


@pytest.mark.parametrize("key, field", [("mu", "contacts[0].mu"), ("position", "contacts[0].position"),
                                         ("name", "contacts[0].name"), ("surface", "contacts[0].surface")])
def test_yaml_alias_bomb_is_refused_at_once_naming_the_field(tmp_path, key, field):
    import time

    item = {"type": "PCwF", "position": "[0, 0, 0]", "normal": "[0, 0, 1]", "mu": "0.5"}
    item[key] = _alias_bomb()
    text = "contacts:\n- " + "\n  ".join(f"{k}: {v}" for k, v in item.items()) + "\n"
    assert len(text) < 700
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    t = time.perf_counter()
    with pytest.raises(InputError) as exc:
        load_spec(str(path))
    assert time.perf_counter() - t < 0.5
    assert exc.value.field == field and "cap of 200000" in str(exc.value)
    assert "aliases" in str(exc.value) and "\n" not in str(exc.value)


def test_recursive_yaml_alias_is_refused(tmp_path):
    path = tmp_path / "rec.yaml"
    path.write_text("contacts: &a [*a]\n")
    with pytest.raises(InputError, match="recursive") as exc:
        load_spec(str(path))
    assert exc.value.field == "contacts"


def test_small_aliases_are_still_read(tmp_path):
    d = wedge_dict()
    text = yaml.safe_dump(d).replace("surface: plane", "surface: &s plane", 1)
    text = text.replace("surface: plane", "surface: *s")
    assert "*s" in text
    (tmp_path / "w.yaml").write_text(text)
    assert load_spec(str(tmp_path / "w.yaml")).m == 7


def test_caps_on_values_contacts_and_file_size(tmp_path, monkeypatch):
    d = wedge_dict()
    monkeypatch.setenv("CONEGRASP_MAX_CONTACTS", "6")
    with pytest.raises(InputError, match=r"7 contacts, more than the cap of 6") as exc:
        problem_from_dict(d)
    assert exc.value.field == "contacts"
    monkeypatch.delenv("CONEGRASP_MAX_CONTACTS")
    path = tmp_path / "w.json"
    path.write_text(json.dumps(d))
    monkeypatch.setenv("CONEGRASP_MAX_FILE_BYTES", "100")
    with pytest.raises(InputError, match="larger than the cap of 100 bytes"):
        load_spec(str(path))
    monkeypatch.setenv("CONEGRASP_MAX_FILE_BYTES", "many")
    with pytest.raises(InputError, match="CONEGRASP_MAX_FILE_BYTES: must be an integer"):
        load_spec(str(path))
    monkeypatch.delenv("CONEGRASP_MAX_FILE_BYTES")
    # a plain (alias-free) YAML file over the value cap names the heavy field
    monkeypatch.setenv("CONEGRASP_MAX_VALUES", "50")
    (tmp_path / "w.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(InputError, match="cap of 50") as exc:
        load_spec(str(tmp_path / "w.yaml"))
    assert exc.value.field == "contacts" and "aliases" not in str(exc.value)
