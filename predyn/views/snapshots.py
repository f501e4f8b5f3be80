"""Sequential snapshots of the body on the stairs (like the seed's Figs. 7–8).

Each panel is an orthographic view drawn with matplotlib (Agg) in 2-D: a capsule
projects exactly to a "stadium" (two half-discs joined by a band) and a sphere to a
disc, so the body is a set of filled outlines painted back to front (the painter's
algorithm, by depth along the view). The stairs are painted first, behind the body.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from predyn.dynamics.kinematics import link_poses_at
from predyn.results.run import Run
from predyn.tables import write_atomic
from predyn.views import scene

INSTANTS = 6  # panels per view, evenly spaced over the stride (its first and last sample included)
COLORS = {"r": "#e0883e", "l": "#4a6fa5", "m": "#b9a48f"}  # right limbs, left limbs, trunk and head
LOAD_COLOR = "#3f8f4f"
STAIR_COLOR = "#c8c8c8"


@dataclass(frozen=True)
class View:
    """An orthographic camera: ``toward`` (3,) points from the scene to the camera."""

    name: str
    toward: np.ndarray

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Screen right, screen up (world Z projected) and depth toward the camera (unit vectors)."""
        back = self.toward / np.linalg.norm(self.toward)
        right = np.cross(np.array([0.0, 0.0, 1.0]), back)
        right /= np.linalg.norm(right)
        return right, np.cross(back, right), back

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Screen coordinates (k, 2) m and depth toward the camera (k,) of points (k, 3)."""
        right, up, back = self.axes()
        return np.column_stack([points @ right, points @ up]), points @ back


def _elevated(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


SIDE = View("side view (from the right)", np.array([0.0, -1.0, 0.0]))
THREE_QUARTER = View("three-quarter view (front right, from above)", _elevated(-50.0, 20.0))


def _stadium(a: np.ndarray, b: np.ndarray, r: float, n: int = 12) -> np.ndarray:
    """Outline (k, 2) of the points within r of the 2-D segment a–b."""
    d = b - a
    length = np.hypot(*d)
    angle = np.arctan2(d[1], d[0]) if length > 1e-9 else 0.0
    half = np.linspace(-np.pi / 2, np.pi / 2, n)
    cap_b = b + r * np.column_stack([np.cos(angle + half), np.sin(angle + half)])
    cap_a = a + r * np.column_stack([np.cos(angle + np.pi + half), np.sin(angle + np.pi + half)])
    return np.vstack([cap_b, cap_a])


def _shade(color: str, factor: float) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return tuple(min(1.0, c * factor) for c in to_rgb(color))


def _boxes_patches(view: View, boxes: list[tuple[np.ndarray, np.ndarray]], color: str) -> list[tuple]:
    """(depth, outline, face colour) of each box face turned toward the camera; boxes are
    (pose (4, 4), size (3,))."""
    right, up, back = view.axes()
    light = _elevated(-30.0, 60.0)
    out = []
    for pose, size in boxes:
        corners = scene.box_corners(pose, size)
        centre = corners.mean(axis=0)
        for face in scene.BOX_FACES:
            pts = corners[list(face)]
            normal = pts.mean(axis=0) - centre
            normal /= np.linalg.norm(normal)
            if normal @ back <= 1e-9:
                continue
            xy, depth = view.project(pts)
            out.append((float(depth.mean()), xy, _shade(color, 0.65 + 0.45 * max(0.0, normal @ light))))
    return out


def _body_patches(view: View, body: scene.Body, poses: np.ndarray) -> list[tuple]:
    """(depth, outline, colour) of each capsule, ball and carried box at one instant;
    ``poses`` (1, n_dof, 4, 4)."""
    out = []
    for cap in body.capsules:
        ends = np.vstack([scene.world(poses, cap.a), scene.world(poses, cap.b)])
        xy, depth = view.project(ends)
        out.append((float(depth.mean()), _stadium(xy[0], xy[1], cap.radius), COLORS[cap.side]))
    for ball in body.balls:
        xy, depth = view.project(scene.world(poses, ball.center))
        t = np.linspace(0, 2 * np.pi, 32)
        out.append((float(depth[0]), xy[0] + ball.radius * np.column_stack([np.cos(t), np.sin(t)]), COLORS[ball.side]))
    boxes = [(poses[0, b.link] @ b.pose, b.size) for b in body.boxes]
    out += _boxes_patches(view, boxes, LOAD_COLOR)
    return out


def _stairs_patches(view: View, geo) -> list[tuple]:
    blocks = []
    for centre, size in scene.stair_boxes(geo):
        pose = np.eye(4)
        pose[:3, 3] = centre
        blocks.append((pose, size))
    floor = np.eye(4)
    floor[:3, 3] = [-0.5, 0.0, -0.01]
    blocks.append((floor, np.array([1.0, scene.STAIR_WIDTH, 0.02])))
    return _boxes_patches(view, blocks, STAIR_COLOR)


def _draw_panel(ax, view: View, geo, body: scene.Body, poses: np.ndarray, window: tuple) -> None:
    from matplotlib.patches import Polygon

    for patches, edge in ((_stairs_patches(view, geo), "#888888"), (_body_patches(view, body, poses), "#333333")):
        for _, outline, color in sorted(patches, key=lambda p: p[0]):
            # the trunk's pieces without outlines, so that they read as one trunk
            width = 0.0 if color == COLORS["m"] else 0.4
            ax.add_patch(Polygon(outline, closed=True, facecolor=color, edgecolor=edge, linewidth=width))
    ax.set_xlim(*window[0])
    ax.set_ylim(*window[1])
    ax.set_aspect("equal")
    ax.axis("off")


def _window(view: View, runs_poses: list[np.ndarray], geo) -> tuple:
    """Screen limits that hold the stairs' used part and every drawn instant."""
    pts = np.concatenate([p[:, :, :3, 3].reshape(-1, 3) for p in runs_poses])
    lo, hi = pts.min(axis=0) - 0.25, pts.max(axis=0) + 0.25
    lo[2] = -0.05
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    xy, _ = view.project(corners)
    return (xy[:, 0].min(), xy[:, 0].max()), (xy[:, 1].min(), xy[:, 1].max())


