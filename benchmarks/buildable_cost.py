"""What asking for buildable designs costs per evaluation, two ways (issue 32), side by side in one run:

* ``rule``: the constraint that ``--buildable`` adds (fab/buildable.py: the parts' outline against
  the objects at the settled grasps, walls, springs), after the usual grasps;
* ``contacts``: the alternative of giving the model the printed material as contact geoms: the joint
  bosses (the joint circles, radius R_i, made to collide with the object) and the lugs (a cylinder of
  the lug radius at each distal joint of phalanges 1 and 2), each paired with the object. Only the
  collision cost is measured (their forces are not counted into the phalanges), which is a lower bound
  of what that way would cost.

    python benchmarks/buildable_cost.py [--repeats 5]

Each round evaluates the shipped feasible designs (50 a mode) plain, with the rule and with the
extra contacts, in turn; medians of the rounds and their ratios to plain are printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import mujoco

import gripperopt as g


def _extra_contact_spec(build_spec):
    """build_spec with the bosses and lugs as contact geoms paired with the object."""

    def build(design, obj, *, numerics=None):
        spec = build_spec(design, obj, numerics=numerics)
        if obj is None:
            return spec
        layout = g.geometry.finger_layout(g.to_si(design, obj))
        lug = g.FabSettings().bore_radius * 1e-3 + g.FabSettings().min_wall_mm * 1e-3
        pairs = []
        for side, s in (("L", -1), ("R", 1)):
            pairs += [f"{side}_circle{i}" for i in (1, 2, 3)]
            for i in (1, 2):
                body = spec.body(f"{side}_phalanx{i}")
                u, n = layout.phalanges[i - 1].next_joint
                name = f"{side}_lug{i}"
                body.add_geom(
                    name=name,
                    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[lug, 0.0075, 0],
                    pos=[-s * n, 0, u],
                    quat=[0.7071067811865476, 0.7071067811865476, 0, 0],
                    contype=0,
                    conaffinity=0,
                    mass=0.0,
                    density=0.0,
                )
                pairs.append(name)
        for name in pairs:
            spec.add_pair(name=f"object_{name}", geomname1="object", geomname2=name, condim=1)
        return spec

    return build


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    paper = g.paper_task()
    built = dataclasses.replace(paper, build=g.BuildRule())
    designs = g.feasible_designs()
    plain_spec = g.builder.build_spec
    contact_spec = _extra_contact_spec(plain_spec)

    for mode in ("fixed", "variable"):
        ds = [d for d in designs if d.mode == mode]
        t = {"plain": [], "rule": [], "solve": [], "contacts": []}
        for _ in range(args.repeats):
            t["plain"].append(_evaluate_ms(ds, paper))
            t["rule"].append(_evaluate_ms(ds, built))
            t["solve"].append(_solve_ms(ds, paper, plain_spec, plain_spec))
            t["contacts"].append(_solve_ms(ds, paper, contact_spec, plain_spec))
        med = {k: statistics.median(v) for k, v in t.items()}
        print(
            f"{mode}: {len(ds)} designs, ms per design (median of {args.repeats}): evaluate {med['plain']:.2f}, "
            f"with the rule {med['rule']:.2f} (x{med['rule'] / med['plain']:.3f}); the grasps' solves alone "
            f"{med['solve']:.2f}, with the extra contact geoms {med['contacts']:.2f} "
            f"(x{med['contacts'] / med['solve']:.3f})"
        )


def _evaluate_ms(ds, task) -> float:
    t = time.perf_counter()
    for d in ds:
        g.evaluate(d, task=task)
    return (time.perf_counter() - t) / len(ds) * 1e3


def _solve_ms(ds, task, spec_fn, plain_spec) -> float:
    """Each grasp on a scene compiled with ``spec_fn`` (the compile is left out of the time)."""
    sims = []
    g.builder.build_spec = spec_fn
    try:
        for d in ds:
            sims.append([g.GraspSimulator(g.compile_grasp_model(d, gr.object)) for gr in task.grasps])
    finally:
        g.builder.build_spec = plain_spec
    t = time.perf_counter()
    for pair in sims:
        for sim in pair:
            sim.solve()
    return (time.perf_counter() - t) / len(ds) * 1e3


if __name__ == "__main__":
    main()
