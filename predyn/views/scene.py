"""What the views draw of a run, in world coordinates: the body as capsules and spheres,
the stairs, carried boxes, the ground reaction forces and the stair-avoidance cylinders.

The body's segments are capsules between joint centres: each joint centre is the origin
of a DOF's link frame (a point the DH fit puts at the joint), so the lengths come from
the model's link frames. Their radii are the model's own self-avoidance spheres' radii
(``model.spheres``, sized by the model builder in proportion to de Leva's segment
lengths), each part naming the sphere it takes and a factor; the head and the hands are
drawn as spheres. Everything a frame needs is computed here from the link poses
(:func:`~predyn.dynamics.kinematics.link_poses_at`, on all samples at once), so the snapshots and the
viewer show the same body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from predyn.dynamics.kinematics import link_poses
from predyn.errors import InputError
from predyn.model.schema import Model
from predyn.results.run import Run
from predyn.task.config import TERM_DEFAULTS
from predyn.task.stairs import StairGeometry, standing_q

STAIR_WIDTH = 1.2  # m, across (Y), drawn only
LOAD_KINDS = ("backpack", "box")  # loads with a box geometry; "force" loads have none

# part name → (from joint, to joint, sphere that gives the radius, factor); a joint is the
# origin of that DOF's link frame ("{s}" is the side, r or l)
LIMB_PARTS: tuple[tuple[str, str, str, str, float], ...] = (
    ("hip_{s}", "pelvis_ry", "hip_flexion_{s}", "thigh_{s}", 1.0),
    ("thigh_{s}", "hip_flexion_{s}", "hip_rotation_{s}", "thigh_{s}", 1.0),
    ("shank_{s}", "hip_rotation_{s}", "knee_flexion_{s}", "shank_{s}", 1.0),
    ("clavicle_{s}", "spine4_rotation", "clavicle_elevation_{s}", "forearm_{s}", 1.2),
    ("shoulder_{s}", "clavicle_protraction_{s}", "shoulder_flexion_{s}", "forearm_{s}", 1.2),
    ("upper_arm_{s}", "shoulder_abduction_{s}", "shoulder_rotation_{s}", "forearm_{s}", 1.15),
    ("forearm_{s}", "shoulder_rotation_{s}", "elbow_pronation_{s}", "forearm_{s}", 1.0),
)
TRUNK_PARTS: tuple[tuple[str, str, str, str, float], ...] = (
    ("lower_trunk", "pelvis_ry", "spine1_flexion", "pelvis", 1.0),
    ("mid_trunk_lower", "spine1_flexion", "spine1_rotation", "abdomen", 1.0),
    ("mid_trunk_upper", "spine1_rotation", "spine2_rotation", "abdomen", 1.0),
    ("upper_trunk_lower", "spine2_rotation", "spine3_rotation", "chest", 1.0),
    ("upper_trunk_upper", "spine3_rotation", "neck_flexion", "chest", 0.85),
    ("neck", "neck_flexion", "neck_rotation", "head", 0.45),
)


@dataclass(frozen=True)
class Anchor:
    """A point fixed to a link: ``offset`` (3,) m in the frame of DOF ``link`` (its index)."""

    link: int
    offset: np.ndarray


@dataclass(frozen=True)
class Capsule:
    """A segment drawn as the set of points within ``radius`` (m) of the line a–b."""

    name: str
    side: str  # "r", "l" or "m" (midline)
    a: Anchor
    b: Anchor
    radius: float


@dataclass(frozen=True)
class Ball:
    name: str
    side: str
    center: Anchor
    radius: float


@dataclass(frozen=True)
class LoadBox:
    """A carried box (backpack or hand-held box): its pose in link ``link``'s frame."""

    name: str
    kind: str
    link: int
    pose: np.ndarray  # (4, 4): box frame in the link frame
    size: np.ndarray  # (3,) m, edge lengths along the box axes


@dataclass(frozen=True)
class Body:
    capsules: tuple[Capsule, ...]
    balls: tuple[Ball, ...]
    boxes: tuple[LoadBox, ...]


def _sphere(model: Model, name: str):
    for s in model.spheres:
        if s.name == name:
            return s
    raise InputError(model.name, f"sphere {name!r}", "missing: the views size the segments by the model's spheres")


