"""Can a design be built as simulated? The rule that ``fabricate --check``, the report and the
optimiser's ``--buildable`` constraints share (no CAD kernel: plain numbers, ~0.2 ms a design).

Two constraints (g <= 0 satisfied), added to a task's when the run asks for buildable designs
(``Task.build``, set from the run's ``[fabrication]`` table):

* ``build.parts`` (mm): how far the printed parts' material that the model has no contacts for
  (joint bosses, lugs, the joint-1 cheeks and stops: ``outline.py``) reaches into a grasped
  object at a settled grasp, past OBJECT_SHRINK (the model's own contacts penetrate less than
  that at 2 N); and the walls and lug clearances the parts need (``parts.check_walls``' rules),
  by how many mm they fall short.
* ``build.springs`` (1): how far the joint stiffnesses are from springs of the catalogue that
  fit each joint (``springs.py``: wire, coil, legs, the stress at the largest angle the grasps
  reach), summed over the joints' springs; a variable design's base and lock springs
  (``springs.SEATS``) each count.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

from .outline import DEPTH, TONGUE, Dims, depths, dims, lug_radius, outline, sample_discs, wrap_radius
from . import springs
from .settings import FabricationError, FabSettings, settings_from_dict

OBJECT_SHRINK = 0.2  # mm: deeper than the model's contact penetration (< 0.2 mm at 2 N, docs/model.md)
CONSTRAINTS = ("build.parts", "build.springs")


@dataclasses.dataclass(frozen=True)
class Problem:
    """One reason a design cannot be built as simulated: ``constraint`` (one of CONSTRAINTS), its
    ``violation`` (> 0) and one line of text."""

    constraint: str
    violation: float
    text: str


def wall_problems(dm: Dims, st: FabSettings) -> list[Problem]:
    """Walls under the minimum and lugs that reach the next part at rest (mm short of allowed)."""
    w, rb, h = st.min_wall_mm, st.bore_radius, st.channel_half
    out = []
    for i in range(3):
        k = dm.n_p[i] - dm.n_c[i]  # K_i
        for side, wall in (("inner", dm.W / 2 - k - h), ("outer", dm.W / 2 + k - h)):
            if wall < w - 1e-9:
                out.append(
                    Problem(
                        "build.parts",
                        w - wall,
                        f"phalanx{i + 1}: the wall between the tendon channel (K{i + 1} = {k:.1f} mm, channel "
                        f"{2 * h:.1f} mm) and the {side} face is {wall:.2f} mm, under min_wall_mm = {w:g} mm",
                    )
                )
    for j in range(3):
        part = "palm" if j == 0 else f"phalanx{j + 1}"
        boss = wrap_radius(dm, st, j)
        if boss - rb < w - 1e-9:
            out.append(
                Problem(
                    "build.parts",
                    w - (boss - rb),
                    f"{part}: joint {j + 1}'s wrap disc (R{j + 1} = {dm.R[j]:.1f} mm less half the tendon) "
                    f"leaves {boss - rb:.2f} mm around the {2 * rb:.1f} mm bore, under min_wall_mm = {w:g} mm",
                )
            )
    for name, wall in (
        ("cheeks", DEPTH / 2 - TONGUE / 2 - st.pin_clearance_mm),
        ("tongue beside the tendon slot", TONGUE / 2 - h),
    ):
        if wall < w - 1e-9:
            out.append(
                Problem(
                    "build.parts", w - wall, f"joints: the {name} are {wall:.2f} mm thick, under min_wall_mm = {w:g} mm"
                )
            )
    rl = lug_radius(st)
    for j in range(3):
        if rl + st.pin_clearance_mm > dm.gaps[j] - 1e-9:
            out.append(
                Problem(
                    "build.parts",
                    rl + st.pin_clearance_mm - dm.gaps[j],
                    f"phalanx{j + 1} collides at rest with joint {j + 1}'s lug: lug radius {rl:.2f} mm + "
                    f"clearance {st.pin_clearance_mm:g} mm reaches past L{2 * j + 1} = {dm.gaps[j]:.1f} mm",
                )
            )
    out += symmetry_problems(dm, st)
    return out


def symmetry_problems(dm: Dims, st: FabSettings) -> list[Problem]:
    """A finger that reaches across x = 0 at rest collides with the other finger (its mirror
    image): the phalanx and how far it reaches (mm)."""
    from ..sim.geometry import _frames

    rl = lug_radius(st)
    out = []
    for i, ((ox, _), (ux, _), (nx, _)) in enumerate(_frames(dm.layout, (0.0, 0.0, 0.0), +1)):
        nI, nO = dm.n_c[i] + dm.W / 2, dm.n_c[i] - dm.W / 2
        x = lambda u, n: ox * 1e3 + u * ux + n * nx  # noqa: E731 - world x of (u, n) in phalanx i's frame
        corners = [x(dm.u0[i], nI), x(dm.u0[i], nO), x(dm.u1[i], nI), x(dm.u1[i], nO)]
        # a circle's leftmost point is its centre's x less its radius (u and n are unit vectors)
        circles = [x(0.0, 0.0) - (rl if i == 0 else wrap_radius(dm, st, i))]
        nj = dm.next_joint[i]
        if nj is not None:
            circles.append(x(nj[0], nj[1]) - rl)
        x_min = min(corners + circles)
        if x_min < -1e-6:
            out.append(
                Problem(
                    "build.parts",
                    -x_min,
                    f"phalanx{i + 1} collides with the other finger at rest: it reaches x = {x_min:.1f} mm, "
                    f"across the symmetry plane x = 0 (L0 = {dm.L0:.1f} mm, theta = "
                    f"{math.degrees(dm.theta):.1f} deg; a larger L0 or theta moves it out)",
                )
            )
    return out


def _settled(res) -> bool:
    return (
        res is not None
        and res.feasible
        and all(math.isfinite(float(v)) for v in res.q[1])
        and math.isfinite(float(res.object_z))
    )


def intrusions(
    design, task, grasps: Mapping[str, Any], st: FabSettings, *, dm: Dims | None = None
) -> dict[str, dict[str, float]]:
    """grasp name -> part -> how deep (mm) the part's unmodelled material reaches into the object
    at the grasp's settled state, for every part deeper than OBJECT_SHRINK (grasps that did not
    settle are not looked at: they fail the grasp's own constraints)."""
    from ..sim.shapes import shape_of

    dm = dm or dims(design)
    discs = sample_discs(outline(design, st, dm=dm))
    out = {}
    for g in task.grasps:
        res = grasps.get(g.name)
        if res is None or not _settled(res):
            continue
        deep = depths(
            discs,
            dm.layout,
            tuple(float(v) for v in res.q[1]),
            shape_of(g.object).section(g.object),
            float(res.object_z) * 1e3,
        )
        hit = {part: v for part, v in deep.items() if v > OBJECT_SHRINK}
        if hit:
            out[g.name] = hit
    return out


