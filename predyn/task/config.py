"""The stair-climbing task file (TOML): read, check, and keep as typed values.

Every key is checked: an unknown key, a missing required value or a value outside
what a person can climb is an :class:`~predyn.errors.InputError` naming the key and
what is allowed. Units: m, s, kg, N; shares are fractions of the step time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from predyn.errors import InputError
from predyn.optim.bspline import knot_after_pin
from predyn.task.loads import Loads, read_loads
from predyn.task.overrides import with_overrides
from predyn.tomlcheck import Table, load_toml

SOLVERS = ("ipopt", "sqpmethod", "snopt")
HESSIANS = ("limited-memory", "exact")
# where IPOPT's inertia correction starts each exact-Hessian iteration: "zero", IPOPT's own (the
# Hessian unshifted first), or "last", the last iteration's shift × solvers.LAST_SHIFT_DECREASE
# (predyn.optim.solvers.with_idle_variable)
INERTIA_STARTS = ("zero", "last")
STARTS = ("first_guess", "ipopt")  # where the dynamic solve starts: the first guess, or IPOPT's solution from it
# Σ τ_i² (the seed's), Σ (τ_i / τ_limit,i)² or Σ (τ_i / S_i(q, q̇))², S the strength surfaces
EFFORTS = ("torque", "torque_over_limit", "torque_over_strength")
RISER = (0.05, 0.30)  # m, what a person can climb step by step
TREAD = (0.15, 0.50)

# term name → its parameters and their defaults (units in the README's term table)
TERM_DEFAULTS: dict[str, dict[str, Any]] = {
    "joint_limits": {},
    # share of each limit kept free on the nodes; rows at every node_stride-th node (1: all;
    # 2 was faster on the default but failed the 0.200 m riser: docs/experiments.md)
    # strength: "constant", the constant torque_limits of every DOF (the seed's); "surface", each
    # joint's active torque within its strength at its angle and speed where the model has a
    # surface (the model file's [[strength]]), its constant limits elsewhere (examples/human_joints.toml)
    "torque_limits": {"margin": 0.03, "node_stride": 1, "strength": "constant"},
    # m inside the region on the nodes; shares of body weight (max: inf, no upper bound); share
    # kept inside them on the nodes. With a push of 0.05 the 0.250 m riser's optimum fell almost
    # freely at the lift-off (0.062) and its CoP, a moment over that force, swung 44 mm between
    # two nodes: 0.3 (docs/experiments.md, "The ground's least push"). Unbounded above, the push
    # rose to 2.3 before the strike (people: 1.1–1.2): 1.3, kept 0.02 inside ("The ground's push
    # bounded from above too")
    "zmp": {"margin": 0.02, "min_normal_force": 0.3, "max_normal_force": 1.3, "normal_force_margin": 0.02},
    "soft_impact": {},
    "arm_leg_coupling": {"gain": 0.3},
    "symmetry": {},
    "self_avoidance": {"margin": 0.005},  # m
    "ground_penetration": {"margin": 0.0},  # m
    "stair_avoidance": {"clearance": 0.01, "margin": 0.002},  # m above the nosing; m kept on the nodes
    "stance_contact": {"tolerance": 0.0005},  # m a held foot may move at the nodes between exact holds
    "initial_placement": {},
    "foot_strike": {},
    "strike_knee_flexion": {"min_deg": 60.0},  # deg: the striking knee at least this flexed (not in the seed;
    # Bovi et al.'s 65.7 ± 5.7° less one SD, docs/formulation.md)
    # deg: the shoulders and elbows within a walking corridor (people's arms swing within a few tens of
    # degrees); without it the least-effort stride raised both arms overhead (abduction 152–180°), and
    # with the shoulders alone it folded the forearms up to the shoulders (elbows 149°): docs/loads.md
    "arm_range": {"flexion_deg": 45.0, "extension_deg": 45.0, "abduction_deg": 30.0, "adduction_deg": 10.0,
                  "elbow_flexion_deg": 60.0},
    "box_grip": {"tolerance": 0.0005},  # m the left hand may move on a carried box at the nodes between exact holds
    # m the box's centre may leave its carry place in the chest's frame; its largest tilt (deg)
    "box_carry": {"range": 0.05, "max_tilt_deg": 20.0},
}
OFF_BY_DEFAULT = frozenset({"strike_knee_flexion"})  # terms a task file must switch on


@dataclass(frozen=True)
class Stairs:
    step_length: float  # m, tread depth
    step_height: float  # m, riser
    steps: int  # number of treads


@dataclass(frozen=True)
class Motion:
    step_time: float  # s
    double_support: float  # share of the step time with both feet loaded
    toe_setback: float  # m from the toe tip to the next riser
    step_width: float | None  # m between the feet's midlines; None: the model's hip width
    heel_rise: float | None = None  # share of the step from which the stance heel may rise; None: down until T


@dataclass(frozen=True)
class SolverOptions:
    """How the NLP is solved; the defaults are a task file's (its ``[solver]`` table)."""

    name: str = "ipopt"
    max_iterations: int = 3000
    tolerance: float = 1e-4  # IPOPT's optimality tolerance
    hessian: str = "exact"
    max_time_s: float = 900.0  # s of wall time
    options: dict[str, Any] = field(default_factory=dict)  # passed to the solver as they are
    start_iterations: int = 30  # IPOPT, exact Hessian: limited-memory iterations first, then warm-started exact
    start_from: str = "first_guess"  # "ipopt": SNOPT or sqpmethod start from IPOPT's solution of the same NLP
    inertia_start: str = "zero"  # IPOPT, exact Hessian: "last" starts each iteration's shift from the last one's


