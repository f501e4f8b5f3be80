"""Re-derive ``predyn/data/people/stair_ascent_curves.csv`` from Bovi et al. (2011)'s electronic addendum.

Source: Bovi G, Rabuffetti M, Mazzoleni P, Ferrarin M (2011) A multiple-task gait analysis approach:
kinematic, kinetic and EMG reference data for healthy young and adult subjects. *Gait Posture*
33(1):6-13, doi:10.1016/j.gaitpost.2010.08.009 — its supplementary spreadsheet ``mmc3.xls``
(sheets "Joint Rotations", "Joint Moments", "Cycle Events", "Parameters"; per group (Young 6-17 y,
Adult 22-72 y) and task, three columns per variable: mean - SD, mean, mean + SD, at every 1 % of
the cycle from the ipsilateral foot strike). A copy is in the public GitHub repository
JonathanCamargo/EpicToolbox, ``Biomechanics/mmc3/mmc3.xls`` (commit 8eca2d5), next to the
journal's own supplementary material.

Run (not in CI: it needs the spreadsheet and ``xlrd``)::

    .tools/bin/uv run --no-project --with xlrd --with numpy python scripts/people_curves.py mmc3.xls \
        [--out predyn/data/people/stair_ascent_curves.csv] [--step 2]

What it takes and does (docs/people.md, "Sources", says the same):

* the **Adult** group's **Ascending** task ("step ascending"). The spreadsheet's own numbers show a
  step-up, not step-over-step stair climbing: one step of the stride is 6 % of its length (the
  other foot lands beside the first) and the cycle does not close (the knee strikes at 66 deg and
  ends at 19 deg). Its stance is a reference for stair stance; its swing is not;
* SD = (upper - lower) / 2 after checking that the band is symmetric about the mean;
* hip, knee flexion, hip adduction and the pelvis's obliquity as the spreadsheet gives them (flexion,
  adduction +; ipsilateral side up +, which is predyn's ``pelvis_rx`` + lifting the left side for the
  left leg's cycle);
* the **pelvic rotation** negated: the spreadsheet's internal rotation brings the ipsilateral side
  forward (checked: + at level walking's strike), which for the left leg is predyn's ``pelvis_rz`` −;
* the **ankle** shifted by a constant: the spreadsheet's ankle angle is not zero in the standing
  pose (level walking strikes at about -22 deg). With the foot flat on the step in single support
  (20-40 % of the cycle, where the foot segment's angle is checked to stay constant), the
  standing-zeroed dorsiflexion is the shank's forward tilt, -(shank segment angle); the
  shift is the mean over that window of -(shank) - ankle. The same rule on level walking's foot
  flat (15-30 %) gives a shift within 1.5 deg of it (checked);
* the **pelvic tilt** negated: in the spreadsheet hip = thigh - tilt (checked: RMS residual under 1 deg), so
  its tilt is positive backwards; predyn's ``pelvis_ry`` is positive forwards. Its zero is the
  protocol's pelvis frame (about 9 deg forward in level walking), not predyn's: not aligned;
* the moments (N·m/kg) as given: hip and knee extensor +, hip abductor +, ankle plantarflexor +
  (checked: level walking's late-stance ankle peak and its stance hip abductor moment are positive);
* the joint powers (W/kg, generation +) as given, after checking what they are: on level walking
  each joint's mean power curve is the mean extensor (plantarflexor) moment times the mean
  extension (plantarflexion) velocity of the sagittal angle, the cycle's duration from the
  Parameters sheet's cadence (correlation above 0.99 at the hip, knee and ankle; the hip's
  frontal-plane product added makes it worse): they are the sagittal powers;
* every ``--step`` % of the cycle (the spreadsheet's own points; nothing interpolated).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

GROUP, TASK = "Adult", "Ascending"
# quantity: (sheet, variable, sign)
TAKE = {
    "hip_flexion": ("Joint Rotations", "Hip Flex/Extension", 1.0),
    "knee_flexion": ("Joint Rotations", "Knee Flex/Extension", 1.0),
    "ankle_dorsiflexion": ("Joint Rotations", "Ankle Dorsi/Plantarflexion", 1.0),
    "hip_extensor_moment": ("Joint Moments", "Hip Ext/Flexion", 1.0),
    "knee_extensor_moment": ("Joint Moments", "Knee Ext/Flexion", 1.0),
    "ankle_plantarflexor_moment": ("Joint Moments", "Ankle Dorsi/Plantarflexion", 1.0),
    "hip_adduction": ("Joint Rotations", "Hip Ad/Abduction", 1.0),
    "hip_abductor_moment": ("Joint Moments", "Hip Ab/Adduction", 1.0),
    "pelvis_roll": ("Joint Rotations", "Pelvic Up/Down Obliquity", 1.0),
    "pelvis_tilt": ("Joint Rotations", "Pelvic Ant/Posterior Tilt", -1.0),
    "pelvis_rotation": ("Joint Rotations", "Pelvic Int/External Rotation", -1.0),
    "hip_power": ("Joint Power", "Hip", 1.0),
    "knee_power": ("Joint Power", "Knee", 1.0),
    "ankle_power": ("Joint Power", "Ankle", 1.0),
}
# joint power: (angle, moment) whose product it is in the sagittal plane (checked by sagittal_power_check)
SAGITTAL = {"Hip": ("Hip Flex/Extension", "Hip Ext/Flexion"), "Knee": ("Knee Flex/Extension", "Knee Ext/Flexion"),
            "Ankle": ("Ankle Dorsi/Plantarflexion", "Ankle Dorsi/Plantarflexion")}
FOOT_FLAT = {"Ascending": (20, 40), "Natural": (15, 30)}  # % of the cycle, single support, foot flat


class Book:
    def __init__(self, path: Path):
        import xlrd

        self.book = xlrd.open_workbook(str(path))

    def band(self, sheet: str, variable: str, group: str = GROUP, task: str = TASK):
        """(cycle % (101,), lower, mean, upper) of ``variable`` for ``group``'s ``task``."""
        s = self.book.sheet_by_name(sheet)
        groups = [s.cell_value(0, c) for c in range(s.ncols)]
        tasks = [s.cell_value(1, c) for c in range(s.ncols)]
        first = groups.index(group)
        (col,) = [c for c in range(first, first + 27) if tasks[c] == task]
        rows = [r for r in range(2, s.nrows) if s.cell_value(r, 0) == variable]
        if not rows:
            sys.exit(f"{sheet}: no variable {variable!r}")
        a = np.array([[s.cell_value(r, 1), *(s.cell_value(r, col + k) for k in range(3))] for r in rows], float)
        cycle = 100.0 * a[:, 0]
        if a.shape[0] != 101 or not np.allclose(cycle, np.arange(101)):
            sys.exit(f"{sheet} {variable}: expected 0, 1, ..., 100 % of the cycle")
        return cycle, a[:, 1], a[:, 2], a[:, 3]

    def mean(self, variable: str, task: str = TASK) -> np.ndarray:
        return self.band("Joint Rotations", variable, task=task)[2]

    def parameter(self, name: str, group: str = GROUP, task: str = TASK) -> tuple[float, float]:
        """(mean, SD) of the Parameters sheet's ``name`` for ``group``'s ``task``."""
        s = self.book.sheet_by_name("Parameters")
        first = [s.cell_value(0, c) for c in range(s.ncols)].index(group)
        mean_col = first + [s.cell_value(2, c) for c in range(first, s.ncols)].index("Mean")
        block = None
        for r in range(3, s.nrows):
            block = s.cell_value(r, 0) or block
            if block == name and s.cell_value(r, 1) == task:
                return float(s.cell_value(r, mean_col)), float(s.cell_value(r, mean_col + 1))
        sys.exit(f"Parameters: no {name!r} for {task}")

    def events(self, group: str = GROUP, task: str = TASK) -> dict[str, tuple[float, float]]:
        s = self.book.sheet_by_name("Cycle Events")
        groups = [s.cell_value(0, c) for c in range(s.ncols)]
        tasks = [s.cell_value(1, c) for c in range(s.ncols)]
        first = groups.index(group)
        (col,) = [c for c in range(first, s.ncols) if tasks[c] == task]
        return {s.cell_value(r, 0): (s.cell_value(r, col), s.cell_value(r, col + 1)) for r in range(3, s.nrows)}


