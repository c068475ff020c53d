"""Figures (matplotlib figures without pyplot; PNG, PDF or SVG by the file's suffix).

The paper's figures (:mod:`conegrasp.report.reproduce`):

* :func:`plot_zeta_rho` — the ζ*–ρ curve of Algorithm 1 with the points
  (ρ, ζ*) visited by the bisection of Algorithm 2 (Figures 8 and 12);
* :func:`plot_trajectory` — the worst placement r_1* as ρ grows (Figure 9);
* :func:`plot_rho_kappa` — the ρ^S–κ curve of Algorithm 3 (Figures 10 and 13).

A user's own curves, in the same style (``conegrasp tolerance --plot``,
``conegrasp curve --plot``):

* :func:`plot_tolerance` — ζ*(ρ) at the radii Algorithm 2 evaluated, its loops
  and the final bracket [ρ1, ρ2];
* :func:`plot_curve` — ρ^S(κ) with the form-closure limit ρ^S(∞) and κ_crit.

Every function takes plain arrays and returns a :class:`matplotlib.figure.Figure`
(a notebook displays it), written to ``path`` when one is given (``None``: nothing is
written); the computations live elsewhere. The package never calls ``matplotlib.use`` or
pyplot: the figures are drawn on their own Agg canvas, so the caller's backend and pyplot's
figure list stay untouched. matplotlib is the ``[view]`` extra. The 3D views of a grasp are in :mod:`conegrasp.report.view`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..extras import MissingExtra

DPI = 160
_STYLE = {"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "savefig.bbox": "tight"}


def require_matplotlib():
    """The matplotlib module, or :class:`~conegrasp.extras.MissingExtra` naming ``[view]``."""
    try:
        import matplotlib
    except ImportError as exc:
        raise MissingExtra("figures", "view", "matplotlib") from exc
    return matplotlib


def _style():
    """The figures' rc settings, for the block that draws and writes them."""
    return require_matplotlib().rc_context(_STYLE)


