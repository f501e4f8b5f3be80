"""The inverse-dynamics tool: motion, velocities, accelerations (and contacts, loads) → torques."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import casadi as ca
import numpy as np

from predyn.dynamics.kinematics import link_poses
from predyn.dynamics.lagrange import ExternalLoad, inverse_dynamics
from predyn.errors import InputError
from predyn.model.passive import has_passive, passive_torques
from predyn.model.schema import Model
from predyn.results.balance import BALANCE_FILE, COLUMNS as BALANCE_COLUMNS, balance_table
from predyn.results.power import POWER_FILE, contact_wrenches, joint_powers, load_wrenches, power_dofs
from predyn.tables import (CONTACT_COLUMNS, LOAD_COLUMNS, read_contacts, read_dof_table, read_loads, table_text,
                           write_atomic)
from predyn.urdf import link_names

TIME_TOLERANCE = 1e-9  # s
PASSIVE_FILE = "passive_torques.csv"  # DESIGN §5: the passive joint moments, when the model has them


def _wrench_rows(directory: Path) -> list[tuple[Path, int, dict]]:
    """(file, line index, row) of every wrench the run directory's tables put on the body:
    ``contacts.csv`` (the ground's, a free moment about Z) and ``loads.csv`` (any other)."""
    out = []
    for name, reader in (("contacts.csv", read_contacts), ("loads.csv", read_loads)):
        path = directory / name
        if path.exists():
            out += [(path, k, {"mx": 0.0, "my": 0.0, **row}) for k, row in enumerate(reader(path))]
    return out


def _load_slots(model: Model, rows: list[tuple[Path, int, dict]], times: np.ndarray) -> tuple[list[str], np.ndarray]:
    """The links the rows load, one slot per (link, row of that link at a time), and per sample
    time and slot the world point, force and moment: (slots, (m, slots, 9)) with columns px,
    py, pz, fx, fy, fz, mx, my, mz; unloaded slots are 0."""
    by_urdf_name = dict(zip(link_names(model), model.dof_names))
    seen: Counter = Counter()  # rows so far per (sample, link): a second row of a link at a time takes a second slot
    slot: dict[tuple[str, int], int] = {}
    placed: list[tuple[int, int, list[float]]] = []  # (sample, slot, values)
    for path, k, row in rows:
        link = by_urdf_name.get(row["link"], row["link"])
        if link not in model.dof_names:
            raise InputError(str(path), f"line {k + 2}, column 'link'",
                             f"{row['link']!r} is no link of the model (give a DOF name or a URDF link name)")
        hits = np.flatnonzero(np.abs(times - row["time"]) <= TIME_TOLERANCE)
        if hits.size == 0:
            raise InputError(str(path), f"line {k + 2}, column 'time'",
                             f"{row['time']!r} is not a sample time of motion.csv")
        i = int(hits[0])
        j = slot.setdefault((link, seen[(i, link)]), len(slot))
        seen[(i, link)] += 1
        placed.append((i, j, [row[c] for c in ("px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz")]))
    out = np.zeros((len(times), len(slot), 9))
    for i, j, values in placed:
        out[i, j] = values
    return [link for link, _ in slot], out


def _torque_function(model: Model, slots: list[str]) -> ca.Function:
    """(q, q̇, q̈ (n_dof,), loads (9, slots)) → τ (n_dof,): the same recursive Lagrangian as
    :func:`inverse_dynamics`, each slot a world point, force and moment on its link."""
    q, qd, qdd = (ca.SX.sym(name, model.n_dof) for name in ("q", "qd", "qdd"))
    loads = ca.SX.sym("loads", 9, len(slots))
    poses = link_poses(model, q)
    applied = []
    for j, link in enumerate(slots):
        pose = poses[model.index(link)]
        local = pose[:3, :3].T @ (loads[0:3, j] - pose[:3, 3])
        applied.append(ExternalLoad(link, local, loads[3:6, j], loads[6:9, j]))
    tau = inverse_dynamics(model, q, qd, qdd, applied)
    return ca.Function("joint_torques", [q, qd, qdd, loads], [tau], {"cse": True})


def _states(model: Model, directory: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """time (m,) and [q, q̇, q̈] (m, n_dof) of ``motion.csv``, ``velocities.csv`` and
    ``accelerations.csv``, their sample times checked to agree."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(str(directory), "", "is not a directory")
    names = model.dof_names
    t, q = read_dof_table(directory / "motion.csv", names)
    series = [q]
    for name in ("velocities.csv", "accelerations.csv"):
        t_k, v = read_dof_table(directory / name, names)
        if t_k.shape != t.shape or np.max(np.abs(t_k - t)) > TIME_TOLERANCE:
            raise InputError(str(directory / name), "column 'time'", "sample times differ from motion.csv")
        series.append(v)
    return t, series


def _torques(model: Model, rows: list[tuple[Path, int, dict]], t: np.ndarray, series: list[np.ndarray]) -> np.ndarray:
    """Generalized forces (m, n_dof) of the states, with the wrench ``rows`` of a directory's
    contacts and loads (:func:`_wrench_rows`)."""
    slots, loads = _load_slots(model, rows, t)
    fn = _torque_function(model, slots).map(len(t))
    # mapped over the samples: each input's columns one sample after the other
    stacked = loads.transpose(2, 0, 1).reshape(9, -1)
    return np.asarray(fn(series[0].T, series[1].T, series[2].T, stacked)).T


def joint_torques(model: Model, directory: Path) -> tuple[np.ndarray, np.ndarray]:
    """time (m,) and generalized forces (m, n_dof) for the motion stored in ``directory``, with
    the ground's reactions of its ``contacts.csv`` and the other loads of its ``loads.csv``."""
    t, series = _states(model, directory)
    return t, _torques(model, _wrench_rows(Path(directory)), t, series)


def _balance(model: Model, rows: list[tuple[Path, int, dict]], t: np.ndarray, series: list[np.ndarray]) -> np.ndarray:
    """``balance.csv``'s rows (:func:`~predyn.results.balance.balance_table`) of the states with the
    wrench ``rows`` of the directory's contacts and loads."""
    ground = contact_wrenches([[r[c] for c in CONTACT_COLUMNS] for path, _, r in rows if path.name == "contacts.csv"])
    loads = load_wrenches([[r[c] for c in LOAD_COLUMNS] for path, _, r in rows if path.name == "loads.csv"])
    return balance_table(model, t, series[0], series[1], ground, loads)


def write_dynamics(model: Model, directory: Path) -> list[Path]:
    """Compute, from the motion stored in ``directory`` with its contacts and loads, and write
    (everything computed before anything is written) the tables of its dynamics; the paths written.
    ``torques.csv``: with passive joint moments in the model the active (muscles') part, and
    ``passive_torques.csv`` the passive one, their sum what the joints transmit (otherwise a
    ``passive_torques.csv`` left from an earlier model is removed); ``powers.csv``: each joint's
    net moment times its velocity (:mod:`predyn.results.power`); ``balance.csv``: the body's
    balance (:mod:`predyn.results.balance`)."""
    directory = Path(directory)
    t, series = _states(model, directory)
    rows = _wrench_rows(directory)
    net = _torques(model, rows, t, series)
    passive = passive_torques(model, series[0], series[1]) if has_passive(model) else None
    names = ["time", *model.dof_names]
    passive_file = directory / PASSIVE_FILE
    tables = {} if passive is None else {passive_file: table_text(names, np.column_stack([t, passive]))}
    tables[directory / "torques.csv"] = table_text(names, np.column_stack([t, net if passive is None else net - passive]))
    tables[directory / POWER_FILE] = table_text(["time", *(model.dofs[i].name for i in power_dofs(model))],
                                                np.column_stack([t, joint_powers(model, series[1], net)]))
    tables[directory / BALANCE_FILE] = table_text(BALANCE_COLUMNS, _balance(model, rows, t, series))
    if passive is None:
        passive_file.unlink(missing_ok=True)
    for path, text in tables.items():
        write_atomic(path, text)
    return list(tables)
