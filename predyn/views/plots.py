"""The plots of a run (matplotlib, PNG): sagittal joint angles and moments over the gait
cycle beside the published values predyn cites, the ground reaction forces, the centre
of pressure inside the feet, each joint's peak torque against its strength, the hip, knee and
ankle's demand as a share of strength over the cycle, their sagittal joint powers, and the
whole body's balance (centre of mass, centre of pressure, centroidal moment pivot, angular momentum).

The left leg's cycle runs from its strike (t = 0) to its next one (t = 2T); the right
leg's from its strike at t = T, wrapped around the stride (predyn.gait's convention).
Moments are per kg of body mass, extensor (hip, knee) and plantarflexor (ankle) positive;
powers per kg too, net moment × angular velocity, positive where the joint generates energy.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from predyn.dynamics.kinematics import link_poses_at
from predyn.gait import PUBLISHED
from predyn.results.balance import COLUMNS as BALANCE_COLUMNS
from predyn.results.power import dof_work
from predyn.results.run import Run
from predyn.tables import write_atomic
from predyn.views import scene

JOINTS = (("hip_flexion", "hip flexion"), ("knee_flexion", "knee flexion"), ("ankle_dorsiflexion", "ankle dorsiflexion"))
SIDE_COLORS = {"l": "#4a6fa5", "r": "#e0883e"}
PLOTS = ("joint_angles_moments", "ground_forces", "centre_of_pressure", "peak_torques", "capacity", "joint_powers",
         "balance")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def cycle(run: Run, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(cycle share in % (m,), sample order (m,)) of ``side``'s gait cycle over the stride."""
    time, _ = run.motion
    period = 2 * run.step_time
    start = 0.0 if side == "l" else run.step_time
    phase = np.mod(time - start, period)
    phase[np.isclose(phase, period)] = 0.0
    # the stride's last sample repeats its first (the motion is periodic): keep one, and
    # close the cycle with its start sample again at 100 %
    _, order = np.unique(np.round(phase, 9), return_index=True)
    return np.append(100 * phase[order] / period, 100.0), np.append(order, order[0])


def stance_share(run: Run) -> float:
    """% of the cycle a foot stands (strike to lift-off at T + t_ds)."""
    return 100 * (run.step_time + float(run.summary.get("double_support_time", 0.0))) / (2 * run.step_time)


def joints_figure(run: Run):
    """3 × 2 panels: hip, knee, ankle angle (deg) and net joint moment (N·m/kg, active plus
    passive), both legs; the passive part dotted when the run has one."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(10, 8.5), sharex=True)
    stance = stance_share(run)
    for row, (dof, label) in enumerate(JOINTS):
        for side in ("l", "r"):
            share, order = cycle(run, side)
            angle = np.degrees(run.column(run.motion, f"{dof}_{side}"))[order]
            moment = -run.column(run.joint_moments, f"{dof}_{side}")[order] / run.body_mass
            passive = -run.column(run.passive_torques, f"{dof}_{side}")[order] / run.body_mass
            kw = {"color": SIDE_COLORS[side], "label": "left" if side == "l" else "right",
                  "linewidth": 3.0 if side == "l" else 1.3}  # the mirrored stride lays one on the other
            axes[row, 0].plot(share, angle, **kw)
            axes[row, 1].plot(share, moment, **kw)
            if np.any(passive):
                axes[row, 1].plot(share, passive, color=SIDE_COLORS[side], linestyle=":", linewidth=1.0,
                                  label=f"{'left' if side == 'l' else 'right'}, passive part")
        name = "plantarflexor" if dof.startswith("ankle") else "extensor"
        axes[row, 0].set_ylabel(f"{label} (deg)")
        axes[row, 1].set_ylabel(f"{label.split()[0]} {name} moment (N·m/kg)")
        for ax in axes[row]:
            ax.axvline(stance, color="0.6", linestyle="--", linewidth=0.8)
            ax.axhline(0.0, color="0.85", linewidth=0.6)
            ax.grid(alpha=0.3)
    knee = PUBLISHED["knee_flexion_at_strike_deg"]
    axes[1, 0].plot([0.0], [knee["value"]], "k*", markersize=10, label=f"at strike: {knee['source']}")
    for k, ref in enumerate(PUBLISHED["knee_extensor_moment_peak"]):
        label = f"stance peak {ref['value']}" + (f" ± {ref['sd']}" if "sd" in ref else "") + f": {ref['source']}"
        axes[1, 1].hlines(ref["value"], 0, stance, colors="k", linestyles=("-", ":")[k % 2], label=label)
        if "sd" in ref:
            axes[1, 1].fill_between([0, stance], ref["value"] - ref["sd"], ref["value"] + ref["sd"], color="0.5", alpha=0.15)
    axes[1, 0].legend(fontsize=7, loc="upper center")
    axes[1, 1].legend(fontsize=7, loc="lower left")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("gait cycle (% from the foot's strike; dashed: lift-off)")
    fig.suptitle(f"{run.name}: sagittal angles and moments, published stair-ascent values in black", fontsize=10)
    fig.tight_layout()
    return fig


def ground_figure(run: Run):
    """Each foot's ground reaction force (body weights) over the stride, by component."""
    plt = _plt()
    time, _ = run.motion
    forces = scene.contacts_by_time(run, time)
    weight = run.body_mass * 9.81
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for k, comp in enumerate(("forward (x)", "left (y)", "vertical (z)")):
        for side in ("l", "r"):
            axes[k].plot(time, forces[f"force_{side}"][:, k] / weight, color=SIDE_COLORS[side],
                         label=f"{'left' if side == 'l' else 'right'} foot")
        axes[k].set_ylabel(f"{comp} (body weights)")
        axes[k].grid(alpha=0.3)
    total = np.nansum(np.stack([forces["force_l"][:, 2], forces["force_r"][:, 2]]), axis=0) / weight
    axes[2].plot(time, total, color="0.3", linestyle="--", label="both feet")
    ref = PUBLISHED["vertical_ground_force_peaks_bw"]
    for v in ref["value"]:
        axes[2].axhline(v, color="k", linestyle=":", linewidth=1)
    axes[2].plot([], [], "k:", label=f"peaks {ref['value']}: {ref['source']}")
    axes[2].legend(fontsize=8)
    axes[-1].set_xlabel("time (s; left strike at 0, right strike at T)")
    fig.suptitle(f"{run.name}: ground reaction forces (world axes)", fontsize=10)
    fig.tight_layout()
    return fig