@dataclass(frozen=True)
class Discretization:
    """Profiles and nodes; the defaults are a task file's (its ``[discretization]`` table)."""

    control_points: int = 14  # of each DOF's cubic B-spline
    nodes: int = 31  # evenly spread over the step, before the double-support ones
    check_factor: int = 4  # the dense check grid has check_factor × more intervals than the nodes
    double_support_nodes: int = 4  # extra nodes spread evenly inside double support
    refine: int = 6  # rounds: a node where the dense check found a term violated, then a warm re-solve


@dataclass(frozen=True)
class Objective:
    """What the solver minimizes: the dynamic effort plus ``smoothness`` × the dimensionless
    jerk of the joint profiles (0 switches it off). ``effort`` is ``"torque"``, the seed's
    ∫ Σ τ_i² dt, ``"torque_over_limit"``, ∫ Σ (τ_i / τ_limit,i)² dt with each joint's torque
    over the larger magnitude of its two torque limits, or ``"torque_over_strength"``, the same
    with a joint that has strength surfaces over its strength at that angle and speed."""

    smoothness: float = 1e-7
    effort: str = "torque"


@dataclass(frozen=True)
class StairTask:
    source: str
    model_file: str | None
    stairs: Stairs
    motion: Motion
    solver: SolverOptions
    discretization: Discretization
    terms: dict[str, dict[str, Any]]  # enabled terms only, with their parameters
    all_terms: dict[str, dict[str, Any]]  # every term's parameters, enabled or not
    raw: dict[str, Any] = field(repr=False)  # the file's tables, with the overrides set
    objective: Objective = Objective()
    overrides: tuple[str, ...] = ()  # the command line's --set TABLE.KEY=VALUE, in order
    loads: Loads = Loads()  # carried loads and external forces (none: the seed's unloaded case)
    passive_moments: bool = False  # True: the model's passive joint moments in the dynamics (the seed has none)

    def term(self, name: str) -> dict[str, Any] | None:
        """Parameters of an enabled term, or None when it is switched off."""
        return self.terms.get(name)


UNBOUNDED_OK = frozenset({"max_normal_force"})  # term parameters that may be inf: no bound


CHOICES = {"strength": ("surface", "constant")}  # term parameters that are words: the words allowed


def _parameter(t: Table, key: str, default: Any) -> Any:
    """A term parameter: a word of CHOICES, an integer ≥ 1 or a number ≥ 0 (an upper bound of
    UNBOUNDED_OK: > 0, or inf)."""
    if isinstance(default, str):
        return t.string(key, default, choices=CHOICES[key])
    if isinstance(default, int):
        return t.integer(key, default, low=1)
    if key in UNBOUNDED_OK:
        return t.number(key, default, positive=True, infinity=True)
    return t.number(key, default, low=0.0)


BOUND_PAIRS = (("min_normal_force", "max_normal_force"),)  # (lower, upper) parameters of one term


def _check_bound_pairs(t: Table, params: dict[str, Any]) -> None:
    """Refuse an upper-bound parameter at or below its term's lower one, naming the upper."""
    for lower, upper in BOUND_PAIRS:
        if lower in params and upper in params and params[upper] <= params[lower]:
            raise t.fail(f"must be above {lower} ({params[lower]:g}), got {params[upper]:g}", upper)


def _terms(table: Table) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """(enabled terms, all terms) with their parameters."""
    out: dict[str, dict[str, Any]] = {}
    every: dict[str, dict[str, Any]] = {}
    for name in table.data:
        if name not in TERM_DEFAULTS:
            allowed = ", ".join(TERM_DEFAULTS)
            raise table.fail(f"unknown term {name!r} (terms: {allowed})", name)
    for name, defaults in TERM_DEFAULTS.items():
        t = table.table(name, {})
        enabled = t.boolean("enabled", name not in OFF_BY_DEFAULT)
        params = {k: _parameter(t, k, v) for k, v in defaults.items()}
        _check_bound_pairs(t, params)
        t.done()
        every[name] = params
        if enabled:
            out[name] = params
    return out, every


