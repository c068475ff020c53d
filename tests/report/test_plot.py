"""Figures (conegrasp.report.plots): the user's curves and the paper-figure fixes, rendered headlessly."""

import math

import pytest

mpimg = pytest.importorskip("matplotlib.image")   # the [view] extra
import numpy as np

from conegrasp.report import plots as plot


def _check_png(path):
    img = np.asarray(mpimg.imread(path), float)
    assert img.shape[0] > 300 and img.shape[1] > 400
    assert img[..., :3].std() > 0.05
    return img


ITS = [{"loop": 1, "rho1": 0.0, "rho2": 4.0, "rho": 2.0, "zeta_star": -0.01, "verdict": "force-closure"},
       {"loop": 2, "rho1": 2.0, "rho2": 4.0, "rho": 3.0, "zeta_star": 0.02, "verdict": "not force-closure"},
       {"loop": 3, "rho1": 2.0, "rho2": 3.0, "rho": 2.5, "zeta_star": -1e-12, "verdict": "undecided"}]


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_plot_tolerance_formats(tmp_path, suffix):
    out = tmp_path / f"t{suffix}"
    plot.plot_tolerance(out, ([0, 2, 2.5, 3, 4], [-0.06, -0.01, 0, 0.02, 0.05]),
                        ITS, bracket=(2.5, 3.0, 2.75), title="g", zero_band=1e-9)
    data = out.read_bytes()
    assert len(data) > 3000
    if suffix == ".png":
        _check_png(out)


def test_plot_curve_limits(tmp_path):
    plot.plot_curve(tmp_path / "c.png", [1, 2, 5, math.inf], [2.5, 2.2, 1.8, 1.3],
                    critical=None, critical_beyond=5e4, title="g")
    _check_png(tmp_path / "c.png")
    plot.plot_curve(tmp_path / "d.png", [1, 5, 11, math.inf], [1.9, 1.0, 0.0, 0.0],
                    critical=11.31)
    _check_png(tmp_path / "d.png")


def test_rho_kappa_limit_visible_at_zero(tmp_path):
    """Fig. 13: the κ = ∞ line at ρ^S = 0 must not sit on the x-axis; paper's κ marked."""
    import matplotlib.pyplot as plt

    captured = {}
    real = plt.Figure.savefig

    def grab(fig, *a, **k):
        ax = fig.axes[0]
        captured["ylim"] = ax.get_ylim()
        captured["labels"] = [h.get_label() for h in ax.get_legend().legend_handles]
        return real(fig, *a, **k)

    plt.Figure.savefig = grab
    try:
        plot.plot_rho_kappa(tmp_path / "f13.png", [1, 5, 11.3], [1.9, 1.0, 0.0], limit=0.0,
                            critical=11.3083, labels=("length units", ""), paper=(None, 13.0))
        assert captured["ylim"][0] < 0  # a line at 0 is above the axis
        assert any("13" in s and "paper" in s for s in captured["labels"])
        plot.plot_rho_kappa(tmp_path / "f10.png", [1, 10, 1e4], [2.5, 1.6, 1.3176], limit=1.31733,
                            paper=(1.3175, None), log_x=True)
        assert any("paper" in s for s in captured["labels"])
    finally:
        plt.Figure.savefig = real
    _check_png(tmp_path / "f13.png")


# -- every figure function writes a readable PNG ------------------------------------------------

RHO = np.linspace(0.0, 4.0, 9)
ZETA = np.linspace(-0.06, 0.057, 9)
CASES = {
    "plot_zeta_rho": lambda path: plot.plot_zeta_rho(
        path, RHO, ZETA, bisection=([2.0, 3.0, 2.5], [-0.012, 0.019, 0.0]),
        rho_s=2.5, zeta_scale=1e-2, labels=("mm", "wedge"),
        paper_points=([0.0, 4.0], [-0.0617, 0.0566])),
    "plot_trajectory": lambda path: plot.plot_trajectory(
        path, RHO, np.stack([np.full(9, -25.0), 25 + 0.5 * RHO, 15 - 0.8 * RHO], axis=1),
        np.array([-25.0, 25.0, 15.0]), rho_marks=[2.0, 4.0], title="C1"),
    "plot_rho_kappa": lambda path: plot.plot_rho_kappa(
        path, [1.0, 2.0, 5.0, 10.0], [2.5, 2.0, 1.6, 1.4], limit=1.3173, critical=None),
    "plot_tolerance": lambda path: plot.plot_tolerance(
        path, ([0, 2, 2.5, 3, 4], [-0.06, -0.01, 0, 0.02, 0.05]), ITS,
        bracket=(2.5, 3.0, 2.75)),
    "plot_curve": lambda path: plot.plot_curve(
        path, [1, 2, 5, math.inf], [2.5, 2.2, 1.8, 1.3], critical=None),
}


def test_every_plot_function_has_a_case():
    public = {n for n in dir(plot) if n.startswith("plot_") and callable(getattr(plot, n))}
    assert public == set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_each_plot_writes_a_readable_png(tmp_path, name):
    from matplotlib.figure import Figure

    path = tmp_path / f"{name}.png"
    out = CASES[name](path)
    assert isinstance(out, Figure) and out.axes
    assert path.stat().st_size > 3000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = _check_png(path)
    # something was drawn beyond the white page: a good share of the pixels are not white
    assert np.mean(img[..., :3].min(axis=2) < 0.9) > 0.01


def test_plots_leave_no_open_figure(tmp_path):
    import matplotlib.pyplot as plt

    before = len(plt.get_fignums())
    for name, make in CASES.items():
        make(tmp_path / f"{name}.png")
    assert len(plt.get_fignums()) == before


@pytest.mark.parametrize("name", sorted(CASES))
def test_without_a_path_a_plot_returns_its_figure_and_writes_nothing(tmp_path, name, monkeypatch):
    from matplotlib.figure import Figure

    monkeypatch.chdir(tmp_path)
    fig = CASES[name](None)
    assert isinstance(fig, Figure) and fig.axes and fig.axes[0].lines
    assert not any(tmp_path.iterdir())
    fig.savefig(tmp_path / "later.png")  # the caller writes it when it wants
    _check_png(tmp_path / "later.png")


def test_the_package_never_touches_the_callers_backend_or_pyplot(tmp_path):
    """A notebook's backend (here svg, set before the import) stays; pyplot is never imported:
    importing conegrasp.report.view and conegrasp.report.plots, drawing a view and every plot."""
    import subprocess
    import sys

    code = f"""
import sys, matplotlib
matplotlib.use("svg")
from conegrasp.report.view import show
from conegrasp.report import plots
from conegrasp.data.examples import example
fig = show(example("wedge"), rho=4.0, n_starts=1)
assert type(fig).__name__ == "Figure" and fig.result.rho == 4.0
plots.plot_curve({str(tmp_path / "c.png")!r}, [1, 2], [2.5, 2.2])
assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
assert "matplotlib.pyplot" not in sys.modules
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "c.png").stat().st_size > 3000