def _turn(o: tuple, a: tuple, b: tuple) -> float:
    """> 0 when o → a → b turns counter-clockwise."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def foot_outline(points: np.ndarray) -> np.ndarray:
    """Convex hull (k, 2) of the foot points' top-view positions (n, 2), counter-clockwise."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list[tuple] = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def cop_figure(run: Run):
    """Top view: each foot's outline at its strike and lift-off, and the path of its centre
    of pressure over its stance (contacts.csv's point)."""
    plt = _plt()
    time, q = run.motion
    poses = link_poses_at(run.model, q)
    forces = scene.contacts_by_time(run, time)
    geo = scene.stairs_of(run)
    fig, ax = plt.subplots(figsize=(9, 5))
    for x in geo.nosing_x:
        ax.axvline(x, color="0.7", linewidth=0.8)
    for side in ("l", "r"):
        anchors = [scene.Anchor(run.model.index(fp.link), np.asarray(fp.offset)) for fp in run.model.foot_points
                   if fp.foot == side]
        loaded = np.flatnonzero(~np.isnan(forces[f"cop_{side}"][:, 0]))
        # each stance of this foot in the stride: a run of consecutive loaded samples
        for k, stance in enumerate(np.split(loaded, np.flatnonzero(np.diff(loaded) > 1) + 1)):
            if stance.size == 0:
                continue
            for i, style in ((stance[0], "-"), (stance[-1], ":")):
                pts = np.array([scene.world(poses[i:i + 1], a)[0, :2] for a in anchors])
                hull = foot_outline(pts)
                ax.fill(hull[:, 0], hull[:, 1], facecolor=SIDE_COLORS[side], alpha=0.12,
                        edgecolor=SIDE_COLORS[side], linestyle=style, linewidth=1.2)
            cop = forces[f"cop_{side}"][stance]
            ax.plot(cop[:, 0], cop[:, 1], ".-", color=SIDE_COLORS[side], markersize=3,
                    label=f"{'left' if side == 'l' else 'right'} foot: centre of pressure" if k == 0 else None)
    ax.plot([], [], color="0.3", label="foot outline at first load (solid) and last (dotted)")
    ax.set_aspect("equal")
    ax.set_xlabel("x forward (m); grey lines: stair edges")
    ax.set_ylabel("y left (m)")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    ax.set_title(f"{run.name}: centre of pressure inside the feet (top view)", fontsize=10)
    fig.tight_layout()
    return fig


def peak_torque_shares(run: Run) -> list[tuple[str, float, float]]:
    """(DOF, largest positive τ / its strength, largest negative τ / its strength) of each actuated
    DOF with a strength: peak shares of capability either way, 1 at the limit. The strength is the
    run's model's surface at each instant's angle and speed where it has one, its constant torque
    limit elsewhere (:mod:`predyn.model.strength`)."""
    _, tau = run.torques
    _, shares = run.capacity
    out = []
    for k, dof in enumerate(run.model.dofs):
        if not dof.actuated or (dof.torque_lower == 0 and dof.torque_upper == 0):
            continue
        out.append((dof.name, float(np.max(np.where(tau[:, k] > 0, shares[:, k], 0.0))),
                    float(np.max(np.where(tau[:, k] < 0, shares[:, k], 0.0)))))
    return out


