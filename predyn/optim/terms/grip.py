"""A box in both hands: the grip that keeps it (``box_grip``), its place before the chest
(``box_carry``) and its load shared by the hands.

In the dynamics the box is a segment of the right hand's link (:mod:`predyn.optim.carried`).
The left hand takes a wrench w = (f, m) of it — force f at the left hand's grip point p and
moment m, world axes — and the right hand gives up the same, so w is internal to the
body: it moves no global DOF and no ground force, only the arms' torques, linearly:

    τ_i(w) = τ_i(0) + G_i w,   G_i = ∓[(z_i × (p − o_i))ᵀ, z_iᵀ]   (left arm −, right arm +)

for each arm DOF i with axis z_i through o_i. The share is the one the objective prefers:
w minimizes the effort's arm part Σ (c_i τ_i(w))² at each instant (c_i the effort's weights),
a 6 × 6 least-squares solve inside each node — so the split between the hands is part of
the solution, not fixed. (It is the NLP's own optimum of w wherever no arm torque is at its
limit; the torque limits still hold with it, every node and on the dense check.)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from predyn.dynamics.kinematics import joint_frame, point_position
from predyn.optim.carried import cuboid_inertia
from predyn.optim.node import NodeBuilder
from predyn.optim.plan import StepPlan
from predyn.optim.terms.dynamics import effort_weights, torque_scale

REGULARIZATION = 1e-8  # × trace: keeps the 6 × 6 solve regular near a straight arm
AXES = "xyz"
# rows of the grip: the left grip point's 3 coordinates, the x-lever point's y and z, the z-lever point's y
GRIP_ROWS = ((0, (0, 1, 2)), (1, (1, 2)), (2, (1,)))


@dataclass
class GripSplit:
    """How a box's load is shared by the hands at one node (see the module's docstring)."""

    plan: StepPlan
    effort: str
    wrench: ca.SX | None = None  # (6,) w = [f; m] on the left hand, N and N·m, once :meth:`balanced` ran
    arm_dofs: list[int] | None = None  # the DOFs G has rows for
    transfer: ca.SX | None = None  # G (arm DOFs, 6): ∂τ/∂w

    def balanced(self, b: NodeBuilder, tau: ca.SX) -> ca.SX:
        """τ (n,) with the left hand's share w of the box: τ + G w, w the least-effort share."""
        model = b.model
        grip = self.plan.carried.grip
        p = point_position(b.poses[model.index(grip.left_link)], grip.left_points[0])
        arms = [(i, -1.0 if d.branch == "arm_l" else 1.0) for i, d in enumerate(model.dofs)
                if d.branch in ("arm_l", "arm_r") and d.kind == "revolute"]
        weights = dict(zip([i for i, d in enumerate(model.dofs) if d.actuated], effort_weights(self.plan, self.effort)))
        rows, scales = [], []
        for i, sign in arms:
            frame = joint_frame(model, b.poses, i)
            z, o = frame[:3, 2], frame[:3, 3]
            rows.append(sign * ca.horzcat(ca.cross(z, p - o).T, z.T))
            scales.append(weights[i] / torque_scale(self.plan))  # the effort's residual per N·m of τ_i
        g = ca.vertcat(*rows)  # (arm DOFs, 6)
        c = ca.diag(ca.DM(scales))
        cg = c @ g
        normal = cg.T @ cg
        normal = normal + REGULARIZATION * ca.trace(normal) * ca.DM.eye(6)
        idx = [i for i, _ in arms]
        w = -ca.solve(normal, cg.T @ (c @ tau[idx]))
        self.wrench, self.arm_dofs, self.transfer = w, idx, g
        out = ca.SX(tau)
        out[idx] = tau[idx] + g @ w
        return out


def attach_grip_split(b: NodeBuilder, plan: StepPlan, effort: str) -> None:
    """With a box in the task, share its load between the hands (:class:`GripSplit`)."""
    if plan.carried.grip is not None:
        b.grip = GripSplit(plan, effort)


