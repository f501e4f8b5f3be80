"""A run beside healthy adults climbing stairs: the left leg's sagittal angles, moments and
powers, its hip's adduction and abductor moment, and the pelvis's roll, tilt and rotation over
the leg's cycle, against published values.

The left leg's cycle runs from its strike (t = 0) to its next one (t = 2T), in % of 2T; it
stands until its lift-off at T + t_ds. Angles are in degrees with predyn's signs (flexion,
dorsiflexion, adduction +; ``pelvis_rx`` roll, left side up +; ``pelvis_ry`` tilt, forward +;
``pelvis_rz`` rotation, turned to the left +). Moments are net internal joint moments per kg of
body mass (N·m/kg), extensor (hip, knee), abductor (hip) and plantarflexor (ankle) positive:
−(τ + τ_passive) / m of the flexion / adduction / dorsiflexion DOF, τ_passive from
``passive_torques.csv`` where the run has one. Powers are the net moment of the flexion /
dorsiflexion DOF times its angular velocity per kg (W/kg, + where the joint generates energy):
(τ + τ_passive) q̇ / m, the sagittal joint power of gait analysis.

Two kinds of reference: the published values predyn ships (``predyn/data/people/stair_ascent_peaks.csv``:
a quantity's value at the strike, or its stance or cycle extreme, mean ± SD), and tables of
curves when asked (``cycle_pct`` then ``QUANTITY_mean`` [and ``QUANTITY_sd``] columns, docs/people.md;
the shipped ones, :data:`~predyn.references.SHIPPED_CURVES`: Bovi et al. 2011's adults stepping up,
mean ± SD, and Riener et al. 2002's step-over-step climbing, means), against each of which every
curve it holds gets its correlation, RMS difference and share of the cycle outside mean ± SD (where
the table has an SD), in rows whose ``source`` names the table; a quantity no table holds gets the
run's own extremes.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from predyn.errors import InputError
from predyn.results.run import Run
from predyn.inverse import PASSIVE_FILE
from predyn.tables import write_atomic
from predyn.references import QUANTITIES, Curves, Peak, read_peaks, unit
from predyn.views.plots import stance_share

@dataclass(frozen=True)
class Row:
    """One line of the comparison: ``measure`` of ``quantity`` for the run, beside people's.

    Measures: :data:`MEASURES`, and for a curve ``r`` (Pearson), ``rms`` (the quantity's unit)
    and ``outside_sd_pct`` (% of the reference's cycle points outside mean ± SD), over the whole
    cycle and, as ``r_stance``, ``rms_stance``, over the run's stance (its strike to its lift-off)."""

    quantity: str
    measure: str
    unit: str
    value: float
    people: float = math.nan
    people_sd: float = math.nan
    source: str = ""


def run_curves(run: Run) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(cycle (m,) % of the left leg's cycle, {quantity: (m,) values in its unit})."""
    time, q = run.motion
    tau_time = run.torques[0]
    passive_time = run.passive_torques[0]
    if passive_time.shape != tau_time.shape or not np.allclose(passive_time, tau_time):
        raise InputError(str(run.path / PASSIVE_FILE), "time", "its sample times are not those of torques.csv")
    tau = run.joint_moments[1]  # τ + τ_passive, the net joint moment
    if tau_time.shape != time.shape or not np.allclose(tau_time, time):
        raise InputError(str(run.path / "torques.csv"), "time", "its sample times are not those of motion.csv")
    missing = [d for d, _, _ in QUANTITIES.values() if d not in run.dof_names]
    if missing:
        raise InputError(str(run.path / "summary.json"), "dofs", f"no DOF {missing[0]!r}: not predyn's human")
    velocity_time, qd = run.velocities
    if velocity_time.shape != time.shape or not np.allclose(velocity_time, time):
        raise InputError(str(run.path / "velocities.csv"), "time", "its sample times are not those of motion.csv")
    col = {name: k for k, name in enumerate(run.dof_names)}
    curves = {}
    for quantity, (dof, kind, _) in QUANTITIES.items():
        j = col[dof]
        if kind == "angle":
            curves[quantity] = np.degrees(q[:, j])
        elif kind == "moment":
            curves[quantity] = -tau[:, j] / run.body_mass
        else:  # power
            curves[quantity] = tau[:, j] * qd[:, j] / run.body_mass
    return 100.0 * (time - time[0]) / (2 * run.step_time), curves


def measure(cycle: np.ndarray, values: np.ndarray, name: str, stance: float) -> float:
    """``name`` (:data:`MEASURES`) of ``values`` over ``cycle`` (%), the foot standing until ``stance`` %."""
    if name == "at_strike":
        return float(np.interp(0.0, cycle, values))
    part = values[cycle <= stance + 1e-9] if name.endswith("_stance") else values
    return float(np.max(part) if name.startswith("max") else np.min(part))


def _fit(run: np.ndarray, mean: np.ndarray) -> tuple[float, float]:
    """(Pearson r, RMS difference) of two curves at the same points; r nan where one is flat."""
    spread = float(np.std(run) * np.std(mean))
    r = float(np.mean((run - run.mean()) * (mean - mean.mean())) / spread) if spread > 0 else math.nan
    return r, float(np.sqrt(np.mean((run - mean) ** 2)))


def curve_rows(cycle: np.ndarray, values: np.ndarray, quantity: str, curves: Curves,
               stance: float = 100.0) -> list[Row]:
    """r, RMS difference and % outside mean ± SD (NaN for a reference without SD) of the run's curve
    resampled at the reference's cycle points, r and RMS over those up to ``stance`` % (the run's
    lift-off), and both curves' extremes (the reference's mean curve)."""
    mean, sd = curves.mean[quantity], curves.sd[quantity]
    run = np.interp(curves.cycle, cycle, values)
    r, rms = _fit(run, mean)
    standing = curves.cycle <= stance + 1e-9
    r_stance, rms_stance = _fit(run[standing], mean[standing])
    u, source = unit(quantity), curves.path.name
    return [Row(quantity, "r", "", r, source=source),
            Row(quantity, "rms", u, rms, source=source),
            Row(quantity, "outside_sd_pct", "%", float(100.0 * np.mean(np.abs(run - mean) > sd + 1e-12))
                if np.all(np.isfinite(sd)) else math.nan, source=source),
            Row(quantity, "r_stance", "", r_stance, source=source),
            Row(quantity, "rms_stance", u, rms_stance, source=source),
            Row(quantity, "min", u, float(np.min(values)), float(np.min(mean)), source=source),
            Row(quantity, "max", u, float(np.max(values)), float(np.max(mean)), source=source)]


def compare_run(run: Run, peaks: Sequence[Peak], references: Sequence[Curves] = ()) -> list[Row]:
    """The run against ``peaks`` and each of the curves tables ``references`` in turn; for a
    quantity none of them holds, the run's own extremes. The knee's least stance flexion is
    always there (its hyperextension check), beside each reference mean curve's where there are any."""
    cycle, values = run_curves(run)
    stance = stance_share(run)
    rows = []
    for quantity in QUANTITIES:
        holding = [curves for curves in references if quantity in curves.mean]
        for curves in holding:
            rows += curve_rows(cycle, values[quantity], quantity, curves, stance)
        if not holding:
            rows += [Row(quantity, m, unit(quantity), measure(cycle, values[quantity], m, stance))
                     for m in ("min", "max")]
    knee = Row("knee_flexion", "min_stance", "deg", measure(cycle, values["knee_flexion"], "min_stance", stance))
    knees = [Row(knee.quantity, knee.measure, knee.unit, knee.value,
                 measure(curves.cycle, curves.mean["knee_flexion"], "min_stance", stance), source=curves.path.name)
             for curves in references if "knee_flexion" in curves.mean]
    rows += knees or [knee]
    for p in peaks:
        rows.append(Row(p.quantity, p.measure, unit(p.quantity), measure(cycle, values[p.quantity], p.measure, stance),
                        p.mean, p.sd, p.source))
    return rows


CSV_HEADER = ("run", "quantity", "measure", "unit", "value", "people", "people_sd", "source")


def csv_text(table: Sequence[tuple[str, Sequence[Row]]]) -> str:
    """people.csv: one line per (run, row); ``people`` and ``people_sd`` empty where none."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    for label, rows in table:
        writer.writerows([label, r.quantity, r.measure, r.unit, _cell(r.value), _cell(r.people), _cell(r.people_sd),
                          r.source] for r in rows)
    return buffer.getvalue()


def _cell(value: float) -> str:
    return "" if math.isnan(value) else repr(float(value))


def printed(table: Sequence[tuple[str, Sequence[Row]]]) -> str:
    """The table as a terminal shows it: one line per measure, one column per run, then people's
    value (± SD) and its source."""
    first = table[0][1]
    lines = [["quantity", "measure", "unit", *(label for label, _ in table), "people", "source"]]
    for k, r in enumerate(first):
        people = "" if math.isnan(r.people) else f"{r.people:.3g}" + ("" if math.isnan(r.people_sd) else
                                                                      f" ± {r.people_sd:.2g}")
        lines.append([r.quantity, r.measure, r.unit, *("" if math.isnan(rows[k].value) else f"{rows[k].value:.3g}"
                                                       for _, rows in table), people, r.source])
    widths = [max(len(line[k]) for line in lines) for k in range(len(lines[0]))]
    numeric = range(3, len(lines[0]) - 1)
    return "\n".join("  ".join(c.rjust(w) if k in numeric else c.ljust(w) for k, (c, w) in
                               enumerate(zip(line, widths))).rstrip() for line in lines) + "\n"


def write_people(runs: Sequence[Run], labels: Sequence[str], out: Path, references: Sequence[Curves] = (),
                 peaks: Sequence[Peak] | None = None) -> list[tuple[str, list[Row]]]:
    """``out``/people.csv and people.png for ``runs`` against ``peaks`` and the curves tables
    ``references`` (``out`` made where missing); the table."""
    from predyn.results.people_plot import plot_people

    peaks = read_peaks() if peaks is None else peaks
    table = [(label, compare_run(run, peaks, references)) for run, label in zip(runs, labels)]
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "people.csv", csv_text(table))
    plot_people(runs, labels, table, peaks, references, out / "people.png")
    return table
