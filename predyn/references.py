"""Published healthy-adult stair-ascent data predyn ships, and their readers: the values at
the strike and the stance or cycle extremes (``predyn/data/people/stair_ascent_peaks.csv``)
and mean ± SD curves over the leg's cycle (``stair_ascent_curves.csv``; docs/people.md).
Quantities, signs and units are those of :mod:`predyn.results.people`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from predyn.errors import InputError

PEAKS_FILE = Path(__file__).resolve().parent / "data" / "people" / "stair_ascent_peaks.csv"
# the shipped curves tables (``predyn people --curves NAME``; their README.md): healthy adults stepping up,
# mean ± SD over the cycle (Bovi et al. 2011's electronic addendum, derived by scripts/people_curves.py), and
# climbing step over step at 30°, means (Riener et al. 2002's figures, scripts/people_curves_riener.py)
CURVES_FILE = PEAKS_FILE.with_name("stair_ascent_curves.csv")
RIENER_FILE = PEAKS_FILE.with_name("stair_ascent_riener.csv")
SHIPPED_CURVES = {"bovi": CURVES_FILE, "riener": RIENER_FILE}
# quantity: (DOF, "angle", "moment" or "power", title)
QUANTITIES = {
    "hip_flexion": ("hip_flexion_l", "angle", "hip flexion"),
    "knee_flexion": ("knee_flexion_l", "angle", "knee flexion"),
    "ankle_dorsiflexion": ("ankle_dorsiflexion_l", "angle", "ankle dorsiflexion"),
    "hip_extensor_moment": ("hip_flexion_l", "moment", "hip extensor moment"),
    "knee_extensor_moment": ("knee_flexion_l", "moment", "knee extensor moment"),
    "ankle_plantarflexor_moment": ("ankle_dorsiflexion_l", "moment", "ankle plantarflexor moment"),
    "hip_adduction": ("hip_adduction_l", "angle", "hip adduction"),
    "hip_abductor_moment": ("hip_adduction_l", "moment", "hip abductor moment"),
    "pelvis_roll": ("pelvis_rx", "angle", "pelvis roll"),
    "pelvis_tilt": ("pelvis_ry", "angle", "pelvis tilt"),
    "pelvis_rotation": ("pelvis_rz", "angle", "pelvis rotation"),
    "hip_power": ("hip_flexion_l", "power", "hip power (sagittal)"),
    "knee_power": ("knee_flexion_l", "power", "knee power"),
    "ankle_power": ("ankle_dorsiflexion_l", "power", "ankle power (sagittal)"),
}
UNITS = {"angle": "deg", "moment": "N·m/kg", "power": "W/kg"}
MEASURES = ("at_strike", "max_stance", "min_stance", "max", "min")


def unit(quantity: str) -> str:
    return UNITS[QUANTITIES[quantity][1]]


@dataclass(frozen=True)
class Peak:
    """One published value: ``measure`` (one of :data:`MEASURES`) of ``quantity``, in its unit."""

    quantity: str
    measure: str
    mean: float
    sd: float  # nan where the source gives none
    n: int | None
    source: str


@dataclass(frozen=True)
class Curves:
    """A reference over the cycle: ``cycle`` (k,) % from 0 to 100, and per quantity its mean
    and SD (k,) in the quantity's unit (the SD NaN where the source gives none)."""

    path: Path
    cycle: np.ndarray
    mean: dict[str, np.ndarray]
    sd: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        """A short name for legends: the shipped table's (:data:`SHIPPED_CURVES`), else the file's stem."""
        return next((name for name, path in SHIPPED_CURVES.items() if path == self.path.resolve()), self.path.stem)


