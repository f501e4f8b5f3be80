"""Snapshots, plots, the 3-D viewer and the report of a run directory (predyn.views).

Drawn from a tiny fake run directory (a made-up climb of the shipped body with a backpack
and a hand-held box); the viewer is opened in Debian's chromium by Playwright, with
every request that is not a file aborted.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from predyn.cli import main
from predyn.dynamics.kinematics import link_poses, link_poses_at
from predyn.model.io import load_model
from predyn.model.strength import strength_limits
from predyn.results.run import read_run
from predyn.tables import CONTACT_COLUMNS, table_text
from predyn.task.stairs import StairGeometry, standing_q
from predyn.views import scene, write_views
from predyn.views.plots import cycle, foot_outline, peak_torque_shares
from predyn.views.snapshots import LOAD_COLOR, draw
from predyn.views.viewer import run_frames

CHROMIUM = "/usr/bin/chromium"
SAMPLES = 21
BACKPACK = {"kind": "backpack", "name": "backpack", "link": "spine4_rotation", "mass": 10.0,
            "size": [0.15, 0.3, 0.4], "center": [-0.05, 0.0, -0.2],
            "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}
BOX = {"kind": "box", "name": "box", "link": "wrist_deviation_r", "mass": 5.0, "size": [0.25, 0.25, 0.2],
       "center": [0.0, 0.1, 0.0], "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}


def fake_run(out: Path, loads: list[dict], failed: list[str] | None = None) -> Path:
    """A run directory of the shipped body walking up one stride: the pelvis rises two
    risers, the left knee and hip swing (m = SAMPLES samples over 2T = 1 s)."""
    model = load_model()
    out.mkdir(parents=True)
    t = np.linspace(0.0, 1.0, SAMPLES)
    q = np.tile(standing_q(model), (SAMPLES, 1))
    col = model.index
    q[:, col("pelvis_tx")] = 0.2 + 0.5 * t
    q[:, col("pelvis_tz")] += 0.165 + 0.33 * t
    q[:, col("knee_flexion_l")] = 0.8 * np.sin(np.pi * t) ** 2
    q[:, col("hip_flexion_l")] = 0.6 * np.sin(np.pi * t) ** 2
    q[:, col("elbow_flexion_r")] = 1.2
    tau = 20.0 * np.sin(2 * np.pi * t[:, None] + np.arange(model.n_dof)[None, :])
    names = ["time", *model.dof_names]
    for name, values in (("motion.csv", q), ("velocities.csv", 0 * q), ("accelerations.csv", 0 * q), ("torques.csv", tau)):
        (out / name).write_text(table_text(names, np.column_stack([t, values])))
    poses = [link_poses(model, row) for row in q]
    rows = []
    for i, ti in enumerate(t):
        for foot in ("r",) if ti < 0.5 else ("l", "r"):
            ball = next(fp for fp in model.foot_points if fp.name == f"ball_{foot}")
            p = (poses[i][col(ball.link)] @ np.append(ball.offset, 1.0))[:3]
            rows.append([ti, foot, f"ankle_inversion_{foot}", 1.0, 2.0, 700.0 * (1 + ti), p[0], p[1], p[2], 0.0])
    (out / "contacts.csv").write_text(table_text(CONTACT_COLUMNS, rows))
    (out / "model.urdf").write_text("<robot name='fake'/>\n")
    summary = {
        "status": "failed" if failed else "optimal", "solver": "ipopt",
        "solver_status": "Maximum_Iterations_Exceeded" if failed else "Solve_Succeeded", "iterations": 40,
        "solve_time_s": 12.5, "objective": 3300.0, "objective_unit": "N^2 m^2 s",
        "torque_effort": {"value": 3300.0, "unit": "N^2 m^2 s"},
        "objective_terms": {"effort": {"value": 1.07, "unit": "(N·m/kg)²"},
                            "smoothness": {"value": 8e5, "weight": 1e-7, "unit": "rad²"}, "minimized": 1.15},
        "max_violation": {"zmp": {"enabled": True, "worst": 0.004 if failed else 0.0, "unit": "m", "time": 0.2,
                                  "where": "l_forefoot_edge0", "tolerance": 1e-6, "ok": not failed},
                          "stair_avoidance": {"enabled": True, "worst": 0.0, "unit": "m", "time": 0.1,
                                              "where": "toe_r|treads", "tolerance": 1e-3, "ok": True}},
        "dofs": [{"name": d.name, "limits": [d.lower, d.upper], "torque_limits": [d.torque_lower, d.torque_upper],
                  "actuated": d.actuated} for d in model.dofs],
        "stairs": {"step_length": 0.254, "step_height": 0.165, "steps": 4, "nosing_x": [0.0, 0.254, 0.508, 0.762]},
        "body_mass": model.total_mass, "step_time": 0.5, "double_support_time": 0.15, "loads": loads,
        "config": {"terms": {"stair_avoidance": {"clearance": 0.02}}}, "overrides": [],
        "model_file": "shipped default", "version": "test",
    }
    (out / "summary.json").write_text(json.dumps(summary))
    if failed:
        (out / "FAILED").write_text("\n".join(failed) + "\n")
    return out


def cli(*args: str) -> tuple[int, str]:
    said = io.StringIO()
    with contextlib.redirect_stderr(said), contextlib.redirect_stdout(said):
        code = main(list(args))
    return code, said.getvalue()


@pytest.fixture(scope="module")
def loaded(tmp_path_factory) -> Path:
    return fake_run(tmp_path_factory.mktemp("views") / "loaded", [BACKPACK, BOX, {"kind": "force", "name": "push",
                                                                                 "link": "pelvis_ry"}])


@pytest.fixture(scope="module")
def plain(tmp_path_factory) -> Path:
    return fake_run(tmp_path_factory.mktemp("views") / "plain", [])


def test_segments_keep_their_lengths_and_boxes_ride_on_their_links(loaded):
    """Every capsule joins two points of one rigid chain: its length is the same at every
    sample; a box's centre is its link's pose applied to its centre."""
    run = read_run(loaded)
    _, q = run.motion
    poses = link_poses_at(run.model, q)
    body = scene.body(run.model, run.summary["loads"])
    for cap in body.capsules:
        length = np.linalg.norm(scene.world(poses, cap.a) - scene.world(poses, cap.b), axis=1)
        assert np.ptp(length) < 1e-9, cap.name
    assert [b.kind for b in body.boxes] == ["backpack", "box"]  # the force load has no geometry
    frames = run_frames(run)
    box = np.array(frames["frames"]["boxes"][7]).reshape(2, 4, 4)[1].T  # column-major in the page
    wrist = link_poses(run.model, q[7])[run.model.index("wrist_deviation_r")]
    assert np.allclose(box[:3, 3], (wrist @ np.array([0.0, 0.1, 0.0, 1.0]))[:3], atol=1e-4)


def test_link_poses_at_are_link_poses(loaded):
    run = read_run(loaded)
    _, q = run.motion
    q = q + np.random.default_rng(3).uniform(-0.5, 0.5, q.shape)
    many = link_poses_at(run.model, q)
    for k in (0, 9, SAMPLES - 1):
        assert np.allclose(many[k], np.array(link_poses(run.model, q[k])), rtol=0, atol=1e-12)


def test_a_foots_rows_at_one_time_add_up(plain, tmp_path):
    """Two rows of the right foot at t = 0: the forces add, the centre of pressure is the
    points' mean weighted by their vertical forces; the unloaded left foot is NaN."""
    run_dir = shutil.copytree(plain, tmp_path / "two_rows")
    with (run_dir / "contacts.csv").open("a") as fh:
        fh.write("0.0,r,ankle_inversion_r,0.0,0.0,300.0,1.0,2.0,3.0,0.0\n")
    run = read_run(run_dir)
    first = run.contacts[0]
    got = scene.contacts_by_time(run, run.motion[0][:1])
    fz = float(first[5])
    assert np.allclose(got["force_r"][0], [1.0, 2.0, fz + 300.0])
    assert np.allclose(got["cop_r"][0], (fz * np.array(first[6:9], dtype=float) + 300.0 * np.array([1, 2, 3])) / (fz + 300))
    assert np.all(np.isnan(got["cop_l"][0]))


