"""OpenSim's Storage files: joint coordinates (``.mot``) and generalized forces (``.sto``).

The layout OpenSim's readers expect: a name line, ``version=1``, ``nRows``, ``nColumns``
(time included), ``inDegrees``, ``endheader``, then a tab-separated table whose first column
is ``time`` (s). Columns keep predyn's DOF names and signs (not those of an OpenSim model
such as gait2392, whose knee angle is negative in flexion). Generalized forces are named as
OpenSim's inverse dynamics names them: ``<coordinate>_moment`` (N·m) for a rotation,
``<coordinate>_force`` (N) for a translation.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from predyn.results.run import Run


def storage_text(name: str, labels: Sequence[str], time: np.ndarray, values: np.ndarray, in_degrees: bool) -> str:
    """The text of a Storage file: ``time`` (m,) s and ``values`` (m, len(labels))."""
    header = [name, "version=1", f"nRows={len(time)}", f"nColumns={len(labels) + 1}",
              f"inDegrees={'yes' if in_degrees else 'no'}", "endheader", "\t".join(["time", *labels])]
    rows = ["\t".join(repr(float(v)) for v in row) for row in np.column_stack([time, values])]
    return "\n".join(header + rows) + "\n"


def _revolute(run: Run) -> np.ndarray:
    """(n_dof,) True for each rotational DOF, in the run's column order (kinds from its model)."""
    kinds = {d.name: d.kind for d in run.model.dofs}
    return np.array([kinds[name] == "revolute" for name in run.dof_names])


def coordinates_mot(run: Run) -> str:
    """``coordinates.mot``: every DOF of ``motion.csv``, rotations in degrees, translations in m."""
    time, q = run.motion
    values = np.where(_revolute(run), np.degrees(q), q)
    return storage_text("coordinates", run.dof_names, time, values, in_degrees=True)


def torques_sto(run: Run) -> str:
    """``torques.sto``: the net generalized forces, ``torques.csv`` plus ``passive_torques.csv``
    where the run has one — what each joint transmits, as OpenSim's inverse dynamics of the
    motion and its external loads gives them — as ``<dof>_moment`` (N·m) and ``<dof>_force`` (N) columns."""
    time, tau = run.joint_moments
    labels = [f"{n}_moment" if rev else f"{n}_force" for n, rev in zip(run.dof_names, _revolute(run))]
    return storage_text("generalized_forces", labels, time, tau, in_degrees=False)
