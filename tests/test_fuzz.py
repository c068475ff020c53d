"""Fuzzing the command line with grasp files and arguments as people type them.

Every run must end in a verdict (exit 0, JSON with the result) or in exit 2
with exactly one line on stderr, ``conegrasp: error: FIELD: reason``, and no
warning before it; never exit 3 (internal error) or a traceback. The CLI runs
in-process (:func:`conegrasp.cli.main`), stdout/stderr redirected.

A case is a small valid grasp file (four PCwF contacts, two on planes, two
fixed) with one to three mutations drawn by hypothesis (a field replaced by a
nasty value — huge or non-finite numbers, numeric strings, wrong shapes,
nested lists, booleans, a bounded-plane polygon good or bad —, a key removed
or added, a duplicated key, deep nesting, a ``units`` line, text damage, a YAML alias bomb
under a known key, huge arrays or thousands of contacts, a hostile object mesh: garbage bytes,
a NaN vertex, an open surface, an empty file, a directory, a text file),
written as YAML or JSON, and a command line with fuzzed options. The default
run draws 100 cases (about 40 s); ``-m slow`` runs tens of thousands.
"""

from __future__ import annotations

import collections
import contextlib
import copy
import io
import json
import pathlib
import re
import tempfile
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from conegrasp.cli import main

OUTCOMES: collections.Counter = collections.Counter()
_DIR = pathlib.Path(tempfile.mkdtemp(prefix="conegrasp-fuzz-"))
ERROR_LINE = re.compile(r"^conegrasp: error: (argument [-\w]+: )?[\w\[\].\- ]+: \S")


def base_grasp() -> dict:
    return {"name": "fuzz", "contacts": [
        {"type": "PCwF", "position": [0, 0, 1], "normal": [0, 0, -1], "mu": 0.5, "surface": "plane"},
        {"type": "PCwF", "position": [0, 0, -1], "normal": [0, 0, 1], "mu": 0.5, "surface": "plane"},
        {"type": "PCwF", "position": [1, 0, 0], "normal": [-1, 0, 0], "mu": 0.5},
        {"type": "PCwF", "position": [-1, 0, 0], "normal": [1, 0, 0], "mu": 0.5}]}


numbers = st.one_of(
    st.integers(-3, 3), st.floats(-2, 2), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e200, -1e200, 1e-300, 10 ** 400, -(10 ** 400), 1e6, 2e6, 0, -0.0]),
)
nasty = st.one_of(
    numbers,
    st.sampled_from(["abc", "1e5", "0", "", "nan", "inf", "PCwF", "plane", "SFCe", "FPC", "mm",
                     "m", "furlong", None, True, False, [], {}, [[]], "1e-3"]),
    st.lists(numbers, max_size=5),
    st.lists(st.one_of(numbers, st.text(max_size=3), st.booleans()), max_size=4),
    st.lists(st.lists(numbers, min_size=2, max_size=4), max_size=5),
    st.dictionaries(st.sampled_from(["type", "polygon", "point", "normal", "radius", "x"]),
                    st.one_of(numbers, st.text(max_size=4), st.lists(numbers, max_size=3)),
                    max_size=3),
    st.sampled_from([
        {"type": "plane", "polygon": [[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]]},
        {"type": "plane", "polygon": [[2, 2, 1], [3, 2, 1], [3, 3, 1]]},
        {"type": "plane", "polygon": [[0, 0, 1], [1, 0, 1]]},
        {"type": "plane", "polygon": [[-1, -1, 1], [1, -1, 1], [0, 1, 3]]},
        {"type": "plane", "polygon": "abc"},
        {"type": "cylinder", "center": [0, 0, 0], "axis": [0, 1, 0], "radius": 1},
    ]),
)
CONTACT_KEYS = ["type", "position", "normal", "mu", "mu_s", "surface", "name", "colour"]
TOP_KEYS = ["name", "contacts", "rho_upper", "allow_singular", "units", "object", "extra"]


