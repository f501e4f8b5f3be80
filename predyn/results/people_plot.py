"""``predyn people``'s figure (PNG): each run's left-leg sagittal angles, moments and powers, its hip's
adduction and abductor moment, and its pelvis roll, tilt and rotation over the leg's cycle, beside
each curves table given (its mean ± SD band, or its mean line where it has no SD; one style per
table) and the published values (:mod:`predyn.results.people`) in black.

Each run's correlation and RMS difference with each table's mean, over the cycle and over the
run's stance, stand in its legend entry, and in the panel's title when one run is drawn. A failed run is drawn dashed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from predyn.results.overlay import save_png  # noqa: E402
from predyn.references import QUANTITIES, Curves, Peak, unit  # noqa: E402
from predyn.results.people import Row, run_curves  # noqa: E402
from predyn.results.run import Run  # noqa: E402
from predyn.views.plots import stance_share  # noqa: E402

WORDS = {"at_strike": "at strike", "max_stance": "stance peak", "min_stance": "stance least", "max": "peak",
         "min": "least"}
PANELS = (("hip_flexion", "knee_flexion", "ankle_dorsiflexion"),
          ("hip_extensor_moment", "knee_extensor_moment", "ankle_plantarflexor_moment"),
          ("hip_power", "knee_power", "ankle_power"),
          ("hip_adduction", "hip_abductor_moment"),
          ("pelvis_roll", "pelvis_tilt", "pelvis_rotation"))


# each curves table's (band colour, mean-line colour, line style), in the order given
REFERENCE_STYLES = (("0.75", "0.35", "-"), ("navajowhite", "saddlebrown", "--"), ("lightsteelblue", "midnightblue", ":"))


def _fit(rows: Sequence[Row], quantity: str, references: Sequence[Curves]) -> str:
    """"r 0.93, RMS 12.1 deg (stance 0.97, 5.2)" of ``quantity`` in a run's rows against its table;
    against several, "riener r 0.98, RMS 7.03; bovi r 0.73, RMS 20" (the whole cycle's only, in
    the quantity's unit); "" without a curve."""
    fits = []
    for curves in references:
        got = {r.measure: r for r in rows if r.quantity == quantity and r.source == curves.path.name}
        if "r" not in got:
            continue
        r, rms = got["r"].value, got["rms"].value
        fits.append(f"{curves.name} r {r:.2f}, RMS {rms:.3g}" if len(references) > 1 else
                    f"r {r:.2f}, RMS {rms:.3g} {got['rms'].unit} "
                    f"(stance {got['r_stance'].value:.2f}, {got['rms_stance'].value:.3g})")
    return "; ".join(fits)


def _draw_references(ax, references: Sequence[Curves], quantity: str) -> None:
    """Each table's mean ± SD band and mean line, or its mean alone (a thicker line), in its style."""
    for k, curves in enumerate(references):
        if quantity not in curves.mean:
            continue
        band, line, style = REFERENCE_STYLES[k % len(REFERENCE_STYLES)]
        mean, sd = curves.mean[quantity], curves.sd[quantity]
        if np.all(np.isfinite(sd)):
            ax.fill_between(curves.cycle, mean - sd, mean + sd, color=band, alpha=0.6,
                            label=f"people, mean ± SD ({curves.name})")
            ax.plot(curves.cycle, mean, color=line, ls=style, lw=1.0)
        else:  # a reference of means only
            ax.plot(curves.cycle, mean, color=line, ls=style, lw=2.0, label=f"people, mean ({curves.name})")


def _draw_peaks(ax, peaks: Sequence[Peak], quantity: str, stance: float) -> None:
    for k, p in enumerate(q for q in peaks if q.quantity == quantity):
        cited = re.match(r".*?\d{4}", p.source)
        label = (f"{WORDS[p.measure]} {p.mean:g}" + ("" if math.isnan(p.sd) else f" ± {p.sd:g}")
                 + f" ({cited.group(0) if cited else p.source})")
        if p.measure == "at_strike":
            ax.errorbar([0.0], [p.mean], yerr=None if math.isnan(p.sd) else [p.sd], fmt="k*", markersize=9,
                        label=label)
            continue
        span = (0.0, stance) if p.measure.endswith("_stance") else (0.0, 100.0)
        ax.hlines(p.mean, *span, colors="k", linestyles=("-", ":", "--")[k % 3], label=label)
        if not math.isnan(p.sd):
            ax.fill_between(span, p.mean - p.sd, p.mean + p.sd, color="0.3", alpha=0.12)


def plot_people(runs: Sequence[Run], labels: Sequence[str], table: Sequence[tuple[str, Sequence[Row]]],
                peaks: Sequence[Peak], references: Sequence[Curves], path: Path) -> None:
    """5 × 3 panels (sagittal angles, moments and powers, the hip's frontal plane, pelvis) of every run
    against people (``peaks`` and the curves tables ``references``), in one PNG."""
    fig, axes = plt.subplots(len(PANELS), 3, figsize=(14, 18), sharex=True)
    stance = stance_share(runs[0])
    drawn = [run_curves(run) for run in runs]  # (cycle, curves) of each run
    for row, quantities in enumerate(PANELS):
        for col, quantity in enumerate(quantities):
            ax = axes[row, col]
            _draw_references(ax, references, quantity)
            for k, (run, (cycle, values), (label, rows)) in enumerate(zip(runs, drawn, table)):
                fit = _fit(rows, quantity, references)
                name = f"{label} (FAILED)" if run.failed else label
                ax.plot(cycle, values[quantity], color=f"C{k % 10}", ls="--" if run.failed else "-", lw=1.4,
                        label=f"{name}: {fit}" if fit else name)
            _draw_peaks(ax, peaks, quantity, stance)
            title = f"{QUANTITIES[quantity][2]} ({unit(quantity)})"
            fit = _fit(table[0][1], quantity, references) if len(runs) == 1 else ""
            ax.set_title(f"{title}\n{fit}" if fit else title, fontsize=10)
            ax.axvline(stance, color="0.6", ls="--", lw=0.8)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6, loc="best")
    for row, quantities in enumerate(PANELS):
        for ax in axes[row, len(quantities):]:
            ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("% of the left leg's cycle (strike to strike; dashed: its lift-off)")
    fig.suptitle("stair ascent: predyn beside healthy adults (published values in black)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    save_png(fig, path)