def _number(path: Path, where: str, text: str, empty_ok: bool = False) -> float:
    """``text`` as a finite number (NaN where ``empty_ok`` and empty), else InputError naming ``where``."""
    if empty_ok and not text.strip():
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise InputError(str(path), where, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(str(path), where, f"{text!r} is not finite")
    return value


def _csv_rows(path: Path) -> list[list[str]]:
    """The non-comment rows of a CSV file (``#`` lines skipped), at least a header and one row."""
    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    except OSError as exc:
        raise InputError(str(path), "", f"cannot be read ({exc.strerror or exc})") from None
    if len(rows) < 2:
        raise InputError(str(path), "", "expected a header line and data rows")
    return rows


def read_peaks(path: Path = PEAKS_FILE) -> list[Peak]:
    """The published values of ``path`` (columns quantity, measure, mean, sd, n, unit, source)."""
    header, *rows = _csv_rows(path)
    want = ["quantity", "measure", "mean", "sd", "n", "unit", "source"]
    if [h.strip() for h in header] != want:
        raise InputError(str(path), "header", f"expected {','.join(want)}")
    peaks = []
    for k, row in enumerate(rows, start=2):
        where = f"data row {k - 1}"
        if len(row) != len(want):
            raise InputError(str(path), where, f"has {len(row)} fields, expected {len(want)}")
        quantity, measure, mean, sd, n, row_unit, source = (c.strip() for c in row)
        if quantity not in QUANTITIES:
            raise InputError(str(path), where, f"unknown quantity {quantity!r}; one of {', '.join(QUANTITIES)}")
        if measure not in MEASURES:
            raise InputError(str(path), where, f"unknown measure {measure!r}; one of {', '.join(MEASURES)}")
        if row_unit != unit(quantity):
            raise InputError(str(path), where, f"unit {row_unit!r}; {quantity} is in {unit(quantity)}")
        sd_value = _number(path, f"{where} sd", sd, empty_ok=True)
        if sd_value < 0:
            raise InputError(str(path), f"{where} sd", "a standard deviation cannot be negative")
        peaks.append(Peak(quantity, measure, _number(path, f"{where} mean", mean), sd_value,
                          int(_number(path, f"{where} n", n)) if n else None, source))
    return peaks


def read_curves(path: Path | str) -> Curves:
    """A curves table: ``cycle_pct`` rising from 0 to 100, then for any of :data:`QUANTITIES` a
    ``QUANTITY_mean`` column and, where the source gives it, ``QUANTITY_sd`` beside it (≥ 0; a
    mean alone — a curve read off a figure — has NaN as its SD)."""
    path = Path(path)
    header, *rows = _csv_rows(path)
    header = [h.strip() for h in header]
    if header[0] != "cycle_pct":
        raise InputError(str(path), "header", "the first column must be cycle_pct (% of the cycle)")
    for k, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise InputError(str(path), f"line {k}", f"has {len(row)} fields, the header has {len(header)}")
    values = {name: np.array([_number(path, f"line {k} {name}", r[i]) for k, r in enumerate(rows, start=2)])
              for i, name in enumerate(header)}
    cycle = values.pop("cycle_pct")
    if not (np.all(np.diff(cycle) > 0) and cycle[0] == 0.0 and cycle[-1] == 100.0):
        raise InputError(str(path), "cycle_pct", "must rise strictly from 0 to 100")
    mean, sd = {}, {}
    for name in values:
        quantity, _, stat = name.rpartition("_")
        if quantity not in QUANTITIES or stat not in ("mean", "sd"):
            raise InputError(str(path), "header", f"unknown column {name!r}; expected QUANTITY_mean (and "
                             f"QUANTITY_sd), QUANTITY one of {', '.join(QUANTITIES)}")
        if stat == "sd" and f"{quantity}_mean" not in values:
            raise InputError(str(path), "header", f"{name!r} has no {quantity + '_mean'!r} beside it")
        (mean if stat == "mean" else sd)[quantity] = values[name]
        if stat == "sd" and np.any(values[name] < 0):
            raise InputError(str(path), name, "a standard deviation cannot be negative")
    if not mean:
        raise InputError(str(path), "header", "no QUANTITY_mean columns")
    sd = {quantity: sd.get(quantity, np.full(cycle.size, math.nan)) for quantity in mean}
    return Curves(path, cycle, mean, sd)
