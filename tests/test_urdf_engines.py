"""model.urdf as other engines read it: MuJoCo, Pinocchio and Drake load it as it is, find
every foot point and sphere centre as a named frame, and MuJoCo's inverse dynamics agrees;
the same for `predyn model mjcf`'s MJCF, with the stairs."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from conftest import random_state
from predyn.cli import main
from predyn.dynamics.kinematics import link_poses, point_position
from predyn.dynamics.lagrange import inverse_dynamics
from predyn.model.schema import FootPoint, Model, Sphere
from predyn.mjcf import bodies
from predyn.task.config import read_task
from predyn.task.stairs import geometry
from predyn.urdf import frame_names, link_names, to_urdf

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _points(model: Model) -> list[tuple[str, str, np.ndarray]]:
    """(URDF frame name, DOF name of its link, offset in the DH link frame) of every frame."""
    names = frame_names(model)
    return [(names[("foot_point", p.name)], p.link, p.offset) for p in model.foot_points] + [
        (names[("sphere", s.name)], s.link, s.offset) for s in model.spheres]


def _expected(model: Model, q: np.ndarray) -> dict[str, np.ndarray]:
    poses = link_poses(model, q)
    return {name: point_position(poses[model.index(link)], off).ravel() for name, link, off in _points(model)}


@pytest.fixture(scope="module")
def urdf(model):
    return to_urdf(model)


@pytest.fixture(scope="module")
def mj(urdf):
    mm = mujoco.MjModel.from_xml_string(urdf)
    return mm, mujoco.MjData(mm)


def _mj_addresses(mm, model):
    ids = [mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, n) for n in model.dof_names]
    assert min(ids) >= 0
    return mm.jnt_qposadr[ids], mm.jnt_dofadr[ids]


def test_frame_names_are_the_model_files_and_unique(model):
    names = frame_names(model)
    assert len(names) == len(model.foot_points) + len(model.spheres)
    taken = set(link_names(model)) | set(model.dof_names)
    assert not taken & set(names.values()) and len(set(names.values())) == len(names)
    for (kind, given), name in names.items():
        assert name == given or (given in taken and name == given + {"foot_point": "_point", "sphere": "_sphere"}[kind])
    assert names[("foot_point", "heel_l")] == "heel_l"
    assert names[("sphere", "thigh_r")] == "thigh_r_sphere"  # the thigh's link is called thigh_r


def test_frame_name_clashes_with_each_other_are_resolved(model):
    clash = Model(model.name, model.dofs, model.segments,
                  (*model.foot_points, FootPoint("thigh_r", "knee_flexion_r", np.zeros(3), "r")),
                  (*model.spheres, Sphere("heel_l", "knee_flexion_l", np.zeros(3), 0.1)),
                  model.gravity, model.info)
    names = frame_names(clash)
    assert names[("foot_point", "thigh_r")] == "thigh_r_point"
    assert names[("sphere", "thigh_r")] == "thigh_r_sphere"
    assert names[("sphere", "heel_l")] == "heel_l_sphere"
    pin.buildModelFromXML(to_urdf(clash))  # still a valid URDF: every link name unique


def test_pinocchio_frames_are_the_points_on_random_states(model, urdf, rng):
    pm = pin.buildModelFromXML(urdf)
    pd = pm.createData()
    idx = np.array([pm.joints[pm.getJointId(n)].idx_q for n in model.dof_names])
    for k in range(4):
        q = np.zeros(model.n_dof) if k == 0 else random_state(model, rng)[0]
        qp = np.zeros(pm.nq)
        qp[idx] = q
        pin.framesForwardKinematics(pm, pd, qp)
        for name, want in _expected(model, q).items():
            placement = pd.oMf[pm.getFrameId(name, pin.FrameType.BODY)]
            np.testing.assert_allclose(placement.translation, want, atol=1e-12, err_msg=name)
            if k == 0:  # axes parallel to the world's in upright standing
                np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-12, err_msg=name)


def test_mujoco_loads_the_file_as_it_is_and_keeps_the_frames(model, mj, rng):
    mm, md = mj
    qadr, _ = _mj_addresses(mm, model)
    assert mm.nq == model.n_dof
    np.testing.assert_allclose(mm.opt.gravity, model.gravity)
    q = random_state(model, rng)[0]
    md.qpos[:] = 0.0
    md.qpos[qadr] = q
    mujoco.mj_kinematics(mm, md)
    for name, want in _expected(model, q).items():
        body = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, name)
        assert body >= 0, name
        np.testing.assert_allclose(md.xpos[body], want, atol=1e-12, err_msg=name)


def test_mujoco_inverse_dynamics_agrees_with_predyn(model, mj, rng):
    """mj_inverse with gravity and no contacts; MuJoCo's mass bound on the massless virtual
    links changes the torques by about 1e-9 N·m (linear in the bound: 1e-12 kg, kg·m²)."""
    for theirs, ours in _inverse_pairs(*mj, model, rng):
        assert np.max(np.abs(ours)) > 100.0
        np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-7)


def _inverse_pairs(mm, md, model, rng, states=5):
    """(MuJoCo's mj_inverse, predyn's inverse_dynamics) on random states, gravity, no contacts."""
    mm.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    qadr, vadr = _mj_addresses(mm, model)
    for _ in range(states):
        q, qd, qdd = random_state(model, rng)
        md.qpos[qadr], md.qvel[vadr], md.qacc[vadr] = q, qd, qdd
        mujoco.mj_inverse(mm, md)
        yield md.qfrc_inverse[vadr].copy(), inverse_dynamics(model, q, qd, qdd)


def test_drake_loads_the_file_with_every_joint_and_frame(model, urdf, rng):
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(urdf, "urdf")
    plant.Finalize()
    assert plant.num_positions() == model.n_dof
    context = plant.CreateDefaultContext()
    q = random_state(model, rng)[0]
    positions = np.zeros(plant.num_positions())
    for name, value in zip(model.dof_names, q):
        positions[plant.GetJointByName(name).position_start()] = value
    plant.SetPositions(context, positions)
    for name, want in _expected(model, q).items():
        pose = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(name))
        np.testing.assert_allclose(pose.translation(), want, atol=1e-12, err_msg=name)


@pytest.fixture(scope="module")
def mjcf(model, tmp_path_factory):
    out = tmp_path_factory.mktemp("mjcf") / "human.xml"
    assert main(["model", "mjcf", "--task", str(EXAMPLES / "seed_joints.toml"), "-o", str(out)]) == 0
    said, previous = [], mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)  # else MuJoCo appends them to ./MUJOCO_LOG.TXT
    try:
        mm = mujoco.MjModel.from_xml_path(str(out))
    finally:
        mujoco.set_mju_user_warning(previous)
    # the README's one warning: head_flexion = 0 puts neck_rotation and head_rotation on one line
    assert len(said) == 1 and "singular" in said[0] and f"DOF {model.index('neck_rotation')}" in said[0]
    return mm, mujoco.MjData(mm)


def test_mjcf_has_no_massless_body_and_carries_the_sites(model, mjcf, rng):
    mm, md = mjcf
    assert mm.nq == model.n_dof and mm.nbody - 1 == len(bodies(model)) < model.n_dof
    assert mm.body_mass[1:].min() > 0.01  # no virtual link: nothing for the mass bound to raise
    assert mm.body_mass[1:].sum() == pytest.approx(model.total_mass, rel=1e-12)
    qadr, _ = _mj_addresses(mm, model)
    q = random_state(model, rng)[0]
    md.qpos[qadr] = q
    mujoco.mj_kinematics(mm, md)
    names = {**{p.name: p for p in model.foot_points}, **{s.name: s for s in model.spheres}}
    assert mm.nsite == len(names)
    poses = link_poses(model, q)
    for name, item in names.items():
        want = point_position(poses[model.index(item.link)], item.offset).ravel()
        np.testing.assert_allclose(md.site(name).xpos, want, atol=1e-12, err_msg=name)


def test_mjcf_inverse_dynamics_agrees_with_predyn_without_any_bound(model, mjcf, rng):
    for theirs, ours in _inverse_pairs(*mjcf, model, rng):
        np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-9 * np.max(np.abs(ours)))


def test_mjcf_stairs_are_the_tasks(mjcf):
    mm, _ = mjcf
    task = geometry(read_task(EXAMPLES / "seed_joints.toml"))
    for i, edge in enumerate(task.nosing_x):
        box = mm.geom(f"tread_{i}")
        assert box.pos[2] + box.size[2] == pytest.approx(task.tread_height(i))  # its top is tread i
        assert box.pos[0] - box.size[0] == pytest.approx(edge)  # its front is edge i
