"""predyn export: coordinates.mot and torques.sto read back by OpenSim's own reader (in a
subprocess: opensim and casadi cannot share one), motion.bvh by the `bvh` package, its
poses recomputed here from its offsets and channels and compared with predyn's kinematics."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bvh import Bvh

from predyn.cli import main
from predyn.dynamics.kinematics import link_poses
from predyn.errors import InputError
from predyn.exports.bvh import TO_BVH, skeleton
from predyn.model.io import model_to_toml
from predyn.tables import CONTACT_COLUMNS, table_text, write_atomic
from predyn.urdf import to_urdf

EXPORTS = ("coordinates.mot", "torques.sto", "motion.bvh")


def fake_run(path: Path, model, rng, samples: int = 21) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A small run directory (DESIGN §5 files) of a smooth made-up motion, with passive moments;
    (time, q, τ + τ_passive: the net joint moments)."""
    path.mkdir(parents=True)
    time = np.linspace(0.0, 0.2, samples)
    lo = np.array([max(d.lower, -1.2) for d in model.dofs])
    hi = np.array([min(d.upper, 1.2) for d in model.dofs])
    phase = rng.uniform(0, 2 * np.pi, model.n_dof)
    q = (lo + hi) / 2 + (hi - lo) / 2 * 0.9 * np.sin(2 * np.pi * time[:, None] / 0.2 + phase)
    q[:, :3] = np.column_stack([0.3 + 1.2 * time, 0.02 * np.sin(10 * time), 0.9 + 0.05 * time])
    tau = rng.uniform(-200, 200, q.shape)
    passive = rng.uniform(-20, 20, q.shape)
    names = ["time", *model.dof_names]
    for name, values in (("motion.csv", q), ("velocities.csv", 0 * q), ("accelerations.csv", 0 * q),
                         ("torques.csv", tau), ("passive_torques.csv", passive)):
        write_atomic(path / name, table_text(names, np.column_stack([time, values])))
    write_atomic(path / "contacts.csv", table_text(CONTACT_COLUMNS, []))
    write_atomic(path / "model.urdf", to_urdf(model))
    write_atomic(path / "model.toml", model_to_toml(model))
    summary = {"status": "optimal", "dofs": [{"name": d.name, "type": d.kind} for d in model.dofs],
               "body_mass": model.total_mass, "step_time": 0.1}
    write_atomic(path / "summary.json", json.dumps(summary))
    return time, q, tau + passive


@pytest.fixture(scope="module")
def exported(tmp_path_factory, model):
    path = tmp_path_factory.mktemp("exports") / "run"
    time, q, tau = fake_run(path, model, np.random.default_rng(7))
    assert main(["export", str(path)]) == 0
    return path, time, q, tau


def test_export_writes_the_three_files(exported, capsys):
    path = exported[0]
    for name in EXPORTS:
        assert (path / name).stat().st_size > 0
    assert main(["export", str(path)]) == 0  # again: replaced, same text
    assert capsys.readouterr().out.split("\n")[:3] == [f"wrote {path / n}" for n in EXPORTS]


OPENSIM_READ = """
import json, sys
import opensim
out = {}
for name in ("coordinates.mot", "torques.sto"):
    table = opensim.TimeSeriesTable(sys.argv[1] + "/" + name)
    storage = opensim.Storage(sys.argv[1] + "/" + name)
    out[name] = {"labels": list(table.getColumnLabels()), "time": list(table.getIndependentColumn()),
                 "data": table.getMatrix().to_numpy().tolist(), "in_degrees": storage.isInDegrees(),
                 "name": storage.getName()}
print(json.dumps(out))
"""


def test_opensim_reads_the_coordinates_and_the_generalized_forces(exported, model):
    path, time, q, tau = exported
    done = subprocess.run([sys.executable, "-c", OPENSIM_READ, str(path)], capture_output=True, text=True,
                          timeout=120, cwd=path.parent)  # opensim writes opensim.log where it runs
    assert done.returncode == 0, done.stderr
    read = json.loads(done.stdout.strip().splitlines()[-1])
    mot, sto = read["coordinates.mot"], read["torques.sto"]
    rotation = np.array([d.kind == "revolute" for d in model.dofs])
    assert mot["labels"] == model.dof_names and mot["in_degrees"] is True and mot["name"] == "coordinates"
    np.testing.assert_allclose(mot["time"], time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(mot["data"])[:, rotation], np.degrees(q[:, rotation]), rtol=1e-12)
    np.testing.assert_allclose(np.array(mot["data"])[:, ~rotation], q[:, ~rotation], rtol=1e-12)
    assert sto["labels"][:4] == ["pelvis_tx_force", "pelvis_ty_force", "pelvis_tz_force", "pelvis_rz_moment"]
    assert sto["labels"] == [f"{n}_{'moment' if r else 'force'}" for n, r in zip(model.dof_names, rotation)]
    assert sto["in_degrees"] is False
    np.testing.assert_allclose(np.array(sto["data"]), tau, rtol=1e-12)  # active plus passive


