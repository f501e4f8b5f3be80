"""``viewer.html``: one self-contained page that plays the runs in 3-D, offline.

The page holds everything: the frames (world positions of every drawn body, computed
here with ``link_poses``) as JSON, and the viewer's script — three.js and its
OrbitControls, bundled with predyn's ``web/viewer.js`` into one classic script by
esbuild at install time (``scripts/setup``: ``npm ci`` from the committed lock file,
then ``npm run build``). No server and no network are needed to open it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from predyn.dynamics.kinematics import link_poses_at
from predyn.errors import InputError
from predyn.results.balance import COLUMNS as BALANCE_COLUMNS
from predyn.results.run import Run
from predyn.tables import write_atomic
from predyn.views import scene

BUNDLE = Path(__file__).parent / "web" / "dist" / "viewer.js"
MAX_FRAMES = 400  # samples kept per run (evenly strided): the page stays a few MB at most
DIGITS = 4  # m: 0.1 mm


def bundle_text() -> str:
    """The bundled viewer script; InputError when it was not built."""
    if not BUNDLE.is_file():
        raise InputError(str(BUNDLE), "", "missing: the viewer's script is built by `bash scripts/setup` "
                                          "(npm ci and npm run build in predyn/views/web)")
    return BUNDLE.read_text()


def _flat(values: np.ndarray) -> list[list[float]]:
    """(m, ...) → m rows of rounded floats."""
    return np.round(values.reshape(len(values), -1), DIGITS).tolist()


def run_frames(run: Run) -> dict:
    """The viewer's data for one run (JSON-ready)."""
    time, q = run.motion
    keep = np.arange(0, len(time), max(1, int(np.ceil(len(time) / MAX_FRAMES))))
    if keep[-1] != len(time) - 1:
        keep = np.append(keep, len(time) - 1)
    time, q = time[keep], q[keep]
    poses = link_poses_at(run.model, q)
    body = scene.body(run.model, run.summary.get("loads", []))
    ends = [np.stack([scene.world(poses, c.a), scene.world(poses, c.b)], axis=1) for c in body.capsules]
    caps = np.stack(ends, axis=1)  # (m, n_cap, 2, 3)
    lengths = np.linalg.norm(caps[:, :, 1] - caps[:, :, 0], axis=-1).mean(axis=0)
    balls = np.stack([scene.world(poses, b.center) for b in body.balls], axis=1)
    boxes = (np.stack([np.einsum("mij,jk->mik", poses[:, b.link], b.pose) for b in body.boxes], axis=1)
             if body.boxes else np.zeros((len(time), 0, 4, 4)))
    spheres = [scene.Anchor(run.model.index(s.link), np.asarray(s.offset)) for s in run.model.spheres]
    sphere_at = np.stack([scene.world(poses, a) for a in spheres], axis=1)
    contacts = scene.contacts_by_time(run, time)
    grf, cop = {}, {}
    for foot in ("l", "r"):
        both = np.hstack([contacts[f"cop_{foot}"], contacts[f"force_{foot}"]])
        grf[foot] = [None if np.isnan(r[0]) else np.round(r, DIGITS).tolist() for r in both]
        cop[foot] = [None if np.isnan(r[0]) else np.round(r, DIGITS).tolist() for r in contacts[f"cop_{foot}"]]
    geo = scene.stairs_of(run)
    blocks = [np.round(np.concatenate([c, s]), DIGITS).tolist() for c, s in scene.stair_boxes(geo)]
    pelvis = poses[:, run.model.index("pelvis_ry"), :3, 3]
    balance = run.balance[keep]
    com = balance[:, [BALANCE_COLUMNS.index(c) for c in ("com_x", "com_y", "com_z")]]
    ground = np.nan_to_num(balance[:, BALANCE_COLUMNS.index("cop_z")], nan=0.0)  # the net CoP's height
    return {
        "name": run.name,
        "times": np.round(time, 6).tolist(),
        "center": np.round(pelvis.mean(axis=0) - [0, 0, 0.3], DIGITS).tolist(),
        "capsules": [{"name": c.name, "side": c.side, "radius": c.radius, "length": float(n)}
                     for c, n in zip(body.capsules, lengths)],
        "balls": [{"name": b.name, "side": b.side, "radius": b.radius} for b in body.balls],
        "boxes": [{"name": b.name, "kind": b.kind, "size": b.size.tolist()} for b in body.boxes],
        "spheres": {"names": [s.name for s in run.model.spheres], "radii": [s.radius for s in run.model.spheres]},
        "cylinders": scene.avoidance_cylinders(run),
        "stairs": {"blocks": blocks, "nosing_x": geo.nosing_x, "step_height": geo.step_height},
        "cop": cop,
        "frames": {
            "capsules": _flat(caps),
            "balls": _flat(balls),
            # column-major 4×4, as three.js's Matrix4.fromArray reads it
            "boxes": _flat(np.swapaxes(boxes, -1, -2)),
            "spheres": _flat(sphere_at),
            "grf": grf,
            # the centre of mass and the height of the ground under it (the net CoP's): x, y, z, z_ground
            "com": _flat(np.column_stack([com, ground])),
        },
    }


PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>predyn viewer: {title}</title>
<style>
  html, body {{ margin: 0; height: 100%; font: 13px system-ui, sans-serif; }}
  #view {{ position: absolute; inset: 0; }}
  #panel {{ position: absolute; top: 8px; left: 8px; background: rgba(255,255,255,0.88); padding: 8px 10px;
           border-radius: 6px; box-shadow: 0 1px 4px rgba(0,0,0,0.2); max-width: 360px; }}
  #panel label {{ display: inline-block; margin-right: 10px; }}
  #scrub {{ width: 100%; }}
  .runs {{ color: #444; margin-bottom: 4px; }}
</style>
</head>
<body>
<div id="view"></div>
<div id="panel">
  <div class="runs">{title}</div>
  <button id="play">pause</button>
  <label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option></select></label>
  <span id="time"></span>
  <input id="scrub" type="range" min="0" max="0" step="1" value="0" aria-label="time">
  <div>
    <label><input id="show-grf" type="checkbox" checked> ground reaction</label>
    <label><input id="show-cop" type="checkbox" checked> centre of pressure</label>
    <label><input id="show-com" type="checkbox" checked> centre of mass</label>
    <label><input id="show-spheres" type="checkbox"> self-avoidance spheres</label>
    <label><input id="show-cylinders" type="checkbox"> stair cylinders</label>
  </div>
  <div id="layout-box"><label>runs <select id="layout"><option value="side">side by side</option>
    <option value="overlay">overlaid</option></select></label></div>
  <div style="color:#666">drag: orbit · wheel: zoom · right-drag: pan</div>
</div>
<script id="predyn-data" type="application/json">{data}</script>
<script>{script}</script>
</body>
</html>
"""


def _script_safe(text: str) -> str:
    """Text that cannot close its <script> element early."""
    return text.replace("</", "<\\/")


def viewer_html(runs: list[Run]) -> str:
    data = json.dumps({"runs": [run_frames(r) for r in runs]}, separators=(",", ":"))
    script = bundle_text()
    if "</script" in script.lower():
        raise InputError(str(BUNDLE), "", "contains '</script': it cannot be inlined as it is")
    title = " · ".join(r.name for r in runs)
    return PAGE.format(title=title.replace("<", "&lt;"), data=_script_safe(data), script=script)


def write_viewer(run: Run, others: list[Run] = ()) -> Path:
    """``viewer.html`` in ``run``'s directory, with ``others`` beside it."""
    path = run.path / "viewer.html"
    write_atomic(path, viewer_html([run, *others]))
    return path
