"""Numerical settings of the grasp simulation: one frozen dataclass, one default.

None of these settings is physics: they are chosen for speed, and the tests
show that the answer (F_A at |F| = 2 N) does not move by more than 0.5 % when
the time step is halved and the tolerances are made 10x tighter
(:func:`tight_config`). The reasons for each value are in docs/model.md.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Mapping


@dataclasses.dataclass(frozen=True)
class Numerics:
    # -- dynamics used to reach the basin of the settled state --
    timestep: float = 4e-3  # s
    integrator: str = "implicitfast"
    joint_damping: float = 4e-3  # N·m·s/rad
    joint_armature: float = 1e-4  # kg·m²; bounds the spring frequency, see docs/model.md
    object_damping: float = 5.0  # N·s/m on the object's z slide
    # -- contact and limit softness (static answer depends on these, not on dt) --
    contact_solref: tuple[float, float] = (0.01, 1.0)  # time constant (>= 2 dt), damping ratio
    contact_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 1e-4, 0.5, 2.0)
    limit_solref: tuple[float, float] = (0.01, 1.0)
    limit_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 1e-4, 0.5, 2.0)
    enforce_symmetry: bool = True  # couple left and right joints (see builder.add_symmetry)
    solver_tolerance: float = 1e-12
    solver_iterations: int = 200
    # -- settling and the static solve --
    # Budgets in simulated time, so that they mean the same at any time step (a step budget
    # would give a halved step half the time to settle).
    settle_check_time: float = 0.04  # s between settle checks (10 steps at 4 ms)
    settle_max_time: float = 2.4  # s of dynamics per load level (600 steps at 4 ms)
    stays_put_time: float = 0.16  # s of dynamics that must leave an unsettled static solution in place
    settle_qvel: float = 0.1  # rad/s (and m/s): the dynamics has reached the basin
    static_tol: float = 1e-8  # N·m / N, max |net generalized force| at the static solution
    static_max_iter: int = 25
    fd_eps: float = 1e-7  # rad / m, finite-difference step of the static solve
    # -- the search for F_A --
    # |F|: "total" is F0 + FL1 + FL2 + FL3 (model-conventions.md since 2026-12-14); "euclidean"
    # is the norm of (F0, FL1, FL2, FL3), the earlier reading, kept as an option.
    force_norm: str = "total"
    # -- physics options, off by default (limitations the paper names) --
    # Each joint spring's torque saturates at this value (N·m); inf: linear at any angle (eq. 1).
    spring_torque_max: float = math.inf
    # Coulomb friction coefficient of the tendon on every pulley and joint circle (capstan law:
    # the tension falls by e^(-mu phi) over a turn of phi from the actuator toward the fingertip).
    tendon_friction: float = 0.0
    # Coulomb friction coefficient of the object's contacts (palm and phalanges); 0: frictionless,
    # normal force only (condim 1), as the paper's force model says. > 0: condim 3 with elliptic
    # cones (docs/model.md, "Contact friction"); the reported forces stay the normal ones.
    contact_friction: float = 0.0
    # friction-to-normal impedance: MuJoCo's soft friction creeps at a rate ~1/impratio; 1000 keeps
    # the creep of a held grasp below 1e-4 rad per 0.16 s (docs/model.md, "Contact friction")
    friction_impratio: float = 1000.0
    friction_settle_qvel: float = 1e-3  # rad/s (and m/s over SETTLE_LEVER): settled, with friction
    # Where a pinch grasp's object starts (scenes.OBJECT_STARTS): "palm" (as low as the open hand
    # allows) or "pinch" (between the pads, clear of the palm; held only with contact friction).
    object_start: str = "palm"
    friction_noslip_iterations: int = 0  # MuJoCo's NoSlip post-processing sweeps (0: off)
    # How the tension reaches F_A (docs/model.md, "The loading path"): "fast", the protocol of every
    # run so far (a first tension of tension_start at once, then jumps between settled states); "slow",
    # the quasi-static loading path from the open hand (loading_path.py; model-conventions.md's
    # definition since 2026-12-23), opt-in until it is fast and converged on every grasp (docs/model.md).
    closing: str = "fast"
    closing_start: float = 0.05  # N, the slow close's first tension (from the open hand)
    closing_dq: float = 0.02  # rad, the most a finger joint moves in one step of the slow close
    closing_fd_eps: float = 1e-8  # rad / m, the static solve's finite-difference step in the slow close
    # N·s/m on the object's slide in the slow close, whose dynamics only finds the next state: an object
    # held down by loading_path.HOLD_DOWN then slides to its support at 2 cm/s, not 20 um/s
    closing_object_damping: float = 0.5
    # N·m·s/rad on the finger joints in the slow close (a quarter of joint_damping): a finger on a
    # near-zero spring folds at tension / damping, 0.035 rad/s at 0.05 N, and its first state took
    # 3,000 steps (12 s) on a study's designs; at this damping the same states in a third of the steps
    # (docs/model.md, "The weightless slow close")
    closing_joint_damping: float = 1e-3
    # A grasp must give the same answer at both closing speeds (evaluate.py, CLOSING_AGREE_MAX): a
    # grasp held by this close is closed again at the other speed, and is infeasible where the other
    # does not hold it or its F_A differs by more than 2 % (a check, put off with the uniqueness check).
    closing_agree: bool = False
    # N on the object along -z in both closes (its weight, the object alone: the hand stays weightless).
    # 0 (the default): gravity off, as model-conventions.md decides; the slow close then holds the
    # object down by loading_path.HOLD_DOWN instead (docs/model.md, "The object's weight").
    object_weight: float = 0.0
    force_target: float = 2.0  # N, F_C
    force_tol: float = 2e-3  # N, eps: ||F| - F_C| < force_tol (0.1 % of F_C)
    tension_start: float = 8.0  # N, first tension tried
    tension_max: float = 300.0  # N; a design that needs more is infeasible
    search_max_iter: int = 30
    check_unique: bool = True  # re-settle from the rest pose at the answer

    def __post_init__(self) -> None:
        if self.closing not in CLOSINGS:
            raise ValueError(f"closing = {self.closing!r} is not known; allowed: {', '.join(CLOSINGS)}")
        physics_option("object_weight").check(self.object_weight)  # the registry's rule (NaN too)
        if self.closing_agree and self.contact_friction > 0.0:
            raise ValueError(
                f"closing_agree = true needs frictionless contacts (contact_friction = 0, not "
                f"{self.contact_friction:g}): with contact friction there is one close, the staircase from below"
            )


FORCE_NORMS = ("total", "euclidean")
CLOSINGS = ("fast", "slow")
# Where a pinch grasp's object starts (scenes.py places it): on the palm or between the pads.
OBJECT_STARTS = ("palm", "pinch")
# N: the heaviest object weight a run may choose; |F| = F_C = 2 N must carry it (F0 + the phalanges'
# vertical components), and the paper's 20 g objects weigh 0.196 N.
OBJECT_WEIGHT_MAX = 1.0
CONTACT_FRICTION_MAX = 2.0  # Coulomb mu of the object's contacts; rubber on rubber is ~1-2


def contact_force_norm(forces, kind: str) -> float:
    """|F| of F = (F0, FL1, FL2, FL3) (N): their sum ("total") or their Euclidean norm."""
    if kind == "total":
        return float(sum(forces))
    if kind == "euclidean":
        return float(math.sqrt(sum(f * f for f in forces)))
    raise ValueError(f"force_norm = '{kind}' is not known; allowed: {', '.join(FORCE_NORMS)}")


@dataclasses.dataclass(frozen=True)
class PhysicsOption:
    """One physics setting a run may choose (a [physics] key): its Numerics field, what is allowed
    (``choices``, or a number in [low, high], ``low`` itself excluded where ``low_open``), and the
    report's words for a value. The run-file check, the numerics and the report read it here."""

    name: str
    choices: tuple[str, ...] = ()
    low: float = 0.0
    high: float = math.inf
    low_open: bool = False
    rule: str = ""  # what is allowed, where the range's own words are not enough
    words: Callable[[Any], str] = str
    flag: bool = False  # true or false (a TOML boolean), not a number

    def check(self, value: Any) -> Any:
        """``value`` as a run stores it (a float for a number); ValueError with one line otherwise."""
        if self.flag:
            if not isinstance(value, bool):
                raise ValueError(f"{self.name} = {value!r} is not allowed; it must be true or false")
            return value
        if self.choices:
            if not isinstance(value, str) or value not in self.choices:
                raise ValueError(f"{self.name} = {value!r} is not known; allowed: {', '.join(self.choices)}")
            return value
        number = not isinstance(value, bool) and isinstance(value, (int, float))
        if not (number and (value > self.low if self.low_open else value >= self.low) and value <= self.high):
            rule = self.rule or f"a number in [{self.low:g}, {self.high:g}]"
            raise ValueError(f"{self.name} = {value!r} is not allowed; it must be {rule}")
        return float(value)