def spring_rows(design, task, grasps: Mapping[str, Any], st: FabSettings, *, dm: Dims | None = None):
    """The spring sheet's rows (springs.spring_rows) for ``design`` at ``grasps``' settled angles."""
    dm = dm or dims(design)
    leg = [dm.gaps[j] + springs.LEG_EXTRA for j in range(3)]
    return springs.spring_rows(design, task, grasps, dm.R, leg, 2 * st.bore_radius)


def problems(design, task, grasps: Mapping[str, Any], settings: FabSettings | None = None) -> list[Problem]:
    """Every reason ``design`` cannot be built as simulated at ``grasps`` (name -> GraspResult):
    walls, parts in an object, springs. Empty: it can."""
    st = settings or FabSettings()
    dm = dims(design)
    out = wall_problems(dm, st)
    for grasp, hit in intrusions(design, task, grasps, st, dm=dm).items():
        for part, depth in hit.items():
            out.append(
                Problem(
                    "build.parts",
                    depth - OBJECT_SHRINK,
                    f"{grasp}: {part} reaches {depth:.2f} mm into the object (more than {OBJECT_SHRINK:g} mm) "
                    "where the model has no material: the printed hand would not settle as simulated",
                )
            )
    for r in spring_rows(design, task, grasps, st, dm=dm):
        if r.violation > 0:
            out.append(
                Problem(
                    "build.springs",
                    r.violation,
                    f"spring joint {r.joint} ({r.stiffness_set}, S = {r.S:.4g} N·m/rad): {' '.join(r.flags)}: {r.note}",
                )
            )
    return out