def new_figure(figsize, ncols: int = 1):
    """A :class:`~matplotlib.figure.Figure` on its own Agg canvas, with ``ncols`` axes
    (pyplot is not involved: the caller's backend and figure list are untouched)."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(1, ncols)


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=DPI)
    return fig


def _scale_label(scale: float) -> str:
    e = int(round(math.log10(scale)))
    return f"$\\times 10^{{{e}}}$" if e else ""


def plot_zeta_rho(path, rho, zeta, *, bisection=((), ()), rho_s=None, zeta_scale=1.0,
                  paper_points=None, labels=("mm", "")):
    """ζ*(ρ) with the bisection points marked (Figures 8, 12).

    Parameters
    ----------
    path : str or Path or None
        The file to write (.png, .pdf, .svg); None writes nothing.
    rho, zeta : (k,) float
        The curve: radii (length units) and ζ* (for ‖u‖ = 1).
    bisection : ((l,) float, (l,) float)
        The radii evaluated by Algorithm 2 and their ζ* ("+" markers).
    rho_s : float, optional
        ρ^S, drawn as a dotted vertical line.
    zeta_scale : float
        ζ* is plotted in units of ``zeta_scale`` (the paper uses 1e-2 for the
        wedge and 1e-1 for the pipe).
    paper_points : (rho, zeta) arrays, optional
        The paper's printed (ρ, ζ*) values, drawn as open circles.
    labels : (str, str)
        The length unit of the axes and the figure's title.
    """
    path = None if path is None else Path(path)
    bisection_rho, bisection_zeta = bisection
    length_unit, title = labels
    with _style():
        fig, ax = new_figure((6.0, 4.0))
        ax.plot(rho, np.asarray(zeta) / zeta_scale, "-", color="C0", lw=1.6,
                label=r"$\zeta^*(\rho)$, Algorithm 1 ($\kappa = 1$)")
        if len(bisection_rho):
            ax.plot(bisection_rho, np.asarray(bisection_zeta) / zeta_scale, "+", color="C3",
                    ms=9, mew=1.6, label=r"$(\rho, \zeta^*)$ in the loops of Algorithm 2")
        if paper_points is not None and len(paper_points[0]):
            ax.plot(paper_points[0], np.asarray(paper_points[1]) / zeta_scale, "o", mfc="none",
                    color="k", ms=6, label="paper (Table / text)")
        ax.axhline(0.0, color="k", lw=0.8)
        if rho_s is not None:
            ax.axvline(rho_s, color="C2", ls=":", lw=1.2, label=f"$\\rho^S$ = {rho_s:.4f} {length_unit}")
        ax.set_xlabel(f"region radius $\\rho$ ({length_unit})")
        ax.set_ylabel(f"$\\zeta^*$ ({_scale_label(zeta_scale)}, unit twist $\\|u\\| = 1$)")
        ax.set_xlim(min(rho), max(rho))
        if title:
            ax.set_title(title)
        ax.legend(loc="upper left", fontsize=8)
        _finish(fig, path)
    return fig


def plot_trajectory(path, rho, points, center, *, axes=((1, "y"), (2, "z")),
                    rho_marks=(), length_unit="mm", title=""):
    """The trajectory of a contact's worst placement r_i*(ρ) (Figure 9).

    Parameters
    ----------
    rho : (k,) float
        Radii, increasing.
    points : (k, 3) float
        r_i* at each radius.
    center : (3,) float
        Planned point r0_i.
    axes : ((int, str), (int, str))
        The two world coordinates spanning the contact's face, with their names (the
        wedge's C1 lies in x = −25, so (1, "y") and (2, "z")).
    rho_marks : sequence of float
        Radii whose ball boundary is drawn as a dashed circle.
    """
    path = None if path is None else Path(path)
    rho = np.asarray(rho, float)
    P = np.asarray(points, float)
    c = np.asarray(center, float)
    (a, name_a), (b, name_b) = axes
    names = (name_a, name_b)
    with _style():
        fig, (ax1, ax2) = new_figure((10.0, 4.2), 2)
        sc = ax1.scatter(P[:, a], P[:, b], c=rho, cmap="viridis", s=14, zorder=3)
        ax1.plot(P[:, a], P[:, b], "-", color="0.5", lw=0.8, zorder=2)
        ax1.plot([c[a]], [c[b]], "k*", ms=10, label=r"planned point $r_{01}$", zorder=4)
        t = np.linspace(0, 2 * np.pi, 200)
        for k, rm in enumerate(rho_marks):
            ax1.plot(c[a] + rm * np.cos(t), c[b] + rm * np.sin(t), "--", color="0.6", lw=0.8,
                     label=r"$\|r - r_{01}\| = \rho$" if k == 0 else None)
        ax1.set_aspect("equal", adjustable="datalim")
        ax1.set_xlabel(f"${names[0]}$ of $r_1^*$ ({length_unit})")
        ax1.set_ylabel(f"${names[1]}$ of $r_1^*$ ({length_unit})")
        ax1.set_title("path of $r_1^*$ in the contact face")
        fig.colorbar(sc, ax=ax1, label=f"$\\rho$ ({length_unit})")
        # legends below the axes, where they cannot cover the points
        ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8)
        d = np.linalg.norm(P - c, axis=1)
        ax2.plot(rho, P[:, a] - c[a], "-", label=f"${names[0]}_1^* - {names[0]}_{{01}}$")
        ax2.plot(rho, P[:, b] - c[b], "-", label=f"${names[1]}_1^* - {names[1]}_{{01}}$")
        ax2.plot(rho, d, "k:", label=r"$\|r_1^* - r_{01}\|$")
        ax2.set_xlabel(f"region radius $\\rho$ ({length_unit})")
        ax2.set_ylabel(f"offset from $r_{{01}}$ ({length_unit})")
        ax2.set_title("coordinates of $r_1^*$ versus $\\rho$")
        ax2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8)
        if title:
            fig.suptitle(title, y=1.03)
        _finish(fig, path)
    return fig


def plot_rho_kappa(path, kappa, rho_s, *, limit=None, critical=None, log_x=False,
                   paper=(None, None), labels=("mm", "")):
    """ρ^S versus κ (Algorithm 3; Figures 10, 13).

    Parameters
    ----------
    kappa, rho_s : (k,) float
        Finite reduction rates κ ≥ 1 and ρ^S(κ).
    limit : float or (float, str), optional
        ρ^S(κ = ∞) (frictionless: the form-closure limit), drawn dashed above
        everything else, and visible at ρ^S = 0 (the y-axis starts below 0); with its
        legend label when given as a pair.
    critical : float, optional
        κ at which the nominal grasp stops being force-closure (ρ^S = 0).
    paper : (float or None, float or None)
        The paper's printed limit (a wide grey band under the computed line, so that both
        show where they coincide) and its printed κ at which ρ^S reaches 0 (marked beside
        ours).
    labels : (str, str)
        The length unit of the axes and the figure's title.
    """
    path = None if path is None else Path(path)
    paper_limit, paper_critical = paper
    length_unit, title = labels
    limit, limit_label = limit if isinstance(limit, tuple) else (limit, None)
    k = np.asarray(kappa, float)
    r = np.asarray(rho_s, float)
    with _style():
        fig, ax = new_figure((6.0, 4.0))
        ax.plot(k, r, "o-", color="C0", ms=4, lw=1.5, zorder=3, label=r"$\rho^S(\kappa)$, Algorithm 3")
        if paper_limit is not None:
            ax.axhline(paper_limit, color="0.55", ls="-", lw=5.0, alpha=0.35, zorder=2,
                       label=f"paper: $\\rho^S(\\infty)$ = {paper_limit:.4f} {length_unit}")
        if limit is not None:
            _limit_line(ax, limit, limit_label or f"$\\rho^S(\\infty)$ = {limit:.4f} {length_unit}")
        if critical is not None and math.isfinite(critical):
            ax.axvline(critical, color="C3", ls=":", lw=1.4, zorder=3,
                       label=f"nominal grasp loses force-closure: $\\kappa$ = {critical:.4f}")
        if paper_critical is not None:
            ax.axvline(paper_critical, color="k", ls=(0, (1, 3)), lw=1.2, zorder=3,
                       label=f"paper: $\\rho^S$ reaches 0 \"as $\\kappa$ increases to {paper_critical:g}\"")
        if log_x:
            ax.set_xscale("log")
        ax.set_xlabel(r"friction reduction rate $\kappa$ ($\mu = \mu_0/\kappa$)")
        ax.set_ylabel(f"$\\rho^S$ ({length_unit})")
        _ylim_from_zero(ax, list(r) + ([limit] if limit is not None else []))
        if title:
            ax.set_title(title)
        ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
        _finish(fig, path)
    return fig


def _kappa_axis(k_fin, k_all):
    """Log x-axis when the finite κ span more than a decade."""
    return len(k_fin) > 1 and max(k_fin) / min(k_fin) > 10.0


def plot_tolerance(path, samples, iterations, *, bracket, kappa=1.0, zero_band=0.0,
                   length_unit="length units", title=""):
    """ζ*(ρ) as Algorithm 2 saw it, with its loops and final bracket.

    Parameters
    ----------
    path : str or Path or None
        Output file (.png, .pdf or .svg).
    samples : ((k,) float, (k,) float)
        (ρ, ζ*): every radius Algorithm 2 evaluated (ρ = 0 and ρ^U included) and ζ*
        there, sorted by ρ.
    iterations : list of dict
        The loops (``loop``, ``rho``, ``zeta_star``, ``verdict``), numbered on the plot.
    bracket : (float, float, float)
        (ρ1, ρ2, ρ^S): the final bracket (force-closure at ρ1, not at ρ2) and ρ^S.
    kappa : float
        The friction reduction rate of the search (in the title).
    zero_band : float
        A loop moved ρ1 when ζ* < −zero_band (Algorithm 2's test), else ρ2.
    """
    path = None if path is None else Path(path)
    rho = np.asarray(samples[0], float)
    zeta = np.asarray(samples[1], float)
    rho1, rho2, rho_s = bracket
    with _style():
        fig, ax = new_figure((6.0, 4.0))
        ax.plot(rho, zeta, "-", color="0.6", lw=1.0, zorder=1,
                label=r"$\zeta^*(\rho)$ at the radii evaluated (Algorithm 1)")
        fc = np.array([it["zeta_star"] < -zero_band for it in iterations], bool)
        ir = np.array([it["rho"] for it in iterations], float)
        iz = np.array([it["zeta_star"] for it in iterations], float)
        if len(ir):
            ax.plot(ir[fc], iz[fc], "o", color="C0", ms=5, zorder=3,
                    label=r"loop with $\zeta^* < 0$: $\rho_1 \leftarrow \rho$")
            ax.plot(ir[~fc], iz[~fc], "s", color="C3", ms=5, zorder=3,
                    label=r"loop with $\zeta^* \geq 0$: $\rho_2 \leftarrow \rho$")
            for it in iterations[:12]:
                ax.annotate(str(it["loop"]), (it["rho"], it["zeta_star"]), textcoords="offset points",
                            xytext=(4, 4), fontsize=7, color="0.3")
        ends = [(r, z) for r, z in zip(rho, zeta) if r in (rho.min(), rho.max())]
        if ends:
            ax.plot([e[0] for e in ends], [e[1] for e in ends], "D", color="k", ms=4, zorder=3,
                    label=r"$\rho = 0$ and $\rho^U$")
        ax.axhline(0.0, color="k", lw=0.8, zorder=0)
        if rho2 > rho1:
            ax.axvspan(rho1, rho2, color="C2", alpha=0.25, lw=0, zorder=0,
                       label=f"bracket [{rho1:.4f}, {rho2:.4f}]")
        ax.axvline(rho_s, color="C2", ls=":", lw=1.2, label=f"$\\rho^S$ = {rho_s:.4f} {length_unit}")
        ax.set_xlabel(f"region radius $\\rho$ ({length_unit})")
        ax.set_ylabel(r"$\zeta^*$ (unit twist $\|u\| = 1$; $< 0$: force-closure)")
        kap = "\\infty" if math.isinf(kappa) else f"{kappa:g}"
        ax.set_title(f"{title}: Algorithm 2 ($\\kappa = {kap}$)" if title else
                     f"Algorithm 2 ($\\kappa = {kap}$)")
        ax.legend(loc="best", fontsize=7)
        _finish(fig, path)
    return fig


def plot_curve(path, kappa, rho_s, *, critical=None, critical_beyond=None,
               length_unit="length units", title=""):
    """ρ^S(κ) with the frictionless (form-closure) limit and κ_crit (Algorithm 3).

    Parameters
    ----------
    kappa, rho_s : (k,) float
        Reduction rates (``inf`` allowed: drawn as the horizontal limit) and ρ^S.
    critical : float, optional
        κ_crit (the nominal grasp stops being force-closure), when resolved.
    critical_beyond : float, optional
        When κ_crit lies beyond what the solver resolves: the bound κ_crit > this.
    """
    path = None if path is None else Path(path)
    k = np.asarray(kappa, float)
    r = np.asarray(rho_s, float)
    fin = np.isfinite(k)
    lim = r[~fin][0] if (~fin).any() else None
    with _style():
        fig, ax = new_figure((6.0, 4.0))
        if fin.any():
            ax.plot(k[fin], r[fin], "o-", color="C0", ms=4, lw=1.5, zorder=3,
                    label=r"$\rho^S(\kappa)$, Algorithm 3")
        if lim is not None:
            _limit_line(ax, lim, f"$\\kappa = \\infty$ (form-closure limit): $\\rho^S$ = {lim:.4f}")
        if critical is not None and math.isfinite(critical):
            ax.axvline(critical, color="C3", ls=":", lw=1.2,
                       label=f"$\\kappa_{{crit}}$ = {critical:.4g}: nominal grasp loses force-closure")
        if critical_beyond is not None:
            ax.plot([], [], " ", label=f"$\\kappa_{{crit}}$ > {critical_beyond:.0e} (beyond solver resolution)")
        if fin.any() and _kappa_axis(k[fin], k):
            ax.set_xscale("log")
        ax.set_xlabel(r"friction reduction rate $\kappa$ ($\mu = \mu_0/\kappa$)")
        ax.set_ylabel(f"$\\rho^S$ ({length_unit})")
        _ylim_from_zero(ax, r)
        ax.set_title(f"{title}: $\\rho^S$ - $\\kappa$ curve" if title else r"$\rho^S$ - $\kappa$ curve")
        ax.legend(loc="best", fontsize=7)
        _finish(fig, path)
    return fig


def _limit_line(ax, value, label, **kw):
    """The κ = ∞ line, drawn above the data and visible even at ρ^S = 0 (on the x-axis)."""
    ax.axhline(value, color="C1", ls="--", lw=1.8, zorder=4, label=label, **kw)


def _ylim_from_zero(ax, values):
    """y from a little below 0, so that lines at ρ^S = 0 are not hidden by the axis."""
    v = np.asarray(values, float)
    top = float(np.nanmax(v)) if v.size and np.isfinite(v).any() else 1.0
    top = top if top > 0 else 1.0
    ax.set_ylim(-0.04 * top, 1.12 * top)