def _words(table: Mapping[Any, str]) -> Callable[[Any], str]:
    return lambda v: table.get(v, str(v))


PHYSICS_OPTIONS: tuple[PhysicsOption, ...] = (
    PhysicsOption(
        "force_norm",
        choices=FORCE_NORMS,
        words=_words(
            {"total": "total contact force F0 + FL1 + FL2 + FL3", "euclidean": "Euclidean norm of (F0, FL1, FL2, FL3)"}
        ),
    ),
    PhysicsOption(
        "spring_torque_max",
        low=0.0,
        low_open=True,
        rule="a torque > 0 N·m (inf: no limit)",
        words=lambda v: "no limit (linear springs)" if v == math.inf else f"{v:g} N·m",
    ),
    PhysicsOption(
        "tendon_friction", low=0.0, high=1.0, words=lambda v: "none" if v == 0 else f"mu = {v:g} (capstan law)"
    ),
    PhysicsOption("contact_friction", low=0.0, high=CONTACT_FRICTION_MAX),
    PhysicsOption("object_start", choices=OBJECT_STARTS),
    PhysicsOption(
        "closing",
        choices=CLOSINGS,
        words=_words(
            {
                "fast": "fast (a first tension of 8 N at once, then jumps between settled states)",
                "slow": "slow (the quasi-static loading path from the open hand)",
            }
        ),
    ),
    PhysicsOption(
        "object_weight",
        high=OBJECT_WEIGHT_MAX,
        rule=f"a weight in [0, {OBJECT_WEIGHT_MAX:g}] N (0: gravity off)",
        words=lambda v: "none (gravity off)" if v == 0 else f"{v:g} N on the object along -z",
    ),
    PhysicsOption(
        "closing_agree",
        flag=True,
        words=_words({False: "no", True: "yes: a grasp must give the same F_A (within 2 %) at both closing speeds"}),
    ),
)
# The settings a run may choose (its [physics] table); everything else is the project's numerics.
RUN_SETTINGS = tuple(o.name for o in PHYSICS_OPTIONS)