@st.composite
def grasp_texts(draw):
    d = base_grasp()
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(["benign", "contact", "contact", "top", "drop", "units"]))
        if kind == "benign":
            cs = d.get("contacts")
            c = cs[draw(st.integers(0, 3))] if isinstance(cs, list) and len(cs) == 4 else None
            if isinstance(c, dict) and c.get("type") == "PCwF":
                c["mu"] = draw(st.sampled_from([0.5, 0.2, 1, 0]))
                if isinstance(c.get("position"), list) and len(c["position"]) == 3 and \
                        c.get("surface") == "plane":
                    c["position"] = [c["position"][0] + draw(st.sampled_from([0, 0.1, -0.2])),
                                     *c["position"][1:]]
            continue
        if kind == "contact":
            c = d["contacts"][draw(st.integers(0, 3))] if isinstance(d.get("contacts"), list) \
                and len(d["contacts"]) == 4 else None
            if isinstance(c, dict):
                c[draw(st.sampled_from(CONTACT_KEYS))] = draw(nasty)
        elif kind == "top":
            d[draw(st.sampled_from(TOP_KEYS))] = draw(nasty)
        elif kind == "units":
            d["units"] = draw(st.sampled_from(["mm", "m", "cm", "in", "MM", "parsec", 3]))
        else:
            c = d["contacts"][draw(st.integers(0, 3))] if isinstance(d.get("contacts"), list) \
                and len(d["contacts"]) == 4 else {}
            if isinstance(c, dict) and c:
                c.pop(draw(st.sampled_from(sorted(c))))
    fmt = draw(st.sampled_from(["yaml", "yaml", "json"]))
    if fmt == "json":
        text = json.dumps(d, default=str)
    else:
        text = yaml.safe_dump(d, default_flow_style=None)
    damage = draw(st.sampled_from(["none"] * 8 + ["dup", "deep", "cut", "tab", "e-number",
                                                  "alias", "huge", "mesh"]))
    if damage == "dup":
        text = text.replace("mu: 0.5", "mu: 0.5, mu: 0.3", 1) if fmt == "yaml" else \
            text.replace('"mu": 0.5', '"mu": 0.5, "mu": 0.3', 1)
    elif damage == "deep":
        n = draw(st.sampled_from([50, 900, 5000]))
        text = ("contacts: " if fmt == "yaml" else '{"contacts": ') + "[" * n + "]" * n + \
            ("" if fmt == "yaml" else "}")
    elif damage == "cut":
        text = text[: draw(st.integers(0, max(len(text) - 1, 0)))]
    elif damage == "tab":
        text = "\t" + text
    elif damage == "e-number" and fmt == "yaml":
        text = text.replace("mu: 0.5", "mu: 5e-1", 1)
    elif damage == "alias" and fmt == "yaml":
        # an alias bomb under a known key: levels of ten aliases each (10^levels values)
        levels = draw(st.sampled_from([3, 6, 9]))
        key = draw(st.sampled_from(["mu", "position", "normal", "name", "surface"]))
        bomb = "[&a0 [" + ", ".join(["0.5"] * 10) + "]"
        for k in range(1, levels):
            bomb += f", &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]"
        bomb += "]"
        text = re.sub(rf"(\n\s*-?\s*{key}: )[^\n]*", lambda m: m.group(1) + bomb, text, count=1) \
            if re.search(rf"\n\s*-?\s*{key}: ", text) else text + f"\nname: {bomb}\n"
    elif damage == "huge":
        what = draw(st.sampled_from(["array", "contacts"]))
        if what == "array":
            big = "[" + ", ".join(["1.0"] * draw(st.sampled_from([3000, 200_000]))) + "]"
            text = re.sub(r'("?position"?: )\[[^\]]*\]', lambda m: m.group(1) + big, text,
                          count=1)
        else:
            d2 = copy.deepcopy(d) if isinstance(d, dict) else {}
            c0 = (d2.get("contacts") or [{}])[0] if isinstance(d2.get("contacts"), list) else {}
            d2["contacts"] = [c0] * draw(st.sampled_from([1100, 5000]))
            text = json.dumps(d2, default=str) if fmt == "json" else \
                yaml.safe_dump(d2, default_flow_style=None)
    elif damage == "mesh":
        name = draw(st.sampled_from(sorted(HOSTILE_MESHES)))
        d2 = copy.deepcopy(d) if isinstance(d, dict) else {}
        d2["object"] = {"mesh": str(_DIR / name)}
        text = json.dumps(d2, default=str) if fmt == "json" else \
            yaml.safe_dump(d2, default_flow_style=None)
    return fmt, text


