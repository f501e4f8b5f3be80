"""Re-derive ``predyn/data/people/stair_ascent_riener.csv``: Riener et al. (2002)'s mean stair-ascent curves.

Source: Riener R, Rabuffetti M, Frigo C (2002) Stair ascent and descent at different inclinations.
*Gait Posture* 15(1):32-44, doi:10.1016/s0966-6362(01)00162-x — ten healthy subjects climbing a
staircase step over step at three inclinations; its figures draw the mean curves over the gait
cycle (no SD) of the hip, knee and ankle angles and moments. The curves of its **normal
inclination (30 deg)** were read off those figures by a third party, in the public GitHub repository
RossCortino/Stair-PV (commit af3da19): ``Data/dataset_Riener.mat`` (``riener.stairAscent.knee`` and
``.ankle``: ``position`` deg and ``torque`` N·m/kg, 1000 samples over the cycle) and the hip's
digitized points themselves, ``Reiner Dataset/hipKinematicsAscent.mat`` and ``hipKineticsAscent.mat``
(% of the cycle, value).

Run (not in CI: it needs that repository and ``scipy``)::

    .tools/bin/uv run --no-project --with scipy --with numpy python scripts/people_curves_riener.py STAIR_PV_DIR \
        [--out predyn/data/people/stair_ascent_riener.csv] [--step 2]

What it takes and does (docs/people.md, "Sources", says the same):

* which curves they are: the repository keeps screenshots of two of the paper's figures (``Reiner
  Dataset/Ankle Angle.PNG``, ``ankle_moment.PNG``); the digitized ankle angle's extremes and the ankle
  moment's peak are checked to be those of the figures' thick "norm" ascent lines (the angle's
  largest 12.5 deg near 15 %, its least -21 deg near 66 %; the moment's peak 1.28 N·m/kg at 54 %);
* the knee and ankle from ``dataset_Riener.mat`` as sampled there (0 to 100 % of the cycle); the
  **hip from its digitized points**, interpolated at their own % of the cycle (periodically, across
  100 % = 0 %): the file's hip was resampled by the points' index instead, which moves it by up to
  9 deg (printed);
* signs as predyn's people tables have them, checked: flexion and dorsiflexion +, hip and knee
  extensor and ankle plantarflexor moments + (the knee's stance peak positive at 10-30 %, the
  ankle's push-off peak positive at 45-60 %, the ankle's least angle negative at 60-75 %);
* every ``--step`` % of the cycle; means only (``QUANTITY_mean`` columns, no ``_sd``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

DATASET = Path("Data") / "dataset_Riener.mat"
HIP_POINTS = {"hip_flexion": Path("Reiner Dataset") / "hipKinematicsAscent.mat",
              "hip_extensor_moment": Path("Reiner Dataset") / "hipKineticsAscent.mat"}
SAMPLED = {"knee_flexion": ("knee", "position"), "ankle_dorsiflexion": ("ankle", "position"),
           "knee_extensor_moment": ("knee", "torque"), "ankle_plantarflexor_moment": ("ankle", "torque")}
ORDER = ("hip_flexion", "knee_flexion", "ankle_dorsiflexion", "hip_extensor_moment", "knee_extensor_moment",
         "ankle_plantarflexor_moment")
# (quantity, its extreme, cycle % window, the figure's value, tolerance): what identifies the curves
FIGURE_CHECKS = (("ankle_dorsiflexion", "max", (5, 25), 12.5, 1.0), ("ankle_dorsiflexion", "min", (60, 72), -21.0, 1.0),
                 ("ankle_plantarflexor_moment", "max", (48, 60), 1.28, 0.05))


def _load(path: Path):
    from scipy.io import loadmat

    return loadmat(path, squeeze_me=True, struct_as_record=False)


def read_curves(root: Path, grid: np.ndarray) -> dict[str, np.ndarray]:
    """{quantity: (k,) mean at ``grid`` % of the cycle} from a checkout of RossCortino/Stair-PV."""
    ascent = _load(root / DATASET)["riener"].stairAscent
    out = {}
    for quantity, (joint, field) in SAMPLED.items():
        values = np.asarray(getattr(getattr(ascent, joint), field), dtype=float)
        out[quantity] = np.interp(grid, np.linspace(0.0, 100.0, values.size), values)
    for quantity, file in HIP_POINTS.items():
        (points,) = [v for k, v in _load(root / file).items() if not k.startswith("__")]
        cycle, values = np.asarray(points, dtype=float).T
        if not (np.all(np.diff(cycle) > 0) and cycle[0] >= 0.0 and cycle[-1] <= 100.0):
            sys.exit(f"{file}: its points' % of the cycle do not rise within 0-100")
        out[quantity] = np.interp(grid, cycle, values, period=100.0)
        field = "position" if quantity == "hip_flexion" else "torque"
        resampled = np.asarray(getattr(ascent.hip, field), dtype=float)
        by_index = np.interp(grid, np.linspace(0.0, 100.0, resampled.size), resampled)
        print(f"{quantity}: the dataset's own hip curve differs from its digitized points by up to "
              f"{np.max(np.abs(by_index - out[quantity])):.2f}", file=sys.stderr)
    return out


def check(curves: dict[str, np.ndarray], grid: np.ndarray) -> None:
    """Refuse curves whose signs or identity are not what the module docstring says."""
    def extreme(quantity: str, kind: str, lo: float, hi: float) -> tuple[float, float]:
        window = (grid >= lo) & (grid <= hi)
        values = curves[quantity][window]
        k = int(np.argmax(values) if kind == "max" else np.argmin(values))
        return float(values[k]), float(grid[window][k])

    for quantity, kind, window, sign in (("knee_extensor_moment", "max", (10, 30), 1),
                                         ("ankle_plantarflexor_moment", "max", (45, 60), 1),
                                         ("ankle_dorsiflexion", "min", (60, 75), -1)):
        value, where = extreme(quantity, kind, 0, 100)  # over the whole cycle
        if not (window[0] <= where <= window[1] and np.sign(value) == sign):
            sys.exit(f"{quantity}: its {kind} {value:.3g} at {where:.0f} % is not where its sign convention puts it")
    for quantity, kind, window, figure, tol in FIGURE_CHECKS:
        value, where = extreme(quantity, kind, *window)
        if abs(value - figure) > tol:
            sys.exit(f"{quantity}: its {kind} {value:.3g} at {where:.0f} % is not the figure's norm line ({figure})")
        print(f"{quantity} {kind}: {value:.3g} at {where:.0f} % (the figure's norm line: {figure})", file=sys.stderr)


def table_text(curves: dict[str, np.ndarray], grid: np.ndarray) -> str:
    head = [
        "# Healthy adults climbing stairs step over step at 30 deg (Riener et al.'s normal inclination): mean curves over",
        "# the gait cycle (ipsilateral foot strike = 0 %), read off the figures of Riener R, Rabuffetti M, Frigo C (2002)",
        "# Gait Posture 15(1):32-44, doi:10.1016/s0966-6362(01)00162-x (ten subjects; means only, the figures show no SD).",
        "# Digitized by a third party (GitHub RossCortino/Stair-PV, commit af3da19: Data/dataset_Riener.mat, the hip from",
        "# its digitized points in 'Reiner Dataset'); derived by scripts/people_curves_riener.py, every 2 % of the cycle.",
        "# Angles deg (flexion, dorsiflexion +), moments N·m/kg (hip, knee extensor and ankle plantarflexor +).",
    ]
    lines = [",".join(["cycle_pct", *(f"{q}_mean" for q in ORDER)])]
    for k, pct in enumerate(grid):
        lines.append(",".join([f"{pct:g}", *(f"{curves[q][k]:.4f}" for q in ORDER)]))
    return "\n".join(head + lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stair_pv", type=Path, help="a checkout of github.com/RossCortino/Stair-PV")
    ap.add_argument("--out", type=Path, default=Path("predyn/data/people/stair_ascent_riener.csv"))
    ap.add_argument("--step", type=float, default=2.0, help="% of the cycle between rows")
    args = ap.parse_args()
    grid = np.linspace(0.0, 100.0, int(round(100.0 / args.step)) + 1)
    curves = read_curves(args.stair_pv, grid)
    check(curves, grid)
    args.out.write_text(table_text(curves, grid))
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