def physics_option(name: str) -> PhysicsOption:
    """The registry entry of a [physics] key; KeyError naming the allowed ones."""
    for o in PHYSICS_OPTIONS:
        if o.name == name:
            return o
    raise KeyError(f"physics.{name} is not a known setting; allowed: {', '.join(RUN_SETTINGS)}")


def run_numerics(physics: Mapping[str, Any] | None) -> Numerics:
    """The simulation settings of a run: the defaults with its [physics] table (RUN_SETTINGS)."""
    return dataclasses.replace(default_config(), **{k: v for k, v in (physics or {}).items() if k in RUN_SETTINGS})


def contact_friction_on(num: Numerics) -> bool:
    return num.contact_friction > 0.0


def saturating_springs(num: Numerics) -> bool:
    return math.isfinite(num.spring_torque_max)


def slow_closing(num: Numerics) -> bool:
    """True where the tension follows the quasi-static loading path (frictionless contacts; with
    contact friction the search is its own staircase from below, loading_path.py's docstring)."""
    return num.closing == "slow" and not contact_friction_on(num)


def default_config(**changes: Any) -> Numerics:
    """The project's numerics, with any field changed by name (``default_config(closing="fast")``)."""
    return dataclasses.replace(Numerics(), **changes) if changes else Numerics()


def tight_config(base: Numerics | None = None) -> Numerics:
    """Half the time step, 10x tighter settle velocity and force tolerance, twice the settle time
    (reaching a 10x smaller velocity takes longer)."""
    b = base or Numerics()
    return dataclasses.replace(
        b,
        timestep=b.timestep / 2,
        settle_max_time=b.settle_max_time * 2,
        settle_qvel=b.settle_qvel / 10,
        # static_tol stays: 1e-8 N·m is within 3x of the floor that the constraint solver's
        # precision allows (residuals stall at 3e-9 .. 3e-8 N·m), and ~1e-6 of the joint torques.
        force_tol=b.force_tol / 10,
    )