def instants(time: np.ndarray, count: int = INSTANTS) -> np.ndarray:
    """Indices of ``count`` samples evenly spaced in time over the stride."""
    targets = np.linspace(time[0], time[-1], count)
    return np.array([int(np.argmin(np.abs(time - t))) for t in targets])


def draw(runs: list[Run], labels: list[str]):
    """The snapshot figure: for each view, one row of panels per run (same instants)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drawn = []
    for run in runs:
        time, q = run.motion
        idx = instants(time)
        drawn.append((run, time[idx], link_poses_at(run.model, q[idx]),
                      scene.body(run.model, run.summary.get("loads", [])), scene.stairs_of(run)))
    views = (SIDE, THREE_QUARTER)
    rows = len(views) * len(runs)
    fig, axes = plt.subplots(rows, INSTANTS, figsize=(2.3 * INSTANTS, 2.9 * rows), squeeze=False)
    for v, view in enumerate(views):
        window = _window(view, [d[2] for d in drawn], drawn[0][4])
        for k, (run, times, poses, body, geo) in enumerate(drawn):
            row = v * len(runs) + k
            for col in range(INSTANTS):
                ax = axes[row, col]
                _draw_panel(ax, view, geo, body, poses[col:col + 1], window)
                ax.set_title(f"t = {times[col]:.2f} s", fontsize=8)
            label = f"{labels[k]}\n{view.name}" if len(runs) > 1 else view.name
            axes[row, 0].text(-0.02, 0.5, label, transform=axes[row, 0].transAxes, rotation=90,
                              ha="right", va="center", fontsize=8)
    fig.suptitle(_caption(drawn[0][0]), fontsize=9)
    fig.tight_layout()
    return fig


def _caption(run: Run) -> str:
    s = run.summary
    stairs = s.get("stairs", {})
    loads = [f"{ld.get('kind')} {ld.get('mass', '?')} kg" for ld in s.get("loads", []) if ld.get("kind") in scene.LOAD_KINDS]
    return (f"One stride up the stairs (riser {stairs.get('step_height', '?')} m, tread {stairs.get('step_length', '?')} m), "
            f"left foot strikes at t = 0; right limbs orange, left blue" + (f"; carrying {', '.join(loads)}" if loads else ""))


def write_snapshots(run: Run, compare: Run | None = None) -> list[Path]:
    """``snapshots.png`` and ``snapshots.svg`` in the run directory, or with ``compare``
    ``snapshots-vs-OTHER.png/.svg`` (both runs, one row each, at the same instants)."""
    runs = [run] if compare is None else [run, compare]
    labels = [r.name for r in runs]
    fig = draw(runs, labels)
    stem = "snapshots" if compare is None else f"snapshots-vs-{compare.path.resolve().name}"
    return _save(fig, run.path / stem)


def _save(fig, stem: Path) -> list[Path]:
    """The figure as ``stem``.png (150 dpi) and .svg, each written whole or not at all."""
    import io

    import matplotlib.pyplot as plt

    out = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=150)
        path = stem.with_suffix(f".{ext}")
        write_atomic(path, buf.getvalue())
        out.append(path)
    plt.close(fig)
    return out