def test_stair_cylinders_are_the_solvers(loaded):
    """Below edges 1 and 2 in the first step, 2 and 3 in the mirrored one, with the task's
    clearance; none when the term was off."""
    run = read_run(loaded)
    cyl = scene.avoidance_cylinders(run)
    assert [(c["edge"], c["from"], c["to"]) for c in cyl] == [(1, 0.0, 0.5), (2, 0.0, 0.5), (2, 0.5, 1.0), (3, 0.5, 1.0)]
    want = StairGeometry(0.254, 0.165, 4).edge_cylinder(2, 0.02)
    assert (cyl[1]["x"], cyl[1]["z"], cyl[1]["radius"]) == (want.x, want.z, want.radius)
    off = dict(run.summary, max_violation={"stair_avoidance": {"enabled": False}})
    assert scene.avoidance_cylinders(type(run)(run.path, off)) == []


def test_snapshots_show_the_loads(loaded, plain):
    """The snapshot figure has two views of six instants; the boxes' green is in the loaded
    run's picture and not in the plain one's."""
    def green_share(path: Path) -> float:
        fig = draw([read_run(path)], ["x"])
        assert len(fig.axes) == 12
        fig.canvas.draw()
        rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255
        import matplotlib.pyplot as plt
        from matplotlib.colors import to_rgb

        plt.close(fig)
        return float(np.mean(np.all(np.abs(rgb - to_rgb(LOAD_COLOR)) < 0.25, axis=-1) & (rgb[..., 1] > rgb[..., 0] + 0.15)))

    assert green_share(loaded) > 1e-3
    assert green_share(plain) == 0.0