def read_task(path: str | Path, overrides: Sequence[str] = ()) -> StairTask:
    """Load and check a task file, with ``overrides`` (``TABLE.KEY=VALUE``, the command
    line's ``--set``) applied first; raises InputError on the first problem. A value a file
    leaves out takes the seed's formulation (``examples/seed_joints.toml``), the
    settings every measured variant converged with (README, "What if?")."""
    source = str(path) + (f" (with --set {' '.join(overrides)})" if overrides else "")
    data = with_overrides(load_toml(Path(path)), overrides, source)
    root = Table(data, source, "")
    model = root.table("model", {})
    model_file = model.string("file", "") or None
    passive_moments = model.boolean("passive_moments", False)
    model.done()
    if model_file is not None and not Path(model_file).is_absolute():
        model_file = str((Path(path).parent / model_file).resolve())
    if model_file is not None and not Path(model_file).is_file():
        raise InputError(source, "model.file", f"no such file: {model_file} (a relative path is read from the "
                         "task file's folder; empty: the shipped 50th-percentile male)")

    st = root.table("stairs")
    stairs = Stairs(
        step_length=st.number("step_length", low=TREAD[0], high=TREAD[1]),
        step_height=st.number("step_height", low=RISER[0], high=RISER[1]),
        steps=st.integer("steps", 4, low=4, high=100),
    )
    st.done()

    mo = root.table("motion")
    motion = Motion(
        step_time=mo.number("step_time", positive=True, high=5.0),
        double_support=mo.number("double_support", 0.3, low=0.02, high=0.6),
        toe_setback=mo.number("toe_setback", 0.04, low=0.0, high=0.2),
        step_width=mo.number("step_width", positive=True, high=0.6) if mo.has("step_width") else None,
        heel_rise=mo.number("heel_rise") if mo.has("heel_rise") else None,  # range checked below (after double_support)
    )
    mo.raw("step_width", None)
    mo.raw("heel_rise", None)
    if motion.heel_rise is not None and not motion.double_support < motion.heel_rise < 1.0:
        raise mo.fail(f"{motion.heel_rise!r} must lie after the double support ({motion.double_support!r}) "
                      "and before the strike (1)", "heel_rise")
    mo.done()

    so = root.table("solver", {})
    options = so.raw("options", {})
    if not isinstance(options, dict):
        raise so.fail("expected a table of solver options", "options")
    solver_defaults = SolverOptions()
    solver = SolverOptions(
        name=so.string("name", solver_defaults.name, choices=SOLVERS),
        max_iterations=so.integer("max_iterations", solver_defaults.max_iterations, low=1),
        tolerance=so.number("tolerance", solver_defaults.tolerance, positive=True),
        hessian=so.string("hessian", solver_defaults.hessian, choices=HESSIANS),
        max_time_s=so.number("max_time_s", solver_defaults.max_time_s, positive=True),
        options=dict(options),
        start_iterations=so.integer("start_iterations", solver_defaults.start_iterations, low=0),
        start_from=so.string("start_from", solver_defaults.start_from, choices=STARTS),
        inertia_start=so.string("inertia_start", solver_defaults.inertia_start, choices=INERTIA_STARTS),
    )
    if solver.start_from == "ipopt" and solver.name == "ipopt":
        raise so.fail("'ipopt' is a start for solver.name = 'snopt' or 'sqpmethod', not for IPOPT itself",
                      "start_from")
    so.done()

    di = root.table("discretization", {})
    grid_defaults = Discretization()
    disc = Discretization(
        control_points=di.integer("control_points", grid_defaults.control_points, low=5, high=60),
        nodes=di.integer("nodes", grid_defaults.nodes, low=6, high=400),
        check_factor=di.integer("check_factor", grid_defaults.check_factor, low=4, high=50),
        double_support_nodes=di.integer("double_support_nodes", grid_defaults.double_support_nodes, low=0, high=100),
        refine=di.integer("refine", grid_defaults.refine, low=0, high=10),
    )
    di.done()
    if motion.heel_rise is not None and knot_after_pin(disc.control_points, motion.step_time,
                                                       motion.double_support * motion.step_time,
                                                       motion.heel_rise * motion.step_time) is None:
        raise mo.fail(f"with {disc.control_points} control points no B-spline knot lies between the lift-off "
                      "and the strike; use more control points or no heel rise", "heel_rise")

    ob = root.table("objective", {})
    objective = Objective(smoothness=ob.number("smoothness", Objective().smoothness, low=0.0, high=1.0),
                          effort=ob.string("effort", Objective().effort, choices=EFFORTS))
    ob.done()

    terms, all_terms = _terms(root.table("terms", {}))
    loads = read_loads(root, Path(path).parent, motion.step_time)
    root.done()
    return StairTask(source, model_file, stairs, motion, solver, disc, terms, all_terms, data, objective,
                     tuple(overrides), loads, passive_moments)