def peak_torque_figure(run: Run):
    """Horizontal bars: each actuated DOF's peak torque either way as a share of its strength."""
    plt = _plt()
    rows = peak_torque_shares(run)
    fig, ax = plt.subplots(figsize=(8, 0.2 * len(rows) + 1.5))
    y = np.arange(len(rows))
    ax.barh(y, [r[1] for r in rows], color="#c0504d", height=0.8, label="positive torque / its strength")
    ax.barh(y, [-r[2] for r in rows], color="#4f81bd", height=0.8, label="negative torque / its strength")
    ax.axvline(1.0, color="k", linewidth=0.8)
    ax.axvline(-1.0, color="k", linewidth=0.8)
    ax.set_yticks(y, [r[0] for r in rows], fontsize=6)
    ax.invert_yaxis()
    ax.set_xlabel("peak active torque as a share of strength (surface at that angle and speed, else the constant limit)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title(f"{run.name}: peak demand against strength", fontsize=10)
    fig.tight_layout()
    return fig


def capacity_figure(run: Run):
    """3 panels: hip, knee and ankle demand as a share of strength (the active torque over the
    strength in its direction, 1 at the limit) over each leg's cycle."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    for ax, (dof, label) in zip(axes, JOINTS):
        for side in ("l", "r"):
            share, order = cycle(run, side)
            ax.plot(share, 100 * run.column(run.capacity, f"{dof}_{side}")[order], color=SIDE_COLORS[side],
                    linewidth=3.0 if side == "l" else 1.3, label="left" if side == "l" else "right")
        ax.axvline(stance_share(run), color="0.6", linestyle="--", linewidth=0.8)
        ax.set_title(label.split()[0])
        ax.set_xlabel("% of the leg's cycle (strike to strike)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("% of strength")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{run.name}: demand as a share of strength (capacity.csv)", fontsize=10)
    fig.tight_layout()
    return fig


def powers_figure(run: Run):
    """3 panels: hip, knee and ankle sagittal power (W/kg; the net moment, active plus passive,
    times the angular velocity; + generation) over each leg's cycle, with its positive work over
    the stride (J) in the legend."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    work = dof_work(run.model, run.motion[0], run.velocities[1], run.joint_moments[1], run.step_time)
    for ax, (dof, label) in zip(axes, JOINTS):
        for side in ("l", "r"):
            share, order = cycle(run, side)
            power = run.column(run.joint_moments, f"{dof}_{side}") * run.column(run.velocities, f"{dof}_{side}")
            ax.plot(share, power[order] / run.body_mass, color=SIDE_COLORS[side], linewidth=3.0 if side == "l" else 1.3,
                    label=f"{'left' if side == 'l' else 'right'}: positive work {work[f'{dof}_{side}'][0]:.1f} J")
        ax.axvline(stance_share(run), color="0.6", linestyle="--", linewidth=0.8)
        ax.axhline(0.0, color="0.85", linewidth=0.6)
        ax.set_title(label.split()[0])
        ax.set_xlabel("% of the leg's cycle (strike to strike)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("power (W/kg, + generation)")
    fig.suptitle(f"{run.name}: sagittal joint powers (powers.csv)", fontsize=10)
    fig.tight_layout()
    return fig


def balance_figure(run: Run):
    """2 panels over the stride (s): the lateral (y) positions of the centre of mass, the extrapolated
    centre of mass, the net centre of pressure and the centroidal moment pivot; the angular momentum
    about the centre of mass (kg·m²/s) about each world axis (balance.csv's columns)."""
    plt = _plt()
    table = run.balance
    col = {name: k for k, name in enumerate(BALANCE_COLUMNS)}
    time = table[:, 0]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, label, style in (("com_y", "centre of mass", "-"), ("xcom_y", "extrapolated centre of mass", "--"),
                               ("cop_y", "centre of pressure (both feet)", ":"), ("cmp_y", "centroidal moment pivot", "-.")):
        top.plot(time, table[:, col[name]], style, linewidth=1.4, label=label)
    top.set_ylabel("y, left + (m)")
    top.legend(fontsize=7, loc="best")
    for axis, color in zip("xyz", ("#4a6fa5", "#e0883e", "0.4")):
        bottom.plot(time, table[:, col[f"angular_momentum_{axis}"]], color=color,
                    label={"x": "about x (frontal plane)", "y": "about y (sagittal)", "z": "about z (transverse)"}[axis])
    bottom.set_ylabel("angular momentum (kg·m²/s)")
    bottom.set_xlabel("time (s); dashed line: the right foot's strike")
    bottom.legend(fontsize=7, loc="best")
    for ax in (top, bottom):
        ax.axvline(run.step_time, color="0.6", linestyle="--", linewidth=0.8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{run.name}: balance (balance.csv)", fontsize=10)
    fig.tight_layout()
    return fig


FIGURES = {"joint_angles_moments": joints_figure, "ground_forces": ground_figure,
           "centre_of_pressure": cop_figure, "peak_torques": peak_torque_figure, "capacity": capacity_figure,
           "joint_powers": powers_figure, "balance": balance_figure}


def png_bytes(fig) -> bytes:
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def write_plots(run: Run) -> list[Path]:
    """``NAME.png`` in the run directory for each of :data:`PLOTS`."""
    out = []
    for name in PLOTS:
        path = run.path / f"{name}.png"
        write_atomic(path, png_bytes(FIGURES[name](run)))
        out.append(path)
    return out