def ankle_shift(book: Book, task: str) -> float:
    """Degrees to add to the spreadsheet's ankle angle so that it reads the shank's forward tilt
    while the foot lies flat (a standing-zeroed dorsiflexion)."""
    lo, hi = FOOT_FLAT[task]
    window = slice(lo, hi + 1)
    foot = book.mean("Foot Flex/Extension", task)[window]
    if np.ptp(foot) > 3.0:
        sys.exit(f"{task}: the foot segment turns {np.ptp(foot):.1f} deg over {lo}-{hi} %: not flat")
    shank = book.mean("Shank  Flex/Extension", task)[window]
    ankle = book.mean("Ankle Dorsi/Plantarflexion", task)[window]
    return float(np.mean(-shank - ankle))


def sagittal_power_check(book: Book, task: str = "Natural") -> list[str]:
    """Exit unless each joint's mean power curve of ``task`` is, to a correlation of 0.99, its mean
    sagittal moment times its mean sagittal velocity (the means' product, not the product's mean);
    the notes saying so."""
    cadence = book.parameter("Cadence [steps / min]", task=task)[0]
    cycle_s = 2 * 60.0 / cadence
    notes = []
    for joint, (angle, moment) in SAGITTAL.items():
        velocity = np.gradient(np.radians(book.mean(angle, task)), cycle_s / 100.0)
        product = -book.band("Joint Moments", moment, task=task)[2] * velocity
        power = book.band("Joint Power", joint, task=task)[2]
        r = float(np.corrcoef(power, product)[0, 1])
        if r < 0.99:
            sys.exit(f"{task}: the {joint} power is not the sagittal moment times velocity (r = {r:.3f})")
        notes.append(f"{joint.lower()}_power: the spreadsheet's {joint} power; on level walking it is the mean "
                     f"sagittal moment times the mean sagittal velocity (r = {r:.4f}, cycle {cycle_s:.2f} s)")
    return notes


