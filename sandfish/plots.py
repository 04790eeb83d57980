"""Figures in the style of the paper's panels (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sandfish import rft  # noqa: E402
from sandfish.io import atomic_path  # noqa: E402
from sandfish.media import get_medium  # noqa: E402

__all__ = ["rft_figure", "save_figure"]

# Ref: figure 6a/7a caption: the RFT band spans maximum (flat head) and 30 % of the maximum drag.
TAPERED_HEAD_DRAG_BOUND = 0.3
# Ref: section 5: net force on each body element scaled by 0.5 matches the square-tube simulation.
PAPER_THRUST_SCALE = 0.5


def save_figure(fig, path) -> None:
    """Write ``fig`` as PNG atomically (temporary name, then rename) and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def rft_curves(medium="glass-3mm-lp", n_points: int = 100, a_max: float = 0.6):
    """The RFT curves of figures 6a and 7a: dict of name -> curve dict (see :func:`rft.curve`)."""
    a = np.linspace(a_max / n_points, a_max, n_points)
    return {
        "flat head": rft.curve(a, medium, head_drag=1.0),
        "30% head drag": rft.curve(a, medium, head_drag=TAPERED_HEAD_DRAG_BOUND),
        "flat head, thrust x 0.5": rft.curve(a, medium, head_drag=1.0,
                                             thrust_scale=PAPER_THRUST_SCALE),
    }


def rft_figure(medium="glass-3mm-lp", n_points: int = 100, curves=None):
    """Two panels: eta vs A/lambda (figure 6a, RFT) and speed per cycle vs A/lambda (figure 7a).

    Returns (fig, curves). The band between flat head and 30 % head drag is shaded as in the
    paper; the analytic region solutions (eqs. 5.2, 5.4, 5.6) are drawn in grey where the medium
    has table S2 coefficients.
    """
    med = get_medium(medium)
    curves = curves or rft_curves(med, n_points)
    flat, tapered, half = (curves[k] for k in ("flat head", "30% head drag",
                                               "flat head, thrust x 0.5"))
    a = flat["a_over_lambda"]
    fig, (ax_eta, ax_spc) = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((ax_eta, "eta", r"wave efficiency $\eta$"),
                           (ax_spc, "speed_per_cycle", "speed (bl / cycle)")):
        ax.fill_between(a, flat[key], tapered[key], color="pink", alpha=0.6,
                        label="RFT: flat head .. 30% head drag")
        ax.plot(a, flat[key], color="palevioletred", lw=1)
        ax.plot(a, tapered[key], color="palevioletred", lw=1)
        ax.plot(a, half[key], color="red", lw=1.5, label="RFT, body force x 0.5")
        ax.set_xlabel(r"$A/\lambda$")
        ax.set_ylabel(label)
        ax.set_xlim(0, a[-1])
        ax.set_ylim(0, 1.0 if key == "eta" else None)
    if med.regions:
        for region, (lo, hi) in rft.REGION_BOUNDS.items():
            aa = np.linspace(max(lo, 1e-3), hi, 40)
            eta = np.asarray(rft.analytic_wave_efficiency(aa, region, med.regions))
            ok = (eta > 0) & (eta < 1.2)
            ax_eta.plot(aa[ok], eta[ok], color="grey", lw=1.5,
                        label="analytic regions 1-3" if region == 1 else None)
            ax_eta.axvline(hi, color="k", ls="--", lw=0.6)
    for ax in (ax_eta, ax_spc):
        ax.legend(fontsize=7, loc="lower right" if ax is ax_eta else "upper right")
    ax_eta.set_title(f"RFT, {med.name} (figure 6a)", fontsize=9)
    ax_spc.set_title(f"RFT, {med.name} (figure 7a)", fontsize=9)
    fig.tight_layout()
    return fig, curves


def swim_figure(result, midlines_per_cycle: int = 4):
    """Trajectory and midlines of a swimming run (top view), and forward position vs time.

    Returns the figure. Midlines are drawn ``midlines_per_cycle`` times per cycle over the
    averaging window; the centre-of-mass path over the whole run.
    """
    p = result.parameters
    fig, (ax_top, ax_x) = plt.subplots(1, 2, figsize=(11, 4),
                                       gridspec_kw={"width_ratios": [2.2, 1]})
    lines = result.world_midlines()
    t = result.time
    samples_per_cycle = max(1, int(round(1.0 / (p["frequency"] * (t[1] - t[0])))))
    stride = max(1, samples_per_cycle // midlines_per_cycle)
    in_window = np.flatnonzero(t >= result.window[0] - 1e-9)[::stride]
    cmap = plt.get_cmap("viridis")
    for j, k in enumerate(in_window):
        ax_top.plot(lines[k, :, 0] * 100, lines[k, :, 1] * 100, color=cmap(j / len(in_window)),
                    lw=1.2)
        ax_top.plot(lines[k, 0, 0] * 100, lines[k, 0, 1] * 100, "o", ms=2.5,
                    color=cmap(j / len(in_window)))
    ax_top.plot(result.com[:, 0] * 100, result.com[:, 1] * 100, "k-", lw=1, label="centre of mass")
    ax_top.set_aspect("equal")
    ax_top.set_xlabel("x (cm)")
    ax_top.set_ylabel("y (cm)")
    ax_top.legend(fontsize=7, loc="upper left")
    ax_top.set_title(f"{p['body']} ({p['shape']}, N = {p['n_segments']}) in {p['medium']}: "
                     f"A/lambda = {p['a_over_lambda']:g}, f = {p['frequency']:g} Hz, "
                     f"eta = {result.eta:.3f}", fontsize=9)
    ax_x.plot(t, result.com[:, 0] * 100, "k-")
    ax_x.axvspan(*result.window, color="0.9", label="averaging window")
    ax_x.set_xlabel("t (s)")
    ax_x.set_ylabel("CoM x (cm)")
    ax_x.legend(fontsize=7)
    fig.tight_layout()
    return fig