def add_box_grip(b: NodeBuilder, plan: StepPlan) -> None:
    """The left hand keeps its place on the box, which moves with the right hand (m): its grip
    point and two points a lever away, along the box's axes — 6 rows, the relative pose.
    With symmetry on, the rows at t = T repeat those at t = 0 (the carry posture is its own
    mirror image) and are checked only. At t = 0 the same 6 rows' rates are 0 too (m/s): the
    hands at rest on the box, so that the mirrored second step, which carries the box in the
    other hand, takes it over at the strike with the velocity it had (without them the hand
    wiggled on the box by 0.9 mm in the first 20 ms and the box's velocity jumped 0.3 m/s at
    every strike)."""
    grip = plan.carried.grip
    if grip is None:
        return
    right = b.poses[b.model.index(grip.right_link)]
    left = b.poses[b.model.index(grip.left_link)]
    axes = right[:3, :3] @ ca.DM(grip.box_pose[:3, :3])  # the box's axes in the world
    nlp = not (b.symmetric and b.kind == "strike")
    for k, components in GRIP_ROWS:
        gap = point_position(left, grip.left_points[k]) - point_position(right, grip.targets[k])
        for axis in components:
            label, row = f"left_hand.{'pxz'[k]}{AXES[axis]}", ca.dot(axes[:, axis], gap)
            b.add("box_grip", label, row, 0.0, 0.0, unit="m", nlp=nlp)
            if b.kind == "start":
                b.add("box_grip", f"{label}.rate", ca.jtimes(row, b.q, b.qd), 0.0, 0.0, unit="m/s")


def add_box_carry(b: NodeBuilder, plan: StepPlan, params: dict) -> None:
    """The box stays where it is carried: its centre within ``range`` (m) of its carry place in
    the upper trunk's frame along each of that frame's axes, and its up axis within
    ``max_tilt_deg`` of the vertical. Without it the least-effort motion lifts a box overhead,
    where straight arms hold its weight with the smallest torques (docs/loads.md)."""
    grip = plan.carried.grip
    if grip is None:
        return
    chest = b.poses[b.model.index(grip.chest_link)]
    right = b.poses[b.model.index(grip.right_link)]
    centre = point_position(right, grip.box_pose[:3, 3])
    offset = chest[:3, :3].T @ (centre - chest[:3, 3]) - ca.DM(grip.centre_in_chest)
    reach = params["range"]
    for k in range(3):
        b.add("box_carry", f"centre.{AXES[k]}", offset[k], -reach, reach, margin=0.1 * reach, unit="m")
    up = right[2, :3] @ ca.DM(grip.box_pose[:3, 2])  # the box's z axis, its world z component
    b.add("box_carry", "tilt", up, np.cos(np.radians(params["max_tilt_deg"])), np.inf, unit="cos")


def _vector_of_skew(m: ca.SX) -> ca.SX:
    return ca.vertcat(m[2, 1], m[0, 2], m[1, 0])


def hand_wrenches(b: NodeBuilder, plan: StepPlan) -> list[tuple[str, str, ca.SX, ca.SX, ca.SX]]:
    """(name, link, force, moment, point) of the box on each hand, world axes (N, N·m, m): the
    left hand's share w and the rest of the box's weight and inertia on the right hand. The
    box's own motion is the right hand's: its centre's acceleration, angular velocity and
    acceleration by forward differentiation of its pose."""
    grip = plan.carried.grip
    w = b.grip.wrench
    if w is None:
        _ = b.torques  # balancing the torques computes the share
        w = b.grip.wrench
    q, qd, qdd = b.q, b.qd, b.qdd
    pose = b.poses[b.model.index(grip.right_link)]
    c = point_position(pose, grip.box_pose[:3, 3])
    rot = pose[:3, :3] @ ca.DM(grip.box_pose[:3, :3])
    c_dd = ca.jtimes(ca.jtimes(c, q, qd), q, qd) + ca.jtimes(c, q, qdd)
    flat = ca.reshape(rot, 9, 1)
    rot_d = ca.reshape(ca.jtimes(flat, q, qd), 3, 3)
    rot_dd = ca.reshape(ca.jtimes(ca.reshape(rot_d, 9, 1), q, qd) + ca.jtimes(flat, q, qdd), 3, 3)
    omega = _vector_of_skew(rot_d @ rot.T)
    alpha = _vector_of_skew(rot_dd @ rot.T + rot_d @ rot_d.T)
    inertia = rot @ ca.DM(cuboid_inertia(grip.box.mass, grip.box.size)) @ rot.T
    force = grip.box.mass * (ca.DM(b.model.gravity) - c_dd)  # what the box exerts on the hands
    moment = -(inertia @ alpha + ca.cross(omega, inertia @ omega))  # about its centre
    f_l, m_l = w[0:3], w[3:6]
    p_l = point_position(b.poses[b.model.index(grip.left_link)], grip.left_points[0])
    p_r = point_position(pose, grip.right_point)
    f_r = force - f_l
    m_r = moment - m_l - ca.cross(p_l - c, f_l) - ca.cross(p_r - c, f_r)
    return [("box_grip_l", grip.left_link, f_l, m_l, p_l), ("box_grip_r", grip.right_link, f_r, m_r, p_r)]