def test_cli_snapshots_and_compare(loaded, plain):
    code, said = cli("snapshots", str(loaded), "--compare", str(plain))
    assert code == 0, said
    png = loaded / "snapshots-vs-plain.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (loaded / "snapshots-vs-plain.svg").read_text().lstrip().startswith("<?xml")
    import matplotlib.image

    assert matplotlib.image.imread(png).shape[0] > matplotlib.image.imread(loaded / "snapshots-vs-plain.png").shape[1] / 4


def test_the_right_cycle_starts_at_its_strike(plain):
    run = read_run(plain)
    share, order = cycle(run, "r")
    time, _ = run.motion
    assert share[0] == 0.0 and time[order[0]] == 0.5 and share[-1] == 100.0
    assert np.all(np.diff(share) >= 0)


def test_peak_torque_shares_and_foot_outline(plain):
    run = read_run(plain)
    shares = dict((n, (up, down)) for n, up, down in peak_torque_shares(run))
    assert "pelvis_tx" not in shares  # unactuated
    k = run.dof_names.index("hip_adduction_l")  # no strength surface: its constant limits
    lo, hi = run.summary["dofs"][k]["torque_limits"]
    tau = run.column(run.torques, "hip_adduction_l")
    assert shares["hip_adduction_l"] == (pytest.approx(tau.max() / hi), pytest.approx(tau.min() / lo))
    k = run.dof_names.index("knee_flexion_l")  # a surface: the strength at each sample's angle
    lower, upper = strength_limits(run.model, run.motion[1], run.velocities[1])
    tau = run.column(run.torques, "knee_flexion_l")
    assert shares["knee_flexion_l"] == (pytest.approx(np.max(tau / upper[:, k])), pytest.approx(np.max(tau / lower[:, k])))
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]])
    assert sorted(map(tuple, foot_outline(square))) == [(0, 0), (0, 1), (1, 0), (1, 1)]