def test_storage_header_is_opensims(exported, model):
    lines = (exported[0] / "coordinates.mot").read_text().splitlines()
    assert lines[:6] == ["coordinates", "version=1", "nRows=21", f"nColumns={model.n_dof + 1}", "inDegrees=yes",
                         "endheader"]
    assert lines[6].split("\t") == ["time", *model.dof_names] and len(lines) == 7 + 21


def _rot(axis: str, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def bvh_poses(mocap: Bvh, frame: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World (rotation, position) of every BVH joint at one frame: BVH's own rule, written here
    (parent · offset, channels applied in the listed order about the joint's moving axes)."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name in mocap.get_joints_names():
        channels = mocap.joint_channels(name)
        values = mocap.frame_joint_channels(frame, name, channels)
        parent = mocap.joint_parent(name)
        rot, pos = (np.eye(3), np.zeros(3)) if parent is None else out[parent.name]
        pos = pos + rot @ np.array(mocap.joint_offset(name))
        for channel, value in zip(channels, values):
            if channel.endswith("position"):
                pos = pos + rot @ (value * np.eye(3)["XYZ".index(channel[0])])
        for channel, value in zip(channels, values):
            if channel.endswith("rotation"):
                rot = rot @ _rot(channel[0], value)
        out[name] = (rot, pos)
    return out


def test_bvh_poses_reproduce_the_motion(exported, model):
    path, _, q, _ = exported
    mocap = Bvh((path / "motion.bvh").read_text())
    joints = skeleton(model)
    assert mocap.get_joints_names() == [j.name for j in joints]
    assert mocap.nframes == len(q) and mocap.frame_time == pytest.approx(0.01)
    assert mocap.joint_offset("pelvis") == (0.0, 0.0, 0.0)
    assert sorted(d for j in joints for d in j.dofs) == list(range(model.n_dof))  # each DOF one channel
    assert sum(len(mocap.joint_channels(n)) for n in mocap.get_joints_names()) == model.n_dof
    rest = link_poses(model, np.zeros(model.n_dof))
    for frame in range(0, len(q), 4):
        poses = link_poses(model, q[frame])
        got = bvh_poses(mocap, frame)
        for j in joints:
            last = j.dofs[-1]
            moved = poses[last] @ np.linalg.inv(rest[last])  # the last link's motion since standing
            rot, pos = got[j.name]
            np.testing.assert_allclose(pos, TO_BVH @ (moved @ np.append(j.centre, 1.0))[:3], atol=1e-8, err_msg=j.name)
            np.testing.assert_allclose(rot, TO_BVH @ moved[:3, :3] @ TO_BVH.T, atol=1e-9, err_msg=j.name)


def test_bvh_channels_are_the_joint_angles_in_degrees(exported, model):
    path, _, q, _ = exported
    mocap = Bvh((path / "motion.bvh").read_text())
    knee = mocap.frames_joint_channels("knee_r", ["Xrotation"])
    np.testing.assert_allclose(np.ravel(knee), np.degrees(q[:, model.index("knee_flexion_r")]), atol=1e-7)
    hip = np.array(mocap.frames_joint_channels("hip_l", ["Xrotation", "Zrotation", "Yrotation"]))
    cols = [model.index(n) for n in ("hip_flexion_l", "hip_adduction_l", "hip_rotation_l")]
    np.testing.assert_allclose(np.abs(hip), np.abs(np.degrees(q[:, cols])), atol=1e-7)
    root = np.array(mocap.frames_joint_channels("pelvis", ["Xposition", "Yposition", "Zposition"]))
    np.testing.assert_allclose(root, q[:, [1, 2, 0]], atol=1e-9)  # BVH (x, y, z) = predyn (y, z, x), metres


def test_bvh_refuses_a_model_with_an_axis_off_the_world_axes(model):
    tilt = np.eye(4)
    tilt[1:3, 1:3] = [[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]]
    i = model.index("hip_flexion_r")
    dofs = list(model.dofs)
    dofs[i] = dataclasses.replace(dofs[i], origin=dofs[i].origin @ tilt)
    with pytest.raises(InputError, match="hip_flexion_r.*not along a world axis"):
        skeleton(dataclasses.replace(model, dofs=tuple(dofs)))


@pytest.mark.parametrize("change, said", [
    (lambda run: (run / "summary.json").unlink(), "is not a predyn run directory"),
    (lambda run: (run / "motion.csv").unlink(), "missing motion.csv"),
    (lambda run: (run / "motion.csv").write_text((run / "motion.csv").read_text().replace("\n0.05,", "\n0.06,", 1)),
     "BVH needs evenly spaced samples"),
])
def test_bad_runs_get_one_line_and_nothing_written(tmp_path, model, capsys, change, said):
    run = tmp_path / "run"
    fake_run(run, model, np.random.default_rng(1), samples=5)
    change(run)
    assert main(["export", str(run)]) == 2
    err = capsys.readouterr().err
    assert said in err and err.count("\n") == 1
    assert not any((run / n).exists() for n in EXPORTS)
    assert main(["export", str(tmp_path / "nowhere")]) == 2