def _index(model: Model, dof: str) -> int:
    try:
        return model.index(dof)
    except KeyError:
        raise InputError(model.name, dof, "no such DOF: the views draw predyn's 55-DOF body") from None


def _origin(model: Model, dof: str) -> Anchor:
    return Anchor(_index(model, dof), np.zeros(3))


def _foot_point(model: Model, name: str) -> Anchor:
    for fp in model.foot_points:
        if fp.name == name:
            return Anchor(_index(model, fp.link), np.asarray(fp.offset, dtype=float))
    raise InputError(model.name, f"foot point {name!r}", "missing: the views draw the feet from their sole points")


def _lifted(poses: list[np.ndarray], anchor: Anchor, height: float) -> Anchor:
    """``anchor`` moved ``height`` m up (world Z in the standing posture ``poses``)."""
    up = poses[anchor.link][:3, :3].T @ np.array([0.0, 0.0, height])
    return Anchor(anchor.link, anchor.offset + up)


def body(model: Model, loads: list[dict]) -> Body:
    """The drawn body of ``model`` with the boxes of ``loads`` (summary.json's ``loads``)."""
    poses = link_poses(model, standing_q(model))
    caps: list[Capsule] = []
    for name, a, b, sphere, factor in TRUNK_PARTS:
        caps.append(Capsule(name, "m", _origin(model, a), _origin(model, b), factor * _sphere(model, sphere).radius))
    balls = [Ball("head", "m", _sphere_anchor(model, "head"), _sphere(model, "head").radius)]
    for s in ("r", "l"):
        for name, a, b, sphere, factor in LIMB_PARTS:
            caps.append(Capsule(name.format(s=s), s, _origin(model, a.format(s=s)), _origin(model, b.format(s=s)),
                                factor * _sphere(model, sphere.format(s=s)).radius))
        foot_r = 0.6 * _sphere(model, f"foot_{s}").radius
        heel = _lifted(poses, _foot_point(model, f"heel_{s}"), foot_r)
        ball = _lifted(poses, _foot_point(model, f"ball_{s}"), foot_r)
        toe = _lifted(poses, _foot_point(model, f"toe_{s}"), 0.6 * foot_r)
        caps.append(Capsule(f"ankle_{s}", s, _origin(model, f"knee_flexion_{s}"), heel, foot_r))
        caps.append(Capsule(f"foot_{s}", s, heel, Anchor(heel.link, _expressed_in(poses, ball, heel.link)), foot_r))
        caps.append(Capsule(f"toes_{s}", s, ball, toe, 0.6 * foot_r))
        hand = _sphere(model, f"hand_{s}")
        wrist = _origin(model, f"elbow_pronation_{s}")
        centre = _sphere_anchor(model, f"hand_{s}")
        caps.append(Capsule(f"hand_{s}", s, wrist, Anchor(centre.link, 1.5 * centre.offset), 0.6 * hand.radius))
    boxes = [_load_box(model, load) for load in loads if load.get("kind") in LOAD_KINDS]
    return Body(tuple(caps), tuple(balls), tuple(boxes))


def _expressed_in(poses: list[np.ndarray], anchor: Anchor, link: int) -> np.ndarray:
    """The standing-posture position of ``anchor`` in link ``link``'s frame (3,)."""
    world = poses[anchor.link] @ np.append(anchor.offset, 1.0)
    return (np.linalg.inv(poses[link]) @ world)[:3]


def _sphere_anchor(model: Model, name: str) -> Anchor:
    s = _sphere(model, name)
    return Anchor(_index(model, s.link), np.asarray(s.offset, dtype=float))


def _load_box(model: Model, load: dict) -> LoadBox:
    where = f"loads entry {load.get('name', '?')!r}"
    try:
        pose = np.eye(4)
        pose[:3, :3] = np.asarray(load["rotation"], dtype=float).reshape(3, 3)
        pose[:3, 3] = np.asarray(load["center"], dtype=float).reshape(3)
        size = np.asarray(load["size"], dtype=float).reshape(3)
        link = _index(model, load["link"])
    except (KeyError, ValueError, TypeError) as exc:
        raise InputError("summary.json", where, f"needs link, center (3), rotation (3×3) and size (3): {exc}") from None
    return LoadBox(str(load.get("name", load["kind"])), str(load["kind"]), link, pose, size)