def test_write_views_writes_everything_and_the_report_embeds_it(plain):
    written = write_views(read_run(plain))
    names = {p.name for p in written}
    assert {"snapshots.png", "snapshots.svg", "joint_angles_moments.png", "ground_forces.png",
            "centre_of_pressure.png", "peak_torques.png", "capacity.png", "joint_powers.png", "balance.png",
            "viewer.html", "report.html"} <= names
    page = (plain / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 8
    assert "passed" in page and "l_forefoot_edge0" in page and "12.5" in page
    assert "http://" not in page and "https://" not in page


def test_a_failed_run_reports_why(tmp_path):
    out = fake_run(tmp_path / "failed", [], failed=["solver status: Maximum_Iterations_Exceeded",
                                                    "zmp: worst 0.004 m at t = 0.2 s, beyond its tolerance 1e-06"])
    code, said = cli("report", str(out))
    assert code == 0, said
    page = (out / "report.html").read_text()
    assert "FAILED" in page and "Maximum_Iterations_Exceeded" in page and "beyond its tolerance" in page
    assert "VIOLATED" in page
    # with its tables gone it still renders from the summary and the FAILED file
    (out / "torques.csv").unlink()
    (out / "report.html").unlink()
    code, said = cli("report", str(out))
    assert code == 1 and "missing torques.csv" in said
    assert "Maximum_Iterations_Exceeded" in (out / "report.html").read_text()


@pytest.mark.parametrize("command", ["report", "snapshots", "view"])
def test_bad_run_directories_exit_2_with_one_line(tmp_path, plain, command):
    code, said = cli(command, str(tmp_path / "nowhere"))
    assert code == 2 and "no such run directory" in said and "Traceback" not in said
    code, said = cli(command, str(tmp_path))
    assert code == 2 and "not a predyn run directory" in said
    broken = tmp_path / "broken"
    shutil.copytree(plain, broken)
    (broken / "motion.csv").unlink()
    code, said = cli(command, str(broken))
    assert code == 2 and "missing motion.csv" in said and len(said.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        yield b
        b.close()


def _canvas_png(page) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(io.BytesIO(page.locator("canvas").screenshot()), format="png")[..., :3]


def test_viewer_plays_offline_in_a_browser(loaded, plain, browser, tmp_path):
    """Two runs in one page opened with the network blocked: the canvas is drawn, moving
    the scrubber moves the body, the toggles work, nothing is logged as an error."""
    code, said = cli("view", str(loaded), str(plain), "--no-open")
    assert code == 0, said
    page = browser.new_page(viewport={"width": 900, "height": 600})
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def route(r):
        requests.append(r.request.url)
        return r.continue_() if r.request.url.startswith("file:") else r.abort()

    page.route("**/*", route)
    page.goto((loaded / "viewer.html").resolve().as_uri())
    page.wait_for_function("window.predynViewer !== undefined", timeout=30000)
    page.evaluate("window.predynViewer.pause()")
    assert page.evaluate("window.predynViewer.frames") == SAMPLES

    def at(frame: int) -> np.ndarray:
        page.eval_on_selector("#scrub", f"el => {{ el.value = {frame}; el.dispatchEvent(new Event('input')); }}")
        page.wait_for_timeout(250)
        return _canvas_png(page)

    first = at(0)
    assert first.std() > 0.05  # not a blank canvas
    later = at(SAMPLES // 2)
    assert np.mean(np.any(np.abs(later - first) > 0.1, axis=-1)) > 1e-3
    assert page.inner_text("#time") == "t = 0.500 s"
    page.uncheck("#show-com")  # the centre of mass and its plumb line, drawn over the body
    page.wait_for_timeout(250)
    assert np.mean(np.any(np.abs(_canvas_png(page) - later) > 0.1, axis=-1)) > 1e-4
    com = page.evaluate("window.predynViewer.com")
    assert len(com) == SAMPLES and all(len(c) == 4 and c[3] < c[2] for c in com)  # above the ground under it
    page.check("#show-com")
    page.check("#show-spheres")
    page.check("#show-cylinders")
    page.select_option("#layout", "overlay")
    page.wait_for_timeout(250)
    assert np.mean(np.any(np.abs(_canvas_png(page) - later) > 0.1, axis=-1)) > 1e-3
    shot = tmp_path / "viewer.png"
    page.screenshot(path=str(shot))
    shutil.copy(shot, loaded / "viewer-screenshot.png")
    assert errors == []
    assert all(u.startswith("file:") for u in requests)
    page.close()
