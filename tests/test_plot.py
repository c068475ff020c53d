"""Figures (conegrasp.report.plots): the user's curves and the paper-figure fixes, rendered headlessly."""

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from conegrasp import plot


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
    out = plot.plot_tolerance(tmp_path / f"t{suffix}", [0, 2, 2.5, 3, 4], [-0.06, -0.01, 0, 0.02, 0.05],
                              ITS, rho1=2.5, rho2=3.0, rho_s=2.75, title="g", zero_band=1e-9)
    data = out.read_bytes()
    assert len(data) > 3000
    if suffix == ".png":
        _check_png(out)


def test_plot_curve_limits(tmp_path):
    out = plot.plot_curve(tmp_path / "c.png", [1, 2, 5, math.inf], [2.5, 2.2, 1.8, 1.3],
                          critical=None, critical_beyond=5e4, title="g")
    _check_png(out)
    out = plot.plot_curve(tmp_path / "d.png", [1, 5, 11, math.inf], [1.9, 1.0, 0.0, 0.0],
                          critical=11.31)
    _check_png(out)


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
                            critical=11.3083, length_unit="length units", paper_critical=13.0)
        assert captured["ylim"][0] < 0  # a line at 0 is above the axis
        assert any("13" in s and "paper" in s for s in captured["labels"])
        plot.plot_rho_kappa(tmp_path / "f10.png", [1, 10, 1e4], [2.5, 1.6, 1.3176], limit=1.31733,
                            paper_limit=1.3175, log_x=True)
        assert any("paper" in s for s in captured["labels"])
    finally:
        plt.Figure.savefig = real
    _check_png(tmp_path / "f13.png")
