"""How much does F_A depend on the loading rate with contact friction? (issue 33, part 6)

`python benchmarks/friction_rate.py [--designs paper-fixed-best ...] [--mu 1.0] [--rates 1 0.1 0.01]`

For each design and object, with ``contact_friction = mu`` (elliptic cones, the option's numerics),
the tension at which |F| first reaches F_C along several loading paths from the open hand:

- ``search``: the protocol's answer (``gripperopt.grasp``: a staircase from 8 N, each level
  settled, every tension from the last settled state below; its checks off);
- ``at once``: the tension applied at once to the open hand and settled, bisected on the tension
  (each trial from the open hand) to 0.1 %;
- ``ramp R N/s``: the tension rising linearly in time from 0, the dynamics never stopped; F_A is
  the tension when |F| first reaches F_C (read every settle check, 0.04 s);
- ``steps 0.01 N``: a staircase of 0.01 N from 0, each level held until settled (the protocol's
  friction settle test), the crossing interpolated between two levels;
- ``creep``: the search's answer held at its tension: |F| after 1, 10 and 100 s.

Prints one line per path; ``--json`` the rows. Minutes per design (the slowest ramp is simulated
time F_A / R).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import mujoco
import numpy as np

import gripperopt


def _sim(design, obj: str, num):
    return gripperopt.GraspSimulator(gripperopt.compile_grasp_model(design, obj, numerics=num), numerics=num)


def _norm(sim, F: float) -> float:
    mujoco.mj_forward(sim.m, sim.d)
    return sim.measure(F).norm


def at_once(design, obj, num, hi: float) -> float:
    """The least tension, applied at once to the open hand and settled, with |F| >= F_C (bisected)."""
    target = num.force_target

    def norm_at(F: float) -> float:
        sim = _sim(design, obj, num)
        sim.reset()
        sim.settle(F, num.friction_settle_qvel)
        return _norm(sim, F)

    lo = 0.0
    while norm_at(hi) < target:
        lo, hi = hi, 2 * hi
        if hi > num.tension_max:
            return math.nan
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if norm_at(mid) < target else (lo, mid)
    return hi


def ramp(design, obj, num, rate: float) -> float:
    """The tension when |F| first reaches F_C under a linear ramp of ``rate`` N/s from 0."""
    sim = _sim(design, obj, num)
    sim.reset()
    dt = sim.m.opt.timestep
    chunk = max(1, int(round(num.settle_check_time / dt)))
    t, prev_F, prev_n = 0.0, 0.0, 0.0
    while rate * t <= num.tension_max:
        for _ in range(chunk):
            sim._set_tension(rate * t)
            mujoco.mj_step(sim.m, sim.d)
            t += dt
        F = rate * t
        n = _norm(sim, F)
        if n >= num.force_target:
            return prev_F + (F - prev_F) * (num.force_target - prev_n) / (n - prev_n)
        prev_F, prev_n = F, n
    return math.nan


def steps(design, obj, num, dF: float) -> float:
    """The crossing of F_C on a staircase of ``dF`` from 0, each level settled from the last."""
    sim = _sim(design, obj, num)
    sim.reset()
    prev_F, prev_n = 0.0, 0.0
    F = dF
    while F <= num.tension_max:
        sim.settle(F, num.friction_settle_qvel)
        n = _norm(sim, F)
        if n >= num.force_target:
            return prev_F + (F - prev_F) * (num.force_target - prev_n) / (n - prev_n)
        prev_F, prev_n = F, n
        F += dF
    return math.nan


def creep(design, obj, num, holds=(1.0, 10.0, 100.0)) -> tuple[float, list[float]]:
    """The search's answer and |F| after each hold (s) at its tension, from it at rest."""
    sim = _sim(design, obj, num)
    r = sim.solve()
    if not r.feasible:
        return math.nan, []
    sim.d.qvel[:] = 0.0
    out, t = [], 0.0
    for h in holds:
        mujoco.mj_step(sim.m, sim.d, nstep=int(round((h - t) / sim.m.opt.timestep)))
        t = h
        out.append(_norm(sim, r.F_A))
    return r.F_A, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", nargs="+", default=["paper-fixed-best", "paper-variable-best"])
    ap.add_argument("--objects", nargs="+", default=["box", "cylinder"])
    ap.add_argument("--mu", type=float, default=1.0)
    ap.add_argument("--rates", type=float, nargs="+", default=[1.0, 0.1, 0.01])
    ap.add_argument("--step", type=float, default=0.01, help="the staircase's step (N)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    num = gripperopt.default_config(contact_friction=a.mu)
    rows = []
    for name in a.designs:
        d = gripperopt.preset(name)
        for obj in a.objects:
            t0 = time.perf_counter()
            search = gripperopt.grasp(d, obj, numerics=dataclasses.replace(num, check_unique=False))
            row: dict = {"design": name, "object": obj, "mu": a.mu}
            row["search"] = search.F_A if search.feasible else math.nan
            row["search_reason"] = search.reason
            row["at once"] = at_once(d, obj, num, hi=row["search"] if search.feasible else num.tension_start)
            for r in a.rates:
                row[f"ramp {r:g} N/s"] = ramp(d, obj, num, r)
            row[f"steps {a.step:g} N"] = steps(d, obj, num, a.step)
            fa, held = creep(d, obj, dataclasses.replace(num, check_unique=False))
            row["creep"] = {"F_A": fa, "|F| after 1, 10, 100 s": held}
            row["s"] = time.perf_counter() - t0
            rows.append(row)
            paths = {k: v for k, v in row.items() if isinstance(v, float) and k not in ("mu", "s")}
            fas = [v for v in paths.values() if math.isfinite(v)]
            spread = (max(fas) - min(fas)) / float(np.median(fas)) if fas else math.nan
            print(
                f"{name} {obj} mu = {a.mu:g}: "
                + ", ".join(f"{k} {v:.4g} N" for k, v in paths.items())
                + f"; spread {100 * spread:.1f} %; |F| held at the search's answer after 1/10/100 s: "
                + "/".join(f"{x:.4g}" for x in held)
                + f" N ({row['s']:.0f} s)",
                flush=True,
            )
    if a.json:
        print(json.dumps(rows, indent=1, default=lambda v: None))
    return 0


if __name__ == "__main__":
    sys.exit(main())