def simulated_problems(design, task, *, numerics=None, settings: FabSettings | None = None) -> list[Problem]:
    """:func:`problems` at the grasps ``task``'s simulation settles in (with ``numerics``; None: the
    defaults); a build rule the task carries is left out of that evaluation (it is what is asked here)."""
    from ..sim.evaluate import evaluate

    task = task.without_build()
    return problems(design, task, evaluate(design, numerics=numerics, task=task).grasps, settings)


@dataclasses.dataclass(frozen=True)
class BuildRule:
    """The run's ask for buildable designs (``[fabrication] buildable = true``) with its
    manufacturing settings; a task carries it (``Task.build``) and ``sim/evaluate.py`` adds its
    constraints."""

    settings: FabSettings = FabSettings()

    constraint_names = CONSTRAINTS

    def problems(self, design, task, grasps: Mapping[str, Any]) -> list[Problem]:
        """:func:`problems` with this rule's settings."""
        return problems(design, task, grasps, self.settings)

    @staticmethod
    def constraints(found: list[Problem]) -> dict[str, float]:
        """``build.parts`` and ``build.springs`` from :meth:`problems`: the largest wall or intrusion
        shortfall (mm) and the springs' summed violation, each 0 when there is none (g <= 0: satisfied)."""
        out = {}
        for name in CONSTRAINTS:
            v = [p.violation for p in found if p.constraint == name]
            out[name] = (max(v) if name == "build.parts" else sum(v)) if v else 0.0
        return out

    def table(self) -> dict[str, Any]:
        """The run's ``[fabrication]`` table (config.toml)."""
        return {"buildable": True, **dataclasses.asdict(self.settings)}

    def summary(self) -> str:
        st = self.settings
        return (
            f"buildable: parts clear of the objects (within {OBJECT_SHRINK:g} mm) and catalogue springs; pin "
            f"{st.pin_diameter_mm:g} mm, clearance {st.pin_clearance_mm:g} mm, wall {st.min_wall_mm:g} mm, "
            f"tendon {st.tendon_diameter_mm:g} mm"
        )


def rule_from_table(table: Any, *, where: str = "[fabrication]") -> BuildRule | None:
    """The run's ``[fabrication]`` table -> its BuildRule, or None when ``buildable`` is false or
    absent (the settings are checked either way). Raises FabricationError (one line)."""
    if not isinstance(table, Mapping):
        raise FabricationError(f"{where} must be a table: buildable = true and the settings of docs/fabrication.md")
    on = table.get("buildable", False)
    if not isinstance(on, bool):
        raise FabricationError(f"buildable = {on!r} is not allowed; it must be true or false", setting="buildable")
    settings = settings_from_dict(
        {k: v for k, v in table.items() if k != "buildable"}, where=where, also=("buildable",)
    )
    return BuildRule(settings) if on else None


__all__ = [
    "rule_from_table",
    "simulated_problems",
    "BuildRule",
    "CONSTRAINTS",
    "OBJECT_SHRINK",
    "Problem",
    "intrusions",
    "problems",
    "spring_rows",
    "wall_problems",
]