def _hostile_meshes() -> dict:
    """Mesh files a user might hand over by mistake: garbage bytes, a NaN vertex, an open
    surface, an empty file, a directory, a text file."""
    import os
    out = {}
    (_DIR / "garbage.stl").write_bytes(bytes(range(256)) * 12)
    out["garbage.stl"] = "garbage"
    (_DIR / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\n"
                                  "f 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    out["nan.obj"] = "nan"
    (_DIR / "open.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    out["open.obj"] = "open"
    (_DIR / "empty.stl").write_bytes(b"")
    out["empty.stl"] = "empty"
    os.makedirs(_DIR / "dir.stl", exist_ok=True)
    out["dir.stl"] = "directory"
    (_DIR / "notes.ply").write_text("this is not a mesh\n")
    out["notes.ply"] = "text"
    return out


HOSTILE_MESHES = _hostile_meshes()


float_texts = st.one_of(st.sampled_from(["0", "0.01", "0.1", "1", "1e200", "-1", "nan", "inf", "-inf",
                                         "1e-300", "abc", "", "1e6", "2e6", "0x10"]),
                        st.floats(allow_nan=False, allow_infinity=False, min_value=-5,
                                  max_value=5).map(repr))
int_texts = st.sampled_from(["1", "2", "0", "-1", "3", "99999999999999999999999", "x", "1.5", ""])


@st.composite
def argvs(draw, path):
    cmd = draw(st.sampled_from(["check"] * 7 + ["tolerance"]))
    argv = [cmd, path, "--json"] + (["--quiet"] if cmd == "tolerance" else [])
    if cmd == "check":
        if draw(st.booleans()):
            argv += ["--rho", draw(float_texts)]
        if draw(st.integers(0, 4)) == 4:
            argv += ["--starts", draw(int_texts)]
    else:
        argv += ["--eps-rho", draw(st.sampled_from(["0.3", "0.2", "0", "-1", "nan", "1e300"]))]
        if draw(st.booleans()):
            argv += ["--rho-upper", draw(float_texts)]
    if draw(st.integers(0, 3)) == 3:
        argv += ["--kappa", draw(st.sampled_from(["1", "2", "inf"]) | float_texts)]
    if draw(st.integers(0, 4)) == 4:
        argv += ["--seed", draw(int_texts)]
    if draw(st.integers(0, 15)) == 15:
        argv += ["--bogus"]
    return argv


def run_case(fmt: str, text: str, argv_of) -> str:
    """Run one case; return its outcome label, asserting the contract."""
    path = _DIR / f"case.{fmt}"
    path.write_text(text)
    argv = argv_of(str(path))
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, \
            contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        rc = main(argv)
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    assert rc in (0, 2), f"exit {rc} for {argv} on:\n{text[:500]}\nstderr: {err.getvalue()[-800:]}"
    if rc == 2:
        assert len(lines) == 1, f"{len(lines)} stderr lines for {argv}: {lines[:5]}\n{text[:500]}"
        assert ERROR_LINE.match(lines[0]), f"error line names no field: {lines[0]!r}"
        assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], \
            f"warning before the error: {[str(w.message) for w in caught]}"
        field = lines[0][len("conegrasp: error: "):].split(":")[0]
        return "exit 2: " + re.sub(r"\[\d+\]", "[i]", field)[:40]
    data = json.loads(out.getvalue())
    if argv[0] == "check":
        assert data["verdict"] in ("force-closure", "not force-closure", "undecided"), data["verdict"]
        return f"exit 0: check {data['verdict']}"
    assert data["rho_s"] >= 0
    return "exit 0: tolerance rho_s"


def _fuzz(data):
    fmt, text = data.draw(grasp_texts())
    argv = data.draw(argvs("PATH"))
    outcome = run_case(fmt, text, lambda p: [p if a == "PATH" else a for a in argv])
    OUTCOMES[outcome] += 1


_SETTINGS = dict(deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
                 database=None)


@settings(max_examples=100, **_SETTINGS)
@given(st.data())
def test_fuzz_grasp_files_and_arguments(data):
    _fuzz(data)


@pytest.mark.slow
@settings(max_examples=20_000, **_SETTINGS)
@given(st.data())
def test_fuzz_many(data):
    _fuzz(data)


def outcome_table() -> str:
    """The outcomes so far, most frequent first (for reports: ``pytest -s``)."""
    total = sum(OUTCOMES.values())
    rows = [f"{n:>7}  {k}" for k, n in OUTCOMES.most_common()]
    return f"{total} cases\n" + "\n".join(rows)


@pytest.fixture(scope="module", autouse=True)
def _print_table():
    yield
    if OUTCOMES:
        print("\nfuzz outcomes:\n" + outcome_table())