def world(poses: np.ndarray, anchor: Anchor) -> np.ndarray:
    """World positions (m, 3) of ``anchor`` for the link poses (m, n_dof, 4, 4)."""
    a = poses[:, anchor.link]
    return a[:, :3, :3] @ anchor.offset + a[:, :3, 3]


def box_corners(pose: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of a box of edge lengths ``size`` at world ``pose`` (4, 4)."""
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return (pose[:3, :3] @ (0.5 * signs * size).T).T + pose[:3, 3]


BOX_FACES = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))


def stairs_of(run: Run) -> StairGeometry:
    s = run.summary.get("stairs")
    try:
        return StairGeometry(float(s["step_length"]), float(s["step_height"]), int(s["steps"]))
    except (TypeError, KeyError, ValueError):
        raise InputError(str(run.path / "summary.json"), "stairs",
                         "missing or incomplete: needs step_length, step_height and steps") from None


def stair_boxes(geo: StairGeometry) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each tread as a solid block (centre (3,), size (3,)) from the floor up: tread i spans
    nosing_x[i] … nosing_x[i] + L (the last one a tread and a half) at height (i+1)·h."""
    out = []
    for i, x0 in enumerate(geo.nosing_x):
        depth = geo.step_length * (1.5 if i == geo.steps - 1 else 1.0)
        top = geo.tread_height(i)
        out.append((np.array([x0 + depth / 2, 0.0, top / 2]), np.array([depth, STAIR_WIDTH, top])))
    return out


def avoidance_cylinders(run: Run) -> list[dict]:
    """The stair-avoidance cylinders of the stride (seed eq. 12): the first step's below
    edges 1 and 2, the mirrored step's below edges 2 and 3 (x, z, radius in m, and the
    time span when they hold); none when the term was off."""
    check = run.summary.get("max_violation", {}).get("stair_avoidance", {})
    terms = run.summary.get("config", {}).get("terms", {})
    own = terms.get("stair_avoidance", {}) if isinstance(terms, dict) else {}
    if not check.get("enabled", own.get("enabled", True)):
        return []
    clearance = float(own.get("clearance", TERM_DEFAULTS["stair_avoidance"]["clearance"]))
    geo = stairs_of(run)
    t = run.step_time
    out = []
    for step, edges in enumerate(((1, 2), (2, 3))):
        for edge in edges:
            if edge < geo.steps:
                c = geo.edge_cylinder(edge, clearance)
                out.append({"edge": edge, "x": c.x, "z": c.z, "radius": c.radius, "from": step * t, "to": (step + 1) * t})
    return out


def contacts_by_time(run: Run, times: np.ndarray) -> dict[str, np.ndarray]:
    """Per sample time and foot ("l", "r"): the ground force (m, 3) N and the centre of
    pressure (m, 3) m (several rows of one foot: forces added, points weighted by their
    vertical force); NaN where the foot bears nothing."""
    index = {round(float(t), 9): i for i, t in enumerate(times)}
    force = {f: np.zeros((len(times), 3)) for f in ("l", "r")}
    moment = {f: np.zeros((len(times), 3)) for f in ("l", "r")}  # Σ fz · p
    loaded = {f: np.zeros(len(times), dtype=bool) for f in ("l", "r")}
    for row in run.contacts:
        i, foot = index.get(round(float(row[0]), 9)), str(row[1])
        if i is None or foot not in force:
            continue
        f, p = np.array(row[3:6], dtype=float), np.array(row[6:9], dtype=float)
        force[foot][i] += f
        moment[foot][i] += f[2] * p
        loaded[foot][i] = True
    out = {}
    for foot in ("l", "r"):
        fz = force[foot][:, 2:3]
        with np.errstate(invalid="ignore", divide="ignore"):
            cop = np.where(np.abs(fz) > 1e-12, moment[foot] / fz, np.nan)
        out[f"force_{foot}"] = np.where(loaded[foot][:, None], force[foot], np.nan)
        out[f"cop_{foot}"] = np.where(loaded[foot][:, None], cop, np.nan)
    return out
