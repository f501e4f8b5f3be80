"""The inverse-dynamics tool: motion, velocities, accelerations (and contacts) → torques."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from predyn.dynamics.kinematics import link_poses
from predyn.dynamics.lagrange import ExternalLoad, inverse_dynamics
from predyn.errors import InputError
from predyn.model.schema import Model
from predyn.tables import read_contacts, read_dof_table, table_text, write_atomic
from predyn.urdf import link_names

TIME_TOLERANCE = 1e-9  # s


def _contact_loads(model: Model, path: Path, times: np.ndarray, q: np.ndarray) -> list[list[ExternalLoad]]:
    """Per sample time, the ground reactions of ``contacts.csv`` as loads on their links."""
    by_urdf_name = dict(zip(link_names(model), model.dof_names))
    loads: list[list[ExternalLoad]] = [[] for _ in times]
    for k, row in enumerate(read_contacts(path)):
        link = by_urdf_name.get(row["link"], row["link"])
        if link not in model.dof_names:
            raise InputError(str(path), f"line {k + 2}, column 'link'",
                             f"{row['link']!r} is no link of the model (give a DOF name or a URDF link name)")
        hits = np.flatnonzero(np.abs(times - row["time"]) <= TIME_TOLERANCE)
        if hits.size == 0:
            raise InputError(str(path), f"line {k + 2}, column 'time'",
                             f"{row['time']!r} is not a sample time of motion.csv")
        i = int(hits[0])
        pose = link_poses(model, q[i])[model.index(link)]
        world = np.array([row["px"], row["py"], row["pz"]])
        local = pose[:3, :3].T @ (world - pose[:3, 3])
        loads[i].append(ExternalLoad(link, local, np.array([row["fx"], row["fy"], row["fz"]]),
                                     np.array([0.0, 0.0, row["mz"]])))
    return loads


def joint_torques(model: Model, directory: Path) -> tuple[np.ndarray, np.ndarray]:
    """time (m,) and generalized forces (m, n_dof) for the motion stored in ``directory``."""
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
    contacts = directory / "contacts.csv"
    loads = _contact_loads(model, contacts, t, q) if contacts.exists() else [[] for _ in t]
    tau = np.array([inverse_dynamics(model, q[i], series[1][i], series[2][i], loads[i]) for i in range(len(t))])
    return t, tau


def write_torques(model: Model, directory: Path) -> Path:
    """Compute and write ``directory/torques.csv`` (all inputs are read before writing)."""
    t, tau = joint_torques(model, directory)
    out = Path(directory) / "torques.csv"
    write_atomic(out, table_text(["time", *model.dof_names], np.column_stack([t, tau])))
    return out
