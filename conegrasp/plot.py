"""Figures of the paper (matplotlib, Agg backend; PNG files).

* :func:`plot_zeta_rho` — the ζ*–ρ curve of Algorithm 1 with the points
  (ρ, ζ*) visited by the bisection of Algorithm 2 (Figures 8 and 12);
* :func:`plot_trajectory` — the worst placement r_1* as ρ grows (Figure 9);
* :func:`plot_rho_kappa` — the ρ^S–κ curve of Algorithm 3 (Figures 10 and 13).

Every function takes plain arrays, writes one PNG and returns its path; the
computations live elsewhere (:mod:`conegrasp.reproduce`).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 160
_STYLE = {"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "savefig.bbox": "tight"}


def _scale_label(scale: float) -> str:
    e = int(round(math.log10(scale)))
    return f"$\\times 10^{{{e}}}$" if e else ""


def plot_zeta_rho(path, rho, zeta, *, bisection_rho=(), bisection_zeta=(), rho_s=None,
                  zeta_scale=1.0, length_unit="mm", title="", paper_points=None) -> Path:
    """ζ*(ρ) with the bisection points marked (Figures 8, 12).

    Parameters
    ----------
    path : str or Path
        Output PNG.
    rho, zeta : (k,) float
        The curve: radii (length units) and ζ* (for ‖u‖ = 1).
    bisection_rho, bisection_zeta : (l,) float
        The radii evaluated by Algorithm 2 and their ζ* ("+" markers).
    rho_s : float, optional
        ρ^S, drawn as a dotted vertical line.
    zeta_scale : float
        ζ* is plotted in units of ``zeta_scale`` (the paper uses 1e-2 for the
        wedge and 1e-1 for the pipe).
    paper_points : (rho, zeta) arrays, optional
        The paper's printed (ρ, ζ*) values, drawn as open circles.
    """
    path = Path(path)
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(6.0, 4.0))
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
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return path


def plot_trajectory(path, rho, points, center, *, coords=(1, 2), names=("y", "z"),
                    length_unit="mm", title="", rho_marks=()) -> Path:
    """The trajectory of a contact's worst placement r_i*(ρ) (Figure 9).

    Parameters
    ----------
    rho : (k,) float
        Radii, increasing.
    points : (k, 3) float
        r_i* at each radius.
    center : (3,) float
        Planned point r0_i.
    coords : (int, int)
        The two world coordinates spanning the contact's face (the wedge's
        C1 lies in x = −25, so y and z).
    rho_marks : sequence of float
        Radii whose ball boundary is drawn as a dashed circle.
    """
    path = Path(path)
    rho = np.asarray(rho, float)
    P = np.asarray(points, float)
    c = np.asarray(center, float)
    a, b = coords
    with plt.rc_context(_STYLE):
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10.0, 4.2))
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
        ax1.legend(loc="best", fontsize=8)
        d = np.linalg.norm(P - c, axis=1)
        ax2.plot(rho, P[:, a] - c[a], "-", label=f"${names[0]}_1^* - {names[0]}_{{01}}$")
        ax2.plot(rho, P[:, b] - c[b], "-", label=f"${names[1]}_1^* - {names[1]}_{{01}}$")
        ax2.plot(rho, d, "k:", label=r"$\|r_1^* - r_{01}\|$")
        ax2.set_xlabel(f"region radius $\\rho$ ({length_unit})")
        ax2.set_ylabel(f"offset from $r_{{01}}$ ({length_unit})")
        ax2.set_title("coordinates of $r_1^*$ versus $\\rho$")
        ax2.legend(loc="best", fontsize=8)
        if title:
            fig.suptitle(title, y=1.03)
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return path


def plot_rho_kappa(path, kappa, rho_s, *, limit=None, limit_label=None, critical=None,
                   length_unit="mm", title="", log_x=False, paper_limit=None) -> Path:
    """ρ^S versus κ (Algorithm 3; Figures 10, 13).

    Parameters
    ----------
    kappa, rho_s : (k,) float
        Finite reduction rates κ ≥ 1 and ρ^S(κ).
    limit : float, optional
        ρ^S(κ = ∞) (frictionless: the form-closure limit), drawn dashed.
    critical : float, optional
        κ at which the nominal grasp stops being force-closure (ρ^S = 0).
    paper_limit : float, optional
        The paper's printed limit, drawn as a thin dotted line.
    """
    path = Path(path)
    k = np.asarray(kappa, float)
    r = np.asarray(rho_s, float)
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(6.0, 4.0))
        ax.plot(k, r, "o-", color="C0", ms=4, lw=1.5, label=r"$\rho^S(\kappa)$, Algorithm 3")
        if limit is not None:
            ax.axhline(limit, color="C1", ls="--", lw=1.2,
                       label=limit_label or f"$\\rho^S(\\infty)$ = {limit:.4f} {length_unit}")
        if paper_limit is not None:
            ax.axhline(paper_limit, color="k", ls=":", lw=0.9,
                       label=f"paper: {paper_limit:.4f} {length_unit}")
        if critical is not None and math.isfinite(critical):
            ax.axvline(critical, color="C3", ls=":", lw=1.2,
                       label=f"nominal grasp loses force-closure: $\\kappa$ = {critical:.4f}")
        if log_x:
            ax.set_xscale("log")
        ax.set_xlabel(r"friction reduction rate $\kappa$ ($\mu = \mu_0/\kappa$)")
        ax.set_ylabel(f"$\\rho^S$ ({length_unit})")
        ax.set_ylim(bottom=0)
        if title:
            ax.set_title(title)
        ax.legend(loc="upper right", fontsize=8)
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return path
