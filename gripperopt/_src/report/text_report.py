"""Plain-text tables of an evaluation, for the terminal."""

from __future__ import annotations

from typing import Any

from ..sim.grasp import FORCE_KEYS as _FORCE_ORDER


def _f(v: Any, fmt: str = "{:.3f}") -> str:
    return "-" if v is None else fmt.format(v)


def evaluation_table(out: dict[str, Any]) -> str:
    """The JSON form of an evaluation (``Evaluation.to_dict()``) as aligned text."""
    d = out["design"]
    lines = [f"design ({d['mode']} stiffness): " + ", ".join(f"{k}={v:g}" for k, v in d.items() if k != "mode"), ""]
    grasps = out["grasps"]
    names = list(grasps)
    lines.append(f"{'grasp':<22}" + "".join(f"{n:>14}" for n in names))
    rows = [
        ("F_A per tendon (N)", "F_A"),
        ("actuator total (N)", "F_total_actuator"),
        ("|F| total contact force (N)", "norm"),
        ("sigma(F) (N)", "std"),
        ("steps", "steps"),
    ]
    for label, key in rows:
        fmt = "{:d}" if key == "steps" else "{:.3f}"
        lines.append(f"{label:<22}" + "".join(f"{_f(grasps[n][key], fmt):>14}" for n in names))
    for k in _FORCE_ORDER:
        lines.append(f"{k + ' (N)':<22}" + "".join(f"{_f(grasps[n]['forces'][k]):>14}" for n in names))
    lines.append(f"{'feasible':<22}" + "".join(f"{str(grasps[n]['feasible']):>14}" for n in names))
    for n in names:
        if grasps[n]["reason"]:
            lines.append(f"  {n}: {grasps[n]['reason']}")
    if "objectives" in out:
        lines.append("")
        lines.append("objectives (N): " + ", ".join(f"{k}={_f(v)}" for k, v in out["objectives"].items()))
        lines.append("constraints (g <= 0 satisfied):")
        for k, v in out["constraints"].items():
            lines.append(f"  {k:<16}{v:>10.3f}  {'ok' if v <= 0 else 'VIOLATED'}")
        lines.append(f"feasible: {out['feasible']}" + (f" ({out['reason']})" if out["reason"] else ""))
    return "\n".join(lines)


def robustness_table(summary: dict) -> str:
    """The text table of a robustness summary (RobustnessResult.summary())."""
    p = summary["perturbation"]
    lines = [
        f"{summary['samples']} perturbed samples (seed {summary['seed']}): each joint stiffness "
        f"±{100 * p['stiffness_rel']:g} %, each object size ±{p['size_mm']:g} mm, F_C ±{p['force_n']:g} N",
        f"feasible (both grasps, every contact and length constraint): {100 * summary['feasible_share']:.1f} %",
        "",
        f"{'grasp':10s} {'reach F_C':>9s}  {'F_A nominal':>11s}  {'F_A median [5 %, 95 %] (N)':28s}  "
        f"{'σ nominal':>9s}  {'σ median [5 %, 95 %] (N)':26s}",
    ]
    for g, r in summary["grasps"].items():
        fa = f"{r['F_A_median']:.3f} [{r['F_A_p5']:.3f}, {r['F_A_p95']:.3f}]"
        sd = f"{r['std_median']:.3f} [{r['std_p5']:.3f}, {r['std_p95']:.3f}]"
        lines.append(
            f"{g:10s} {100 * r['reached_share']:8.0f}%  {r['nominal_F_A']:11.3f}  {fa:28s}  "
            f"{r['nominal_std']:9.3f}  {sd:26s}".rstrip()
        )
    return "\n".join(lines)


def closing_comparison(fast: dict[str, Any], slow: dict[str, Any], agree: dict[str, dict[str, Any]]) -> str:
    """One line per grasp: F_A of the fast and the slow close and whether they agree."""
    lines = ["closing speed (fast vs slow):"]
    for name, a in agree.items():
        f = "fails" if a["fast_F_A"] is None else f"{a['fast_F_A']:.4g} N"
        s = "fails" if a["slow_F_A"] is None else f"{a['slow_F_A']:.4g} N"
        verdict = "agree" if a["agree"] else f"DEPENDS ON THE CLOSING SPEED: {a['why']}"
        lines.append(f"  {name}: fast {f}, slow {s}: {verdict}")
    return "\n".join(lines)
