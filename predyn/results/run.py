"""One finished run directory (DESIGN §5), read back: its summary and its tables.

Every entry point that reads a run (``compare``, ``sweep``, the views and the exports)
goes through :func:`read_run`, so a folder that is not a run, or a run missing a file,
gets the same clear message (an :class:`~predyn.errors.InputError`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from predyn.errors import InputError
from predyn.inverse import PASSIVE_FILE
from predyn.model.io import load_model
from predyn.model.schema import Model
from predyn.model.strength import capacity_share
from predyn.results.balance import BALANCE_FILE, COLUMNS as BALANCE_COLUMNS, balance_table
from predyn.results.power import contact_wrenches, load_wrenches
from predyn.tables import CONTACT_COLUMNS, LOAD_COLUMNS, read_columns, read_contacts, read_dof_table, read_loads

REQUIRED = ("summary.json", "motion.csv", "velocities.csv", "accelerations.csv", "torques.csv", "contacts.csv",
            "model.urdf")


@dataclass(frozen=True)
class Run:
    """A run directory: ``summary`` as written, tables read on first use (SI units). ``label``: the
    name its pictures and pages show (default: the folder's; a run written into a temporary folder
    before it takes its place gives the place's)."""

    path: Path
    summary: dict
    label: str = ""

    @property
    def name(self) -> str:
        return self.label or self.path.resolve().name

    @property
    def dof_names(self) -> list[str]:
        return [d["name"] for d in self.summary["dofs"]]

    @property
    def failed(self) -> bool:
        return (self.path / "FAILED").exists()

    @property
    def body_mass(self) -> float:
        """kg, without carried loads."""
        return float(self.summary["body_mass"])

    @property
    def step_time(self) -> float:
        return float(self.summary["step_time"])

    @cached_property
    def model(self) -> Model:
        """The run's body: its ``model.toml`` (runs of predyn ≥ 0.3), else the model file its
        summary names (the shipped default when it names none)."""
        own = self.path / "model.toml"
        if own.is_file():
            return load_model(own)
        named = self.summary.get("model_file", "shipped default")
        return load_model(None if named == "shipped default" else named)

    def _table(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        return read_dof_table(self.path / name, self.dof_names)

    @cached_property
    def motion(self) -> tuple[np.ndarray, np.ndarray]:
        """(time (m,) s, q (m, n_dof) m or rad), the whole stride."""
        return self._table("motion.csv")

    @cached_property
    def velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """(time (m,) s, q̇ (m, n_dof) m/s or rad/s)."""
        return self._table("velocities.csv")

    @cached_property
    def torques(self) -> tuple[np.ndarray, np.ndarray]:
        """(time (m,) s, τ (m, n_dof) N·m or N): the active (actuated) torques."""
        return self._table("torques.csv")

    @cached_property
    def passive_torques(self) -> tuple[np.ndarray, np.ndarray]:
        """(time (m,) s, τ_passive (m, n_dof) N·m): the passive joint moments, 0 in a run whose
        model has none (no ``passive_torques.csv``)."""
        if (self.path / PASSIVE_FILE).is_file():
            return self._table(PASSIVE_FILE)
        time, tau = self.torques
        return time, np.zeros_like(tau)

    @cached_property
    def joint_moments(self) -> tuple[np.ndarray, np.ndarray]:
        """(time (m,) s, τ + τ_passive (m, n_dof) N·m): what each joint transmits, the net joint
        moment that gait laboratories publish."""
        time, tau = self.torques
        return time, tau + self.passive_torques[1]

    @cached_property
    def capacity(self) -> tuple[np.ndarray, np.ndarray]:
        """(time (m,) s, shares (m, n_dof)): each DOF's active torque over its strength in that
        torque's direction (:func:`~predyn.model.strength.capacity_share`), 0 for a DOF without one."""
        time, tau = self.torques
        return time, np.nan_to_num(capacity_share(self.model, self.motion[1], self.velocities[1], tau), nan=0.0)

    @cached_property
    def contacts(self) -> np.ndarray:
        """Ground reaction rows (k, 10) in :data:`~predyn.tables.CONTACT_COLUMNS` order, ``foot`` and
        ``link`` as strings."""
        rows = read_contacts(self.path / "contacts.csv")
        return np.array([[r[c] for c in CONTACT_COLUMNS] for r in rows], dtype=object)

    @cached_property
    def loads(self) -> list[list]:
        """``loads.csv``'s rows in :data:`~predyn.tables.LOAD_COLUMNS` order ([] without one)."""
        path = self.path / "loads.csv"
        return [[r[c] for c in LOAD_COLUMNS] for r in read_loads(path)] if path.is_file() else []

    @cached_property
    def balance(self) -> np.ndarray:
        """``balance.csv``'s rows (:func:`~predyn.results.balance.balance_table`); for a run older than
        the file, computed from the motion, the velocities, the contacts and the loads."""
        path = self.path / BALANCE_FILE
        if path.is_file():
            return read_columns(path, BALANCE_COLUMNS)
        time, q = self.motion
        return balance_table(self.model, time, q, self.velocities[1], contact_wrenches(self.contacts),
                             load_wrenches(self.loads))

    def column(self, table: tuple[np.ndarray, np.ndarray], dof: str) -> np.ndarray:
        """One DOF's column of ``self.motion``, ``self.torques`` or another of its tables."""
        return table[1][:, self.dof_names.index(dof)]


def read_summary(path: Path | str) -> dict:
    """``summary.json`` of the run directory at ``path``; InputError when there is none (not a
    run) or it is not JSON. The tables are not looked at: a failed run may lack them."""
    path = Path(path)
    if not path.is_dir():
        raise InputError(str(path), "", "no such run directory (a folder written by `predyn solve --out`)")
    file = path / "summary.json"
    if not file.is_file():
        raise InputError(str(path), "", "is not a predyn run directory (no summary.json)")
    try:
        return json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(str(file), "", f"cannot be read as JSON ({exc})") from None


def read_run(path: Path | str, label: str = "") -> Run:
    """The run directory at ``path`` (shown as ``label``, default its folder's name); InputError when
    it is not one or misses a file."""
    path = Path(path)
    summary = read_summary(path)
    missing = [name for name in REQUIRED if not (path / name).is_file()]
    if missing:
        raise InputError(str(path), "", f"is an incomplete run directory: missing {', '.join(missing)}")
    for key in ("dofs", "body_mass", "step_time", "status"):
        if key not in summary:
            raise InputError(str(path / "summary.json"), key, "missing: not a summary.json written by predyn solve")
    return Run(path, summary, label)
