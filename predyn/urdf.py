"""The model as URDF, for Pinocchio, MuJoCo, OpenSim, Blender and ROS tools.

Each DOF becomes one single-DOF URDF joint of the same name; the 6 global DOFs are a
chain of such joints from a fixed ``world`` link. URDF places a joint's motion before
its fixed offset while DH places it first, so the URDF frame of link i is the DH frame
i−1·origin·Rz(q_i) (or ·Tz(q_i)): the DH frame i seen before its constant part
K_i = Rz(θ_i)Tz(d_i)Tx(a_i)Rx(α_i). Masses and inertias are carried over to match.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from predyn.model.schema import Dof, Model
from predyn.rotations import rpy


@dataclass(frozen=True)
class FixedBody:
    """A carried mass (backpack, box) rigidly fixed to a link: exported as a fixed joint."""

    name: str
    link: str  # DOF name whose link carries it
    mass: float  # kg
    com: np.ndarray  # (3,) in the link's DH frame, m
    inertia: np.ndarray  # (3, 3) about the COM, link DH axes, kg·m²


def constant_part(dof: Dof) -> np.ndarray:
    """K = Rz(θ) Tz(d) Tx(a) Rx(α) at q = 0 (4×4)."""
    ct, st = np.cos(dof.theta), np.sin(dof.theta)
    ca, sa = np.cos(dof.alpha), np.sin(dof.alpha)
    return np.array(
        [[ct, -st * ca, st * sa, dof.a * ct], [st, ct * ca, -ct * sa, dof.a * st], [0, sa, ca, dof.d], [0, 0, 0, 1.0]]
    )


def _num(value: float) -> str:
    """Shortest text that reads back as the same float."""
    return repr(float(value))


def _origin(t: np.ndarray) -> str:
    xyz = " ".join(_num(v) for v in t[:3, 3])
    angles = " ".join(_num(v) for v in rpy(t[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{angles}"/>'


def link_names(model: Model) -> list[str]:
    """URDF link name of each DOF's link: its segment's name if it has exactly one."""
    owners: dict[str, list[str]] = {}
    for seg in model.segments:
        owners.setdefault(seg.link, []).append(seg.name)
    return [owners[d.name][0] if len(owners.get(d.name, [])) == 1 else f"{d.name}_link" for d in model.dofs]


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray, k: np.ndarray) -> str:
    """<inertial> of a body given in DH-frame coordinates, written in the URDF frame (K·)."""
    rot = k[:3, :3]
    c = rot @ com + k[:3, 3]
    i = rot @ inertia @ rot.T
    xyz = " ".join(_num(v) for v in c)
    return (
        f'<inertial><origin xyz="{xyz}" rpy="0 0 0"/><mass value="{_num(mass)}"/>'
        f'<inertia ixx="{_num(i[0, 0])}" ixy="{_num(i[0, 1])}" ixz="{_num(i[0, 2])}" '
        f'iyy="{_num(i[1, 1])}" iyz="{_num(i[1, 2])}" izz="{_num(i[2, 2])}"/></inertial>'
    )


def _combined(bodies: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about that COM of several bodies in one frame."""
    mass = sum(m for m, _, _ in bodies)
    com = sum(m * c for m, c, _ in bodies) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in bodies:
        r = c - com
        inertia += i + m * (r.dot(r) * np.eye(3) - np.outer(r, r))
    return mass, com, inertia


def to_urdf(model: Model, fixed: list[FixedBody] = ()) -> str:
    """URDF text of the model (and of carried bodies, as fixed children)."""
    names = link_names(model)
    index = {d.name: i for i, d in enumerate(model.dofs)}
    bodies: dict[int, list] = {}
    for seg in model.segments:
        bodies.setdefault(index[seg.link], []).append((seg.mass, np.asarray(seg.com), np.asarray(seg.inertia)))
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(model.name)}>", '  <link name="world"/>']
    for i, dof in enumerate(model.dofs):
        k = constant_part(dof)
        inertial = _inertial(*_combined(bodies[i]), k) if i in bodies else ""
        lines.append(f'  <link name="{names[i]}">{inertial}</link>')
        parent = "world" if dof.parent is None else names[index[dof.parent]]
        k_parent = np.eye(4) if dof.parent is None else constant_part(model.dofs[index[dof.parent]])
        effort = max(abs(dof.torque_lower), abs(dof.torque_upper))
        lines.append(
            f'  <joint name="{dof.name}" type="{dof.kind}"><parent link="{parent}"/><child link="{names[i]}"/>'
            f'{_origin(k_parent @ dof.origin)}<axis xyz="0 0 1"/>'
            f'<limit lower="{_num(dof.lower)}" upper="{_num(dof.upper)}" effort="{_num(effort)}" velocity="20"/></joint>'
        )
    for body in fixed:
        k = constant_part(model.dofs[index[body.link]])
        lines.append(f'  <link name="{body.name}">{_inertial(body.mass, body.com, body.inertia, np.eye(4))}</link>')
        lines.append(
            f'  <joint name="{body.name}_fixed" type="fixed"><parent link="{names[index[body.link]]}"/>'
            f'<child link="{body.name}"/>{_origin(k)}</joint>'
        )
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