def derive(book: Book, step: int) -> tuple[list[str], np.ndarray, list[str]]:
    notes = []
    shift = ankle_shift(book, TASK)
    walking = ankle_shift(book, "Natural")
    if abs(shift - walking) > 1.5:
        sys.exit(f"the ankle's shift differs between stair ascent ({shift:.2f}) and level walking ({walking:.2f})")
    notes.append(f"ankle_dorsiflexion: the spreadsheet's ankle angle + {shift:.2f} deg (level walking gives "
                 f"{walking:.2f}), so that it reads -(shank segment angle) with the foot flat, 20-40 % of the cycle")
    hip, thigh, tilt = (book.mean(v) for v in ("Hip Flex/Extension", "Thigh Flex/Extension",
                                                "Pelvic Ant/Posterior Tilt"))
    if np.sqrt(np.mean((hip - (thigh - tilt)) ** 2)) > 1.0:  # means of means: not exact
        sys.exit("hip = thigh - pelvic tilt does not hold: the tilt's sign is not what this script assumes")
    push_off = book.band("Joint Moments", "Ankle Dorsi/Plantarflexion", task="Natural")[2]
    if not push_off[40:60].max() > 1.0:
        sys.exit("level walking's ankle moment has no positive push-off peak: its sign is not plantarflexor +")
    notes.append("pelvis_tilt: the spreadsheet's tilt negated (hip = thigh - tilt there); its zero is the "
                 "protocol's pelvis frame, not aligned to predyn's")
    # level walking read as the signs the table claims: the stance hip adducts in loading response
    # under an abductor moment, and the pelvis's ipsilateral side is forward at the strike
    adduction = book.mean("Hip Ad/Abduction", "Natural")
    abductor = book.band("Joint Moments", "Hip Ab/Adduction", task="Natural")[2]
    rotation = book.mean("Pelvic Int/External Rotation", "Natural")
    if not (adduction[5:25].max() > 3.0 and abductor[10:50].min() > 0.3 and rotation[0] > 2.0):
        sys.exit("level walking's hip adduction, abductor moment or pelvis rotation at the strike is not "
                 "positive: their signs are not what this script assumes")
    notes.append("pelvis_rotation: the spreadsheet's internal rotation (the ipsilateral side forward, + at level "
                 "walking's strike) negated: predyn's pelvis_rz, + turning the pelvis to the left (right side forward)")
    notes += sagittal_power_check(book)
    header, columns = ["cycle_pct"], []
    for quantity, (sheet, variable, sign) in TAKE.items():
        cycle, lower, mean, upper = book.band(sheet, variable)
        if np.max(np.abs((upper - mean) - (mean - lower))) > 1e-4:
            sys.exit(f"{variable}: the band is not symmetric about the mean: not mean ± SD")
        sd = (upper - lower) / 2.0
        if quantity == "ankle_dorsiflexion":
            mean = mean + shift
        if not columns:
            columns.append(cycle)
        columns += [sign * mean, sd]
        header += [f"{quantity}_mean", f"{quantity}_sd"]
    table = np.column_stack(columns)[::step]
    if table[-1, 0] != 100.0:
        sys.exit(f"--step {step} does not end at 100 %")
    return header, table, notes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("xls", type=Path, help="Bovi et al. (2011)'s supplementary mmc3.xls")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent.parent / "predyn/data/people/stair_ascent_curves.csv")
    parser.add_argument("--step", type=int, default=2, help="keep every STEP %% of the cycle (default 2)")
    args = parser.parse_args(argv)
    book = Book(args.xls)
    header, table, notes = derive(book, args.step)
    ev = book.events()
    off, off_sd = ev["Ipsilateral Foot Off [% cycle]"]
    step_share = book.parameter("Step length [% stride length]")
    knee = table[:, header.index("knee_flexion_mean")]
    lines = [
        "# Healthy adults stepping up (a step-up): mean and SD over the gait cycle (ipsilateral foot strike = 0 %),",
        "# derived by scripts/people_curves.py from the electronic addendum (mmc3.xls, group Adult, 20 subjects",
        "# aged 22-72, task Ascending) of Bovi G, Rabuffetti M, Mazzoleni P, Ferrarin M (2011) Gait Posture",
        "# 33(1):6-13, doi:10.1016/j.gaitpost.2010.08.009. Angles deg (flexion, dorsiflexion, adduction, ipsilateral",
        "# pelvis up, pelvis forward, pelvis turned to the left +), moments N·m/kg (hip, knee extensor, hip abductor",
        "# and ankle plantarflexor +), sagittal joint powers W/kg (generation +).",
        f"# Every {args.step} % of the cycle; SD = half the spreadsheet's mean ± SD band. Ipsilateral foot off at "
        f"{off:.1f} ± {off_sd:.1f} % (its Cycle Events sheet).",
        f"# The task is a step-up, not step-over-step climbing: one step is {step_share[0]:.1f} ± {step_share[1]:.1f} % of "
        f"the stride (Parameters sheet) and the cycle does not close (knee {knee[0]:.0f} deg at 0 %, {knee[-1]:.0f} deg "
        "at 100 %): the stance (0 % to foot off) is the reference for stair stance, the swing is not.",
        *(f"# {n}" for n in notes),
        ",".join(header),
        *(",".join(f"{v:.6g}" for v in row) for row in table),
    ]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}: {table.shape[0]} cycle points, {len(TAKE)} quantities")
    return 0


if __name__ == "__main__":
    sys.exit(main())
