"""Results → a small HTML table, for notebooks (``_repr_html_`` of every result).

Numbers are shown to what they mean (6 significant digits, ``inf`` spelled out);
the full evidence is in ``to_dict()``.
"""

from __future__ import annotations

import html
import math

import numpy as np


def fmt(x) -> str:
    """A value as the table shows it: 6 significant digits, ``-`` for None, lists bracketed."""
    if x is None:
        return "-"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if math.isnan(x):
            return "nan"
        return ("inf" if x > 0 else "-inf") if math.isinf(x) else f"{x:.6g}"
    if isinstance(x, (list, tuple, np.ndarray)):
        return "[" + ", ".join(fmt(v) for v in x) + "]"
    return str(x)


def html_table(title: str, rows) -> str:
    """An HTML table of ``(name, value)`` rows under a bold ``title`` (values via :func:`fmt`)."""
    body = "".join(f"<tr><th style=\"text-align:left\">{html.escape(str(k))}</th>"
                   f"<td style=\"text-align:left\">{html.escape(fmt(v))}</td></tr>"
                   for k, v in rows)
    return f"<table><caption><b>{html.escape(title)}</b></caption>{body}</table>"
