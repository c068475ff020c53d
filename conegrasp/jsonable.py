"""Results → JSON-ready Python data: the one conversion the CLI and the reports use.

:func:`jsonable` turns what the package's results hold — numpy arrays and
scalars, tuples, enums such as :class:`conegrasp.verdict.Verdict`,
dataclasses, paths — into dicts, lists, str, int, float, bool and None, which
:func:`json.dumps` writes as they are. Non-finite floats follow one of two
policies:

``"tagged"`` (the CLI's ``--json`` and ``conegrasp bench --json``: strict JSON)
    NaN → ``null``; ±∞ → the strings ``"inf"`` / ``"-inf"``.
``"float"`` (``results.json`` of ``conegrasp reproduce``)
    left as floats, so :func:`json.dump` writes ``NaN`` / ``Infinity`` and
    :func:`json.load` reads the same floats back (the report is re-rendered from
    that file).

Where the JSON contract says an unknown end of a bracket is ``null`` (not
``"inf"``), the field is passed through :func:`none_if_inf` first.
"""

from __future__ import annotations

import dataclasses
import math
from enum import Enum
from pathlib import PurePath

import numpy as np

NONFINITE = ("tagged", "float")
"""The policies for NaN and ±∞ (see the module docstring)."""


def jsonable(x, *, nonfinite: str = "tagged"):
    """``x`` with every value made of JSON types (recursively).

    Parameters
    ----------
    x : object
        dict (keys kept as they are), list, tuple, numpy array (any shape; it
        becomes nested lists), numpy scalar, Enum (→ its value), dataclass
        instance (→ dict of its fields), path (→ str), or a JSON value.
        Anything else is returned unchanged (:func:`json.dumps` then raises).
    nonfinite : {"tagged", "float"}
        What NaN and ±∞ become (see the module docstring).

    Returns
    -------
    object
        A new structure; ``x`` is not modified.
    """
    if nonfinite not in NONFINITE:
        raise ValueError(f"nonfinite: must be one of {', '.join(NONFINITE)}, got {nonfinite!r}")
    return _convert(x, nonfinite == "tagged")


def none_if_inf(x):
    """``None`` for an infinite float (an unknown end of a bracket in the JSON contract), else ``x``."""
    return None if x is None or (isinstance(x, float) and math.isinf(x)) else x


def _convert(x, tagged: bool):
    if isinstance(x, dict):
        return {k: _convert(v, tagged) for k, v in x.items()}
    if isinstance(x, Enum):  # before str/int: Verdict is a str enum
        return _convert(x.value, tagged)
    if isinstance(x, (list, tuple)):
        return [_convert(v, tagged) for v in x]
    if isinstance(x, np.ndarray):
        return _convert(x.tolist(), tagged)
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if tagged and not math.isfinite(x):
            return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
        return x
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.generic):  # other numpy scalars (complex, str, ...)
        return _convert(x.item(), tagged)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _convert(getattr(x, f.name), tagged) for f in dataclasses.fields(x)}
    if isinstance(x, PurePath):
        return str(x)
    return x
