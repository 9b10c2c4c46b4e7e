"""The explorer: one self-contained HTML page (``gripperopt explore``, ``report/explorer.html`` of a
study) to choose a design from one or more stored runs, and ``gripperopt pick``, the same choice
on the command line.

The page holds plotly.js (inlined, so it works offline from ``file://``), the last population of
every run (parameters, objectives, constraints' outcome, per grasp F_A, σ and the contact
forces), each design's schematic as geometry (drawn in the browser, so two can be overlaid) and,
for a capped set of designs (the runs' Pareto sets and the rule's picks), the renderings of its
grasps, its MJCF scenes and, for the feasible ones, its grasps closed at the other closing speed
(:func:`closing_speeds`: do they depend on how fast the hand closes; issue 33).

The selection rule is the project's one (``opt/selection.py``: :func:`best_row`, ``STD_LIMIT_N``)
with a σ limit and weights of the F_A objectives as parameters. :func:`pick` calls it; the page
runs ``RULE_JS``, the same steps in JavaScript on the same numbers in the same order (the pool:
the runs' last populations, in the order the runs are given, rows in stored order), and
``tests/test_explorer.py`` holds the two to the same answers.
"""

from __future__ import annotations

import dataclasses
import html
import io
import json
import math
import tempfile
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import GripperoptError
from ..opt.record import checked_feasible
from ..opt.selection import STD_LIMIT_N, best_row, force_sum
from ..opt.store import Columns, Run, RunError, read_run
from ..sim.design_space import Design, design_from_dict, parameters
from ..sim.task import Task

RENDER_CAP = 24  # designs with precomputed renderings and MJCF scenes, per page
RENDER_SIZE = (240, 320)  # (height, width) of each rendering, pixels
BOUND_TOL = 0.005  # a parameter within this share of its range from a bound is flagged "at a bound"
CONTACT_MIN_N = 1e-6  # a contact carrying more than this (N) is in the contact set
DIFF_TOL = 0.02  # compare: a difference above this share (of the range, or of the larger value) is highlighted
SHOWN_FORCES = ("F0", "FL1", "FL2", "FL3")  # the right finger's FR1..FR3 mirror FL1..FL3


class PickError(GripperoptError, ValueError):
    """A bad setting of the selection rule (the σ limit, the weights): one line."""


# ---------------------------------------------------------------- the pool and the rule


@dataclasses.dataclass(frozen=True)
class Pool:
    """The designs the rule chooses from: the last population of every run, in run order."""

    runs: list[Run]
    task: Task
    F: np.ndarray  # (n, K) objectives f1..fK
    feasible: np.ndarray  # (n,) bool
    run_of: np.ndarray  # (n,) index into runs
    row_of: np.ndarray  # (n,) row in that run's last population

    def design(self, i: int) -> Design:
        run = self.runs[int(self.run_of[i])]
        pop = run.final_population()
        row = int(self.row_of[i])
        return design_from_dict(
            {"mode": run.mode, **{p.name: float(pop[p.name][row]) for p in parameters(run.mode, self.task)}},
            check_bounds=False,
            task=self.task,
        )


def read_runs(run_dirs: Sequence[str | Path]) -> list[Run]:
    """The runs (one task; each with at least one complete generation). Raises RunError (one line)."""
    runs = [read_run(p) for p in run_dirs]
    if not runs:
        raise RunError("give at least one run folder")
    for r in runs[1:]:
        if r.task.without_build() != runs[0].task.without_build():
            raise RunError(
                f"the runs '{runs[0].path}' and '{r.path}' have different tasks ('{runs[0].task.name}' "
                f"and '{r.task.name}'); allowed: runs of one task"
            )
    for r in runs:
        if r.last_population() is None:
            raise RunError(f"the run '{r.path}' has no complete generation yet; allowed: a run with at least one")
    return runs


def make_pool(runs: Sequence[Run]) -> Pool:
    task = runs[0].task
    names = task.objective_names
    F, feas, run_of, row_of = [], [], [], []
    for k, r in enumerate(runs):
        pop = r.final_population()
        n = len(pop["feasible"])
        F.append(np.column_stack([np.asarray(pop[f], dtype=float) for f in names]).reshape(n, len(names)))
        feas.append(np.asarray(pop["feasible"], dtype=bool))
        run_of.append(np.full(n, k))
        row_of.append(np.arange(n))
    return Pool(list(runs), task, np.vstack(F), np.concatenate(feas), np.concatenate(run_of), np.concatenate(row_of))


def check_rule(task: Task, max_sigma: float, weights: Sequence[float] | None) -> tuple[float, tuple[float, ...]]:
    """The rule's settings, checked: a σ limit > 0 (N) and one weight >= 0 per F_A objective, not all
    zero. Raises :class:`PickError` naming the flag (``--max-sigma``, ``--weights``)."""
    fa = task.objectives_of("F_A")
    if not (isinstance(max_sigma, (int, float)) and math.isfinite(max_sigma) and max_sigma > 0):
        raise PickError(f"--max-sigma = {max_sigma!r} is not allowed; it must be a number > 0 (N)")
    w = tuple(float(v) for v in weights) if weights is not None else (1.0,) * len(fa)
    shown = ",".join(f"{v:g}" for v in w)
    if len(w) != len(fa):
        raise PickError(
            f"--weights = {shown} is not allowed; it must be {len(fa)} numbers >= 0, one per F_A "
            f"objective ({', '.join(fa)}), e.g. {','.join('1' for _ in fa)}"
        )
    if not all(math.isfinite(v) and v >= 0 for v in w) or not any(v > 0 for v in w):
        raise PickError(f"--weights = {shown} is not allowed; each must be a number >= 0 and one at least > 0")
    return float(max_sigma), w


def parse_weights(text: str) -> tuple[float, ...]:
    """``"1,1"`` -> (1.0, 1.0); raises :class:`PickError` naming ``--weights``."""
    try:
        w = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise PickError(
            f"--weights = {text!r} is not allowed; it must be numbers >= 0 separated by commas, e.g. 1,1"
        ) from None
    return w


@dataclasses.dataclass(frozen=True)
class Picked:
    index: int  # in the pool
    run: Run
    row: int  # in the run's last population
    design: Design
    objectives: dict[str, float]
    by_rule: bool  # False: no design meets the σ limit; the feasible one with the least weighted sum
    total: float  # the weighted sum of the F_A objectives

    @property
    def label(self) -> str:
        return f"{design_label(self.run)} row {self.row}"


def pick(pool: Pool, max_sigma: float = STD_LIMIT_N, weights: Sequence[float] | None = None) -> Picked | None:
    """The design the rule picks from ``pool`` (``best_row`` with the σ limit ``max_sigma`` and the
    F_A objectives' ``weights``); None when no design is feasible."""
    max_sigma, w = check_rule(pool.task, max_sigma, weights)
    found = best_row(pool.F, pool.feasible, std_limit=max_sigma, task=pool.task, weights=w)
    if found is None:
        return None
    i, by_rule = found
    return Picked(
        index=i,
        run=pool.runs[int(pool.run_of[i])],
        row=int(pool.row_of[i]),
        design=pool.design(i),
        objectives=dict(zip(pool.task.objective_names, map(float, pool.F[i]))),
        by_rule=by_rule,
        total=float(force_sum(pool.F[i : i + 1], pool.task, w)[0]),
    )


def design_label(run: Run) -> str:
    """A run's name on the page and in ``pick``: its mode and seed ("variable, seed 2")."""
    seed = run.config.get("seed")
    return run.mode + (f", seed {seed}" if seed is not None else "")


def bound_flags(design: Design) -> dict[str, str]:
    """The parameters at a bound (within ``BOUND_TOL`` of the range): name -> "lower" or "upper"."""
    out = {}
    for p in design.space:
        v, span = design.values[p.name], p.upper - p.lower
        if span > 0 and v - p.lower <= BOUND_TOL * span:
            out[p.name] = "lower"
        elif span > 0 and p.upper - v <= BOUND_TOL * span:
            out[p.name] = "upper"
    return out


def pick_text(pool: Pool, picked: Picked, max_sigma: float, weights: Sequence[float]) -> str:
    """What ``gripperopt pick`` prints: the rule, the design, its objectives, parameters, grasps."""
    task = pool.task
    fa, sig = task.objectives_of("F_A"), task.objectives_of("sigma")
    wsum = " + ".join(f"{w:g} {f}" for w, f in zip(weights, fa))
    limits = " and ".join(f"{f} < {max_sigma:g} N" for f in sig) or "no σ limit"
    how = (
        f"by the rule ({limits}; least {wsum})"
        if picked.by_rule
        else f"fallback: no feasible design meets {limits}; the feasible one with the least {wsum}"
    )
    lines = [
        f"picked: {picked.label} ({picked.run.path}), {how}",
        "objectives: "
        + ", ".join(f"{task.objective_label(f)} = {v:.4f} N" for f, v in picked.objectives.items())
        + f"; weighted sum {picked.total:.4f} N",
    ]
    pop = picked.run.final_population()
    flags = bound_flags(picked.design)
    lines.append("parameters:")
    for p in picked.design.space:
        flag = f"  at the {flags[p.name]} bound" if p.name in flags else ""
        lines.append(
            f"  {p.name:>4} = {picked.design.values[p.name]:10.4f} {p.unit:<8} [{p.lower:g}, {p.upper:g}]{flag}"
        )
    for g in task.names:
        forces = ", ".join(f"{k} = {float(pop[f'{g}_{k}'][picked.row]):.3f}" for k in SHOWN_FORCES)
        lines.append(
            f"{g}: F_A = {float(pop[f'{g}_F_A'][picked.row]):.4f} N, σ = {float(pop[f'{g}_std'][picked.row]):.4f} N, "
            f"{forces} N"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------- what the page holds


def _num(v) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def schematic_geometry(design: Design) -> dict[str, Any]:
    """The schematic's shapes in mm (x across the palm, z up; rest pose): the palm, per finger the
    phalanges (4 corners each), the joint circles and the tendon polyline (as ``draw.py`` draws them)."""
    from ..sim.builder import PALM_THICKNESS
    from ..sim.design_space import to_si
    from ..sim.geometry import finger_layout, phalanx_corners, phalanx_frames
    from .draw import tendon_path

    lay = finger_layout(to_si(design, None))
    q = (0.0, 0.0, 0.0)
    r = lambda a: np.round(np.asarray(a, dtype=float) * 1e3, 2).tolist()  # noqa: E731
    out: dict[str, Any] = {"palm": [r(lay.palm_half), r(PALM_THICKNESS)], "phalanges": [], "joints": [], "tendons": []}
    for side in (-1, +1):
        out["phalanges"] += [r(c) for c in phalanx_corners(lay, q, side)]
        out["joints"] += [r(o) + [r(rad)] for (o, _, _), rad in zip(phalanx_frames(lay, q, side), lay.radii)]
        out["tendons"].append(r(tendon_path(lay, q, side)))
    return out


def pareto_rows(pop: Columns, task: Task) -> list[int]:
    """Rows of the non-dominated feasible members of a population (finite objectives f1..fK), duplicates
    kept; the run's ``pareto/`` holds the same designs (unless the robust option adds an objective)."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    names = task.objective_names
    F = np.column_stack([np.asarray(pop[f], dtype=float) for f in names])
    ok = np.flatnonzero(np.asarray(pop["feasible"], dtype=bool) & np.all(np.isfinite(F), axis=1))
    if not len(ok):
        return []
    front = NonDominatedSorting().do(F[ok], only_non_dominated_front=True)
    return sorted(int(ok[k]) for k in front)


def precomputed_set(pool: Pool, cap: int) -> list[int]:
    """Pool indices of the designs that get renderings and MJCF, at most ``cap``: the rule's picks
    for σ limits 0.1..1 N and weights (1, 1), (1, 0), (0, 1) first, then the Pareto sets by
    increasing f1 + f2."""
    chosen: list[int] = []
    k = len(pool.task.objectives_of("F_A"))
    weightings = [(1.0,) * k] + [tuple(1.0 if j == i else 0.0 for j in range(k)) for i in range(k)] if k else [()]
    for w in weightings:
        for limit in [STD_LIMIT_N] + [round(0.1 * s, 2) for s in range(1, 11)]:
            found = best_row(pool.F, pool.feasible, std_limit=limit, task=pool.task, weights=w) if k else None
            if found is not None and found[0] not in chosen:
                chosen.append(found[0])
    front = []
    for ri, run in enumerate(pool.runs):
        base = int(np.flatnonzero(pool.run_of == ri)[0])
        front += [base + row for row in pareto_rows(run.final_population(), pool.task)]
    total = force_sum(pool.F, pool.task)
    chosen += [i for i in sorted(front, key=lambda i: total[i]) if i not in chosen]
    return chosen[:cap]


def _jpeg_data_uri(img: np.ndarray) -> str:
    import base64

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(img).save(buf, "JPEG", quality=82)
    return "data:image/jpeg;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _mjcf_text(design: Design, task: Task, grasp: str) -> str:
    from ..sim.builder import export_mjcf

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.xml"
        export_mjcf(design, task.grasp(grasp).object, path)
        return path.read_text()


def _run_data(run: Run, task: Task) -> dict[str, Any]:
    pop = run.final_population()
    params = parameters(run.mode, task)
    cols = [p.name for p in params] + list(task.objective_names) + ["cv"]
    for g in task.names:
        cols += [f"{g}_F_A", f"{g}_norm", f"{g}_std"] + [f"{g}_{k}" for k in SHOWN_FORCES]
    if "robust_share" in pop:
        cols.append("robust_share")
    data: dict[str, list] = {c: [_num(v) for v in pop[c]] for c in cols}
    data["feasible"] = [bool(v) for v in pop["feasible"]]
    data["reason"] = [str(v) for v in pop["reason"]]
    for g in task.names:
        data[f"{g}_feasible"] = [bool(v) for v in pop[f"{g}_feasible"]]
        data[f"{g}_reason"] = [str(v) for v in pop[f"{g}_reason"]]
    return {
        "label": design_label(run),
        "mode": run.mode,
        "seed": run.config.get("seed"),
        "path": str(run.path),
        "generation": run.last_generation,
        "n_gen": run.status.n_gen or run.config.get("n_gen"),
        "finished": run.finished,
        "n": len(pop["feasible"]),
        "params": [{"name": p.name, "unit": p.unit, "lo": p.lower, "hi": p.upper, "doc": p.doc} for p in params],
        "cols": data,
    }


def _evaluations(run: Run, task: Task) -> list[list[float]]:
    """Every feasible evaluation's objectives (rounded to 0.1 mN), for the background of the plots
    (feasible and checked: record.checked_feasible)."""
    out = []
    for g in sorted(run.evaluations):
        c = run.evaluations[g]
        F = np.column_stack([np.asarray(c[f], dtype=float) for f in task.objective_names])
        ok = checked_feasible(c) & np.all(np.isfinite(F), axis=1)
        out += np.round(F[ok], 4).tolist()
    return out


def buildability(pool: Pool, designs: dict[int, Design]) -> dict[str, list]:
    """index -> [can be built as simulated, the first reason it cannot, how many reasons] for every
    feasible design of the pool (fab/buildable.py): a run made with --buildable has it as constraints,
    so its feasible designs can; the others' are simulated again (~7 ms a design)."""
    from ..fab.buildable import simulated_problems
    from ..sim.numerics import run_numerics

    out: dict[str, list] = {}
    task = pool.task
    for i, d in designs.items():
        if not pool.feasible[i]:
            continue
        run = pool.runs[int(pool.run_of[i])]
        if run.task.build is not None:
            out[str(i)] = [True, "", 0]
            continue
        found = simulated_problems(d, task, numerics=run_numerics(run.config.get("physics")))
        out[str(i)] = [not found, found[0].text if found else "", len(found)]
    return out


def closing_speeds(pool: Pool, i: int, design: Design) -> dict[str, dict[str, Any]]:
    """The pool's design ``i`` (``design``) closed again at the other closing speed than its run's,
    against the run's stored answers (evaluate.closing_check: grasp -> agree, fast_F_A, slow_F_A, why,
    closing); ``{}`` for a run with contact friction."""
    from ..sim.evaluate import closing_check
    from ..sim.numerics import run_numerics

    run = pool.runs[int(pool.run_of[i])]
    pop, row = run.final_population(), int(pool.row_of[i])
    held = {
        g: {"F_A": float(pop[f"{g}_F_A"][row]), "feasible": bool(pop[f"{g}_feasible"][row])} for g in pool.task.names
    }
    found = closing_check(design, held, numerics=run_numerics(run.config.get("physics")), task=pool.task)
    return {g: {k: (_num(v) if isinstance(v, float) else v) for k, v in a.items()} for g, a in found.items()}


@dataclasses.dataclass(frozen=True)
class ExplorerResult:
    path: Path
    size_bytes: int
    designs: int  # in the pool
    precomputed: int  # designs with renderings and MJCF
    notes: list[str]


def rule_spec(task: Task) -> dict[str, Any]:
    """What ``RULE_JS`` needs of the task: the objective names, which are σ and which F_A."""
    return {
        "objectives": list(task.objective_names),
        "sigma": list(task.objectives_of("sigma")),
        "force": list(task.objectives_of("F_A")),
        "std_limit": STD_LIMIT_N,
        "fallback": True,
    }


def build_explorer(
    run_dirs: Sequence[str | Path],
    out_path: str | Path,
    *,
    render: bool = True,
    cap: int = RENDER_CAP,
    evaluations: bool = False,
    progress: Callable[[str], None] | None = None,
) -> ExplorerResult:
    """Writes the explorer page of ``run_dirs`` to ``out_path`` (one self-contained HTML file).

    ``render``: renderings of the precomputed designs' grasps (MuJoCo, offscreen; MJCF is always
    included for them); ``cap``: how many designs are precomputed; ``evaluations``: also every feasible
    evaluation of the runs, as a grey background of the objective plots. ``progress`` gets a line
    per rendered design."""
    from plotly.offline import get_plotlyjs

    runs = read_runs(run_dirs)
    if cap < 0:
        raise PickError(f"--cap = {cap} is not allowed; it must be >= 0")
    pool = make_pool(runs)
    task = pool.task
    notes: list[str] = []
    designs = {}
    for i in range(len(pool.F)):
        try:
            designs[i] = pool.design(i)
        except GripperoptError as e:  # a stored row that is no design (should not happen)
            notes.append(f"row {int(pool.row_of[i])} of {runs[int(pool.run_of[i])].path}: {e}")
    schematics = {str(i): schematic_geometry(d) for i, d in designs.items()}
    built = buildability(pool, designs)
    cannot = sum(1 for v in built.values() if not v[0])
    if cannot:
        notes.append(
            f"{cannot} of {len(built)} feasible designs cannot be built as simulated (marked in the panel; "
            "gripperopt fabricate --check says why)"
        )
    pre = [i for i in precomputed_set(pool, cap) if i in designs]
    extra: dict[str, dict[str, Any]] = {}
    for k, i in enumerate(pre):
        d = designs[i]
        run = runs[int(pool.run_of[i])]
        item: dict[str, Any] = {"mjcf": {g: _mjcf_text(d, task, g) for g in task.names}, "render": {}}
        if pool.feasible[i]:
            item["closing"] = closing_speeds(pool, i, d)
        if render:
            from .render import render_grasp

            for g in task.names:
                try:
                    img = render_grasp(
                        d, g, height=RENDER_SIZE[0], width=RENDER_SIZE[1], task=task, physics=run.config.get("physics")
                    )
                    item["render"][g] = _jpeg_data_uri(img)
                except Exception as e:  # noqa: BLE001  (RenderError: no OpenGL; or a grasp that cannot settle)
                    msg = f"rendering skipped: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
                    if msg not in notes:
                        notes.append(msg)
            if progress:
                progress(f"explorer: rendered {k + 1}/{len(pre)} designs")
        extra[str(i)] = item
    data = {
        "title": "Gripper design explorer",
        "runs": [_run_data(r, task) for r in runs],
        "task": {
            "name": task.name,
            "grasps": list(task.names),
            "labels": {f: task.objective_label(f) for f in task.objective_names},
            "contact_keys": {g.name: list(g.contact_keys) for g in task.grasps},
            "force_min": {g.name: g.force_min for g in task.grasps},
        },
        "rule": rule_spec(task),
        "forces": list(SHOWN_FORCES),
        "bound_tol": BOUND_TOL,
        "contact_min": CONTACT_MIN_N,
        "diff_tol": DIFF_TOL,
        "cap": cap,
        "rendered": bool(render),
        "precomputed": extra,
        "schematics": schematics,
        "buildable": built,
        "evaluations": [_evaluations(r, task) for r in runs] if evaluations else None,
        "notes": notes,
    }
    payload = json.dumps(data, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")
    page = (
        _PAGE.replace("%%TITLE%%", html.escape(str(data["title"])))
        .replace("%%STD_LIMIT%%", f"{STD_LIMIT_N:g}")
        .replace("%%PLOTLY%%", get_plotlyjs())
        .replace("%%DATA%%", payload)
        .replace("%%RULE_JS%%", RULE_JS)
        .replace("%%APP_JS%%", _APP_JS)
    )
    out = Path(out_path)
    out.write_text(page, encoding="utf-8")
    return ExplorerResult(
        path=out, size_bytes=out.stat().st_size, designs=len(pool.F), precomputed=len(pre), notes=notes
    )


# ---------------------------------------------------------------- the page

# best_row (opt/record.py) in JavaScript, step for step: the same pool, the same float64 sums in
# the same order, the first of equal sums. F: rows of objectives (null: not finite).
RULE_JS = r"""
function bestRow(F, feasible, spec, stdLimit, weights, fallback) {
  const names = spec.objectives;
  const sig = spec.sigma.map(f => names.indexOf(f));
  const fa = spec.force.map(f => names.indexOf(f));
  if (weights.length !== fa.length) throw new Error("one weight per F_A objective");
  const n = F.length, feas = new Array(n), ok = new Array(n);
  let any = false;
  for (let i = 0; i < n; i++) {
    feas[i] = feasible[i] === true && F[i].every(v => typeof v === "number" && Number.isFinite(v));
    ok[i] = feas[i] && sig.every(j => F[i][j] < stdLimit);
    if (ok[i]) any = true;
  }
  const pool = any ? ok : (fallback ? feas : ok);
  let best = -1, bestTotal = Infinity;
  for (let i = 0; i < n; i++) {
    if (!pool[i]) continue;
    let total = 0.0;
    for (let k = 0; k < fa.length; k++) total = total + weights[k] * F[i][fa[k]];
    if (best < 0 || total < bestTotal) { best = i; bestTotal = total; }
  }
  return best < 0 ? null : {row: best, byRule: any, total: bestTotal};
}
"""

_PAGE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>%%TITLE%%</title>
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; script-src 'unsafe-inline' 'unsafe-eval'; style-src 'unsafe-inline'; img-src data: blob:; font-src data:; connect-src data: blob:">
<style>
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#222;background:#fafafa;font-size:13px}
header{padding:8px 14px;background:#fff;border-bottom:1px solid #ddd}
header h1{font-size:18px;margin:0 0 2px 0} .small{color:#666;font-size:12px}
#controls{display:flex;gap:18px;align-items:center;flex-wrap:wrap;padding:6px 14px;background:#f0f4f8;border-bottom:1px solid #ddd}
#controls label{white-space:nowrap} #controls input[type=number]{width:60px}
#main{display:grid;grid-template-columns:minmax(560px,1fr) 440px;gap:8px;padding:8px}
.card{background:#fff;border:1px solid #ddd;border-radius:4px;padding:6px 8px}
#panel h2,#compare h2,.card h2{font-size:15px;margin:2px 0 6px 0}
table{border-collapse:collapse;font-size:12px} td,th{padding:1px 5px;border-bottom:1px solid #eee;text-align:right}
th{background:#f6f6f6} td.l,th.l{text-align:left}
tr.atbound td{background:#fff3cd} td.diff{background:#ffe0e0;font-weight:600}
.flag{color:#a15c00;font-weight:600} .bad{color:#b00000} .ok{color:#1a7f37}
button{font-size:12px;margin:2px 2px 2px 0} button:disabled{color:#aaa}
#rule-result{font-weight:600} .imgs img{width:200px;max-width:48%;border:1px solid #ccc;margin:2px}
svg.schem{background:#fff;border:1px solid #ddd}
</style></head><body>
<header><h1>%%TITLE%%</h1><div id="provenance" class="small"></div><div id="capnote" class="small"></div></header>
<div id="controls">
 <span><b>Selection rule</b>: among feasible designs with every σ objective &lt;</span>
 <label><input type="range" id="sigma" min="0.01" max="1.5" step="0.01" value="%%STD_LIMIT%%">
 <input type="number" id="sigma-num" min="0.01" step="0.01" value="%%STD_LIMIT%%"> N</label>
 <span id="weights"></span>
 <span id="rule-result"></span>
 <label><input type="checkbox" id="show-infeasible"> show infeasible</label>
 <label id="evals-box" style="display:none"><input type="checkbox" id="show-evals"> every feasible evaluation</label>
</div>
<div id="main">
 <div>
  <div class="card"><h2>Objectives of the last population (Fig. 6), linked: click to pick, hover to find it in every panel, box-select to highlight</h2><div id="pairs"></div></div>
  <div class="card" style="margin-top:8px"><h2>Parallel coordinates of the feasible designs: the objectives (N), then the parameters scaled to their bounds (lower to upper), coloured by the weighted sum of the F_A objectives; drag along an axis to brush (the brushed designs are highlighted in the plots above)</h2>
   <div id="pc-modes"></div><div id="parcoords" style="height:330px"></div></div>
  <div class="card" id="compare" style="margin-top:8px"><h2>Compare pinned designs</h2><div id="compare-body" class="small">Pin two designs (buttons in the panel) to compare them.</div></div>
 </div>
 <div class="card" id="panel"><h2>Picked design</h2><div id="panel-body"></div></div>
</div>
<script>window.explorerLoad = {head: performance.now()};</script>
<script>%%PLOTLY%%</script>
<script>window.explorerLoad.plotly = performance.now();</script>
<script id="explorer-data" type="application/json">%%DATA%%</script>
<script>%%RULE_JS%%</script>
<script>%%APP_JS%%</script>
</body></html>
"""

_APP_JS = r"""
"use strict";
const D = JSON.parse(document.getElementById("explorer-data").textContent);
const OBJ = D.rule.objectives, FA = D.rule.force, SIG = D.rule.sigma, GR = D.task.grasps;
const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"];
// the pool: every run's last population, in run order (as opt/record.py best_row gets it from `gripperopt pick`)
const POOL = [];
D.runs.forEach((r, ri) => { for (let row = 0; row < r.n; row++) POOL.push({run: ri, row: row}); });
const val = (i, c) => { const p = POOL[i], v = D.runs[p.run].cols[c]; return v === undefined ? null : v[p.row]; };
const FMAT = POOL.map((_, i) => OBJ.map(f => val(i, f)));
const FEAS = POOL.map((_, i) => val(i, "feasible"));
const fmt = (v, d) => (v === null || v === undefined || !Number.isFinite(v)) ? "n/a" : v.toFixed(d === undefined ? 4 : d);
const esc = s => String(s).replace(/[&<>"]/g, c => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}[c]));
const label = i => `${D.runs[POOL[i].run].label} row ${POOL[i].row}`;
const state = {current: null, rulePick: null, pins: [null, null], hover: null, selected: null,
               sigma: D.rule.std_limit, weights: FA.map(() => 1.0)};
window.explorer = {data: D, pool: POOL, state: state, bestRow: bestRow,
  rule: (sigma, weights) => bestRow(FMAT, FEAS, D.rule, sigma, weights, D.rule.fallback),
  designJson: i => designJson(i), setRule: (s, w) => setRule(s, w), pick: i => setCurrent(i), pin: (slot, i) => pin(slot, i)};

// ------------------------------------------------ header and controls
document.getElementById("provenance").textContent = "Runs: " + D.runs.map(r =>
  `${r.label} (${r.path}; generation ${r.generation + 1}${r.n_gen ? " of " + r.n_gen : ""}${r.finished ? "" : ", unfinished"}, ${r.n} designs)`).join("; ")
  + ". Pool of the rule and of the plots: the last population of each run.";
const npre = Object.keys(D.precomputed).length;
document.getElementById("capnote").textContent = `Renderings and MJCF scenes are precomputed for ${npre} designs `
  + `(the rule's picks for σ limits 0.1-1 N and the Pareto sets by ${FA.join(" + ")}; cap: ${D.cap} designs per page`
  + (D.rendered ? "" : "; renderings were switched off") + `; outlined in black in the plots). Every design has its parameters, forces, schematic and JSON.`
  + (D.notes.length ? " Notes: " + D.notes.join("; ") : "");
const wspan = document.getElementById("weights");
wspan.innerHTML = "least " + FA.map((f, k) => `<label><input type="number" id="w-${f}" min="0" step="0.1" value="1"> ${f}</label>`).join(" + ");
function readRule() {
  const s = parseFloat(document.getElementById("sigma-num").value);
  const w = FA.map(f => parseFloat(document.getElementById("w-" + f).value));
  return [s, w];
}
function ruleOk(s, w) { return Number.isFinite(s) && s > 0 && w.every(v => Number.isFinite(v) && v >= 0) && w.some(v => v > 0); }
function setRule(s, w) {
  document.getElementById("sigma-num").value = s; document.getElementById("sigma").value = s;
  FA.forEach((f, k) => document.getElementById("w-" + f).value = w[k]);
  applyRule();
}
function computeRule() {  // the rule's pick at the controls' setting: state and text, nothing drawn
  const [s, w] = readRule();
  const out = document.getElementById("rule-result");
  if (!ruleOk(s, w)) { out.textContent = "σ limit must be > 0, weights >= 0 and one > 0"; out.className = "bad"; return false; }
  state.sigma = s; state.weights = w;
  const r = window.explorer.rule(s, w);
  const wsum = FA.map((f, k) => `${w[k]} ${f}`).join(" + ");
  if (r === null) { state.rulePick = null; out.textContent = "rule picks: nothing (no feasible design)"; out.className = "bad"; }
  else {
    state.rulePick = r.row;
    out.textContent = `rule picks: ${label(r.row)}, ${wsum} = ${fmt(r.total)} N` + (r.byRule ? "" : ` (fallback: none has ${SIG.join(", ")} < ${s} N)`);
    out.className = r.byRule ? "" : "bad";
    out.dataset.pick = String(r.row); out.dataset.byRule = String(r.byRule);
  }
  return true;
}
function applyRule() {  // the controls moved: the rule's pick becomes the picked design
  if (!computeRule()) return;
  if (state.rulePick !== null) state.current = state.rulePick;
  updateMarks(["rule pick", "picked"]);
  if (state.current !== null) renderPanel(state.current);
  updateParcoordsColour();
}
document.getElementById("sigma").addEventListener("input", e => { document.getElementById("sigma-num").value = e.target.value; applyRule(); });
document.getElementById("sigma-num").addEventListener("input", e => { document.getElementById("sigma").value = e.target.value; applyRule(); });
FA.forEach(f => document.getElementById("w-" + f).addEventListener("input", applyRule));

// ------------------------------------------------ linked pairwise objective plots (Fig. 6)
const PAIRS = [];
for (let a = 0; a < OBJ.length; a++) for (let b = a + 1; b < OBJ.length; b++) PAIRS.push([a, b]);
const NCOL = Math.min(3, PAIRS.length), NROW = Math.ceil(PAIRS.length / NCOL);
const pairs = document.getElementById("pairs");
pairs.style.height = (NROW * 290 + 30) + "px";  // two rows for the paper's four objectives, more for more grasps
const RUNTRACES = [];  // {trace, run, feasible, ids}
const MARKS = {};  // name -> trace indices (one per panel)
function axisName(p, xy) { return xy + (p === 0 ? "" : String(p + 1)); }
function buildPairs() {
  const traces = [], layout = {margin: {l: 50, r: 10, t: 30, b: 40}, hovermode: "closest", dragmode: "select",
    showlegend: true, legend: {orientation: "h", x: 0, y: 1.0, yanchor: "bottom"}, uirevision: "keep"};
  PAIRS.forEach(([a, b], p) => {
    const c = p % NCOL, rw = Math.floor(p / NCOL), gap = 0.07;
    layout[axisName(p, "xaxis")] = {domain: [c / NCOL + gap * 0.6, (c + 1) / NCOL - gap * 0.2], anchor: axisName(p, "y"),
      title: {text: D.task.labels[OBJ[a]] + " (N)", font: {size: 11}, standoff: 2}, zeroline: false};
    layout[axisName(p, "yaxis")] = {domain: [1 - (rw + 1) / NROW + gap, 1 - rw / NROW - 0.01], anchor: axisName(p, "x"),
      title: {text: D.task.labels[OBJ[b]] + " (N)", font: {size: 11}, standoff: 2}, zeroline: false};
  });
  if (D.evaluations) PAIRS.forEach(([a, b], p) => {
    const E = [].concat(...D.evaluations);
    traces.push({type: "scattergl", mode: "markers", x: E.map(e => e[a]), y: E.map(e => e[b]), hoverinfo: "skip",
      marker: {size: 3, color: "rgba(120,120,120,0.25)"}, name: "every feasible evaluation", legendgroup: "evals",
      showlegend: p === 0, visible: false, xaxis: axisName(p, "x"), yaxis: axisName(p, "y"), meta: "evals"});
  });
  D.runs.forEach((r, ri) => [true, false].forEach(feas => {
    const ids = POOL.map((_, i) => i).filter(i => POOL[i].run === ri && (val(i, "feasible") === true) === feas
      && FMAT[i].every(v => v !== null));
    PAIRS.forEach(([a, b], p) => {
      RUNTRACES.push({trace: traces.length, run: ri, feasible: feas, ids: ids});
      traces.push({type: "scatter", mode: "markers", x: ids.map(i => FMAT[i][a]), y: ids.map(i => FMAT[i][b]),
        customdata: ids, name: r.label + (feas ? "" : " (infeasible)"), legendgroup: r.label + feas,
        showlegend: p === 0, visible: feas ? true : false, xaxis: axisName(p, "x"), yaxis: axisName(p, "y"),
        marker: {size: 7, color: COLORS[ri % COLORS.length], symbol: feas ? "circle" : "x-thin-open", opacity: 0.8,
                 line: {width: ids.map(i => D.precomputed[String(i)] ? 1.5 : 0), color: "#000"}},
        selected: {marker: {opacity: 1}}, unselected: {marker: {opacity: 0.15}},
        hovertemplate: "%{customdata}: " + OBJ[a] + " %{x:.3f}, " + OBJ[b] + " %{y:.3f}<extra>" + esc(r.label) + "</extra>"});
    });
  }));
  const mk = (name, marker) => { MARKS[name] = [];
    PAIRS.forEach((_, p) => { MARKS[name].push(traces.length);
      const xy = markXY(name, p);
      traces.push({type: "scatter", mode: "markers", x: xy[0], y: xy[1], name: name, showlegend: p === 0 && name !== "hover",
        legendgroup: name, hoverinfo: "skip", xaxis: axisName(p, "x"), yaxis: axisName(p, "y"), marker: marker}); }); };
  mk("rule pick", {size: 16, symbol: "star", color: "gold", line: {color: "black", width: 1}});
  mk("picked", {size: 18, symbol: "circle-open", color: "black", line: {width: 2.5}});
  mk("pin A", {size: 14, symbol: "square-open", color: "#0050d0", line: {width: 2.5}});
  mk("pin B", {size: 14, symbol: "diamond-open", color: "#e07000", line: {width: 2.5}});
  mk("hover", {size: 22, symbol: "circle-open", color: "#ff00ff", line: {width: 2}});
  Plotly.newPlot(pairs, traces, layout, {displaylogo: false, responsive: true});
  pairs.on("plotly_click", e => { const pt = e.points.find(q => q.customdata !== undefined); if (pt) setCurrent(pt.customdata); });
  pairs.on("plotly_hover", e => { const pt = e.points.find(q => q.customdata !== undefined); state.hover = pt ? pt.customdata : null; updateMarks(["hover"]); });
  pairs.on("plotly_unhover", () => { state.hover = null; updateMarks(["hover"]); });
  pairs.on("plotly_selected", e => { setSelection(e && e.points.length ? e.points.filter(q => q.customdata !== undefined).map(q => q.customdata) : null); });
  pairs.on("plotly_deselect", () => setSelection(null));
}
function markXY(name, p) {
  const i = {"rule pick": state.rulePick, "picked": state.current, "pin A": state.pins[0], "pin B": state.pins[1], "hover": state.hover}[name];
  const [a, b] = PAIRS[p];
  return i === null ? [[], []] : [[FMAT[i][a]], [FMAT[i][b]]];
}
function updateMarks(names) {
  const xs = [], ys = [], tr = [];
  names.forEach(n => PAIRS.forEach((_, p) => { const xy = markXY(n, p); tr.push(MARKS[n][p]); xs.push(xy[0]); ys.push(xy[1]); }));
  Plotly.restyle(pairs, {x: xs, y: ys}, tr);
}
function setSelection(ids) {
  state.selected = ids === null ? null : new Set(ids);
  const sel = RUNTRACES.map(t => state.selected === null ? null : t.ids.map((id, k) => state.selected.has(id) ? k : -1).filter(k => k >= 0));
  Plotly.restyle(pairs, {selectedpoints: sel}, RUNTRACES.map(t => t.trace));
}
document.getElementById("show-infeasible").addEventListener("change", e => {
  const tr = RUNTRACES.filter(t => !t.feasible).map(t => t.trace);
  Plotly.restyle(pairs, {visible: e.target.checked}, tr);
});
if (D.evaluations) {
  document.getElementById("evals-box").style.display = "";
  document.getElementById("show-evals").addEventListener("change", e => {
    const tr = pairs.data.map((t, k) => t.meta === "evals" ? k : -1).filter(k => k >= 0);
    Plotly.restyle(pairs, {visible: e.target.checked}, tr);
  });
}

// ------------------------------------------------ parallel coordinates (one per mode)
const MODES = [...new Set(D.runs.map(r => r.mode))];
let pcMode = MODES[0], pcIds = [];
function weightedSum(i) { let t = 0.0; FA.forEach((f, k) => { t = t + state.weights[k] * FMAT[i][OBJ.indexOf(f)]; }); return t; }
function buildParcoords() {
  const pc = document.getElementById("parcoords");
  const runsOfMode = D.runs.map((r, ri) => r.mode === pcMode ? ri : -1).filter(ri => ri >= 0);
  const params = D.runs[runsOfMode[0]].params;
  pcIds = POOL.map((_, i) => i).filter(i => runsOfMode.includes(POOL[i].run) && val(i, "feasible") === true
    && FMAT[i].every(v => v !== null));
  const objDims = OBJ.map((f, k) => ({label: f + " (N)", tickformat: ".3~g", values: pcIds.map(i => FMAT[i][k])}));
  const dims = objDims.concat(params.filter(p => p.hi > p.lo).map(p => ({label: p.name + (p.unit ? ` (${p.unit})` : ""), range: [0, 1],
    tickvals: [0, 0.5, 1], ticktext: [String(p.lo), "", String(p.hi)],
    values: pcIds.map(i => (val(i, p.name) - p.lo) / (p.hi - p.lo))})));
  const sums = pcIds.map(weightedSum);
  Plotly.react(pc, [{type: "parcoords", dimensions: dims, labelangle: -30, labelfont: {size: 10}, tickfont: {size: 9},
    line: {color: sums, colorscale: "Viridis", reversescale: true, showscale: true,
           colorbar: {title: {text: FA.join("+") + " (N)", side: "right"}, thickness: 12}}}],
    {margin: {l: 40, r: 60, t: 60, b: 20}}, {displaylogo: false, responsive: true});
  pc.removeAllListeners && pc.removeAllListeners("plotly_restyle");
  pc.on("plotly_restyle", () => {
    const ds = pc.data[0].dimensions; let any = false;
    const keep = pcIds.filter((i, k) => ds.every(d => { const cr = d.constraintrange; if (!cr) return true; any = true;
      const rs = Array.isArray(cr[0]) ? cr : [cr]; return rs.some(([lo, hi]) => d.values[k] >= lo && d.values[k] <= hi); }));
    setSelection(any ? keep : null);
  });
}
function updateParcoordsColour() {
  const pc = document.getElementById("parcoords");
  if (pcBuilt && pc.data) Plotly.restyle(pc, {"line.color": [pcIds.map(weightedSum)]}, [0]);
}
document.getElementById("pc-modes").innerHTML = MODES.length > 1 ? "mode: " + MODES.map(m =>
  `<label><input type="radio" name="pcmode" value="${m}" ${m === pcMode ? "checked" : ""}> ${m}</label>`).join(" ") : "";
document.querySelectorAll("input[name=pcmode]").forEach(el => el.addEventListener("change", e => { pcMode = e.target.value; if (pcBuilt) buildParcoords(); }));

// ------------------------------------------------ schematic (to scale, rest pose, mm)
function schematicSvg(items, w, h) {
  // items: [{id, stroke (null: the schematic's own colours)}]
  let x0 = Infinity, x1 = -Infinity, z0 = Infinity, z1 = -Infinity;
  const grow = (x, z) => { x0 = Math.min(x0, x); x1 = Math.max(x1, x); z0 = Math.min(z0, z); z1 = Math.max(z1, z); };
  items.forEach(it => { const g = D.schematics[it.id]; if (!g) return; grow(-g.palm[0], -g.palm[1]); grow(g.palm[0], 0);
    g.phalanges.forEach(ph => ph.forEach(([x, z]) => grow(x, z))); g.tendons.forEach(t => t.forEach(([x, z]) => grow(x, z)));
    g.joints.forEach(([x, z, r]) => { grow(x - r, z - r); grow(x + r, z + r); }); });
  if (!Number.isFinite(x0)) return "<i>no schematic</i>";
  const pad = 5; x0 -= pad; x1 += pad; z0 -= pad; z1 += pad;
  const T = (x, z) => `${(x - x0).toFixed(2)},${(z1 - z).toFixed(2)}`;
  let s = `<svg class="schem" width="${w}" height="${h}" viewBox="0 0 ${(x1 - x0).toFixed(2)} ${(z1 - z0).toFixed(2)}" preserveAspectRatio="xMidYMid meet">`;
  const sw = Math.max(x1 - x0, z1 - z0) / 300;
  items.forEach(it => { const g = D.schematics[it.id]; if (!g) return;
    const col = (own) => it.stroke || own, op = it.stroke ? 0.85 : 1;
    s += `<g data-design="${it.id}" opacity="${op}">`;
    s += `<polygon points="${[[-g.palm[0], 0], [g.palm[0], 0], [g.palm[0], -g.palm[1]], [-g.palm[0], -g.palm[1]]].map(([x, z]) => T(x, z)).join(" ")}" fill="${it.stroke ? "none" : "#8c8c8c"}" fill-opacity="0.5" stroke="${col("#000")}" stroke-width="${sw}"/>`;
    g.phalanges.forEach(ph => { s += `<polygon points="${ph.map(([x, z]) => T(x, z)).join(" ")}" fill="none" stroke="${col("#d62728")}" stroke-width="${2 * sw}"/>`; });
    g.joints.forEach(([x, z, r]) => { const [px, pz] = T(x, z).split(","); s += `<circle cx="${px}" cy="${pz}" r="${r}" fill="none" stroke="${col("#e377c2")}" stroke-width="${1.5 * sw}"/>`; });
    g.tendons.forEach(t => { s += `<polyline points="${t.map(([x, z]) => T(x, z)).join(" ")}" fill="none" stroke="${col("#2ca02c")}" stroke-width="${1.3 * sw}" stroke-dasharray="${it.stroke ? 2 * sw : 0}"/>`; });
    s += "</g>"; });
  // 10 mm scale bar
  s += `<line x1="${2}" y1="${(z1 - z0 - 2).toFixed(2)}" x2="${12}" y2="${(z1 - z0 - 2).toFixed(2)}" stroke="#000" stroke-width="${3 * sw}"/>`;
  s += `<text x="2" y="${(z1 - z0 - 3.5).toFixed(2)}" font-size="${(x1 - x0) / 30}">10 mm</text></svg>`;
  return s;
}

// ------------------------------------------------ the picked design's panel
function designOf(i) { const r = D.runs[POOL[i].run]; const d = {mode: r.mode}; r.params.forEach(p => d[p.name] = val(i, p.name)); return d; }
function designJson(i) { return JSON.stringify(designOf(i), null, 2) + "\n"; }
function boundFlag(p, v) { const span = p.hi - p.lo; if (span > 0 && v - p.lo <= D.bound_tol * span) return "lower";
  if (span > 0 && p.hi - v <= D.bound_tol * span) return "upper"; return ""; }
function contactSet(i, g) { return D.forces.filter(k => { const v = val(i, `${g}_${k}`); return v !== null && v > D.contact_min; }); }
function download(name, text, type) {
  const a = document.createElement("a"); a.href = URL.createObjectURL(new Blob([text], {type: type})); a.download = name;
  document.body.appendChild(a); a.click(); setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 0);
}
function slug(i) { return D.runs[POOL[i].run].label.replace(/[^a-z0-9]+/gi, "_") + "_row" + POOL[i].row; }
function setCurrent(i) { state.current = i; updateMarks(["picked"]); renderPanel(i); }
function renderPanel(i) {
  const r = D.runs[POOL[i].run], row = POOL[i].row, pre = D.precomputed[String(i)];
  const feas = val(i, "feasible");
  let h = `<div id="pick-id" data-index="${i}" data-run="${POOL[i].run}" data-row="${row}"><b>${esc(label(i))}</b> `
    + (feas ? `<span class="ok">feasible</span>` : `<span class="bad">infeasible: ${esc(val(i, "reason"))}</span>`)
    + (state.rulePick === i ? ` &nbsp;<span>★ the rule's pick</span>` : "")
    + (D.buildable[String(i)] ? (D.buildable[String(i)][0] ? ` &nbsp;<span class="ok" id="pick-buildable">buildable</span>`
       : ` &nbsp;<span class="bad" id="pick-buildable" title="${esc(D.buildable[String(i)][1])}">cannot be built as simulated: `
         + `${esc(D.buildable[String(i)][1])}${D.buildable[String(i)][2] > 1 ? ` (+${D.buildable[String(i)][2] - 1} more)` : ""}</span>`) : "")
    + "</div>";
  h += `<div><button id="pin-a">pin as A</button><button id="pin-b">pin as B</button>`
    + `<button id="dl-json">download design JSON</button>`
    + GR.map(g => `<button class="dl-mjcf" data-grasp="${g}" ${pre ? "" : "disabled"}>MJCF (${esc(g)})</button>`).join("")
    + (pre ? "" : `<div class="small">MJCF and renderings are precomputed for ${npre} designs only; for this one: gripperopt export-mjcf on the JSON</div>`) + "</div>";
  h += "<table><tr><th class='l'>objective</th><th>value (N)</th></tr>" + OBJ.map(f =>
    `<tr><td class="l">${esc(D.task.labels[f])}</td><td id="pick-${f}" data-value="${val(i, f)}">${fmt(val(i, f))}</td></tr>`).join("")
    + `<tr><td class="l">weighted sum ${FA.map((f, k) => state.weights[k] + " " + f).join(" + ")}</td><td>${fmt(weightedSum(i))}</td></tr>`
    + (r.cols.robust_share ? `<tr><td class="l">robustness: feasible share</td><td>${fmt(val(i, "robust_share"), 2)}</td></tr>` : "")
    + `<tr><td class="l">constraint violation cv</td><td>${fmt(val(i, "cv"), 4)}</td></tr></table>`;
  h += "<h3 style='font-size:13px;margin:6px 0 2px'>Grasps (forces in N)</h3><table><tr><th class='l'>grasp</th><th>F_A</th>"
    + D.forces.map(k => `<th>${k}</th>`).join("") + "<th>σ</th><th>|F|</th></tr>";
  GR.forEach(g => {
    h += `<tr><td class="l">${esc(g)}${val(i, g + "_feasible") ? "" : ` <span class="bad" title="${esc(val(i, g + "_reason"))}">✗</span>`}</td>`
      + `<td id="pick-${g}-F_A" data-value="${val(i, g + "_F_A")}">${fmt(val(i, g + "_F_A"))}</td>`
      + D.forces.map(k => `<td id="pick-${g}-${k}" data-value="${val(i, g + "_" + k)}">${fmt(val(i, g + "_" + k))}</td>`).join("")
      + `<td id="pick-${g}-std" data-value="${val(i, g + "_std")}">${fmt(val(i, g + "_std"))}</td><td>${fmt(val(i, g + "_norm"))}</td>`
      + "</tr>";
  });
  h += "</table><div class='small'>" + GR.map(g => `contact set, ${esc(g)}: <span id="pick-${g}-contacts">{${contactSet(i, g).join(", ")}}</span>`
    + ` (constrained: ${D.task.contact_keys[g].join(", ")} >= ${D.task.force_min[g]} N)`).join("<br>") + "</div>";
  h += "<div class='small' id='pick-closing'>" + (pre && pre.closing ? GR.filter(g => pre.closing[g]).map(g => {
      const a = pre.closing[g], fa = v => v === null ? "not held" : fmt(v) + " N";
      return `closing speeds, ${esc(g)}: fast ${fa(a.fast_F_A)}, slow ${fa(a.slow_F_A)}: `
        + (a.agree ? `<span class="ok">the same</span>` : `<span class="bad">not the same (${esc(a.why)})</span>`);
    }).join("<br>") : `closing speeds: checked for the feasible precomputed designs only`) + "</div>";
  h += "<h3 style='font-size:13px;margin:6px 0 2px'>Renderings of the settled grasps (" + GR.map(esc).join(", ") + ") and the schematic (to scale, rest pose)</h3>";
  h += `<div class="imgs">` + (pre && Object.keys(pre.render).length ? GR.map(g => pre.render[g] ?
    `<img alt="${esc(g)}" title="settled grasp: ${esc(g)}" src="${pre.render[g]}">` : "").join("") :
    `<span class="small">no rendering for this design (precomputed for ${npre} designs${D.rendered ? "" : "; renderings off"})</span>`) + "</div>";
  h += schematicSvg([{id: String(i), stroke: null}], 410, 210);
  h += "<h3 style='font-size:13px;margin:6px 0 2px'>Parameters</h3><table><tr><th class='l'>name</th><th>value</th><th class='l'>unit</th><th>bounds</th><th class='l'></th></tr>";
  r.params.forEach(p => { const v = val(i, p.name), fl = boundFlag(p, v);
    h += `<tr class="${fl ? "atbound" : ""}" title="${esc(p.doc)}"><td class="l">${p.name}</td><td id="pick-p-${p.name}">${fmt(v, 3)}</td>`
      + `<td class="l">${esc(p.unit)}</td><td>[${p.lo}, ${p.hi}]</td><td class="l flag">${fl ? "at " + fl + " bound" : ""}</td></tr>`; });
  h += "</table>";
  document.getElementById("panel-body").innerHTML = h;
  document.getElementById("pin-a").onclick = () => pin(0, i);
  document.getElementById("pin-b").onclick = () => pin(1, i);
  document.getElementById("dl-json").onclick = () => download(slug(i) + ".json", designJson(i), "application/json");
  document.querySelectorAll(".dl-mjcf").forEach(b => b.onclick = () => download(slug(i) + "_" + b.dataset.grasp + ".xml", pre.mjcf[b.dataset.grasp], "application/xml"));
}

// ------------------------------------------------ compare two pinned designs
function pin(slot, i) { state.pins[slot] = i; updateMarks(["pin A", "pin B"]); renderCompare(); }
function renderCompare() {
  const [a, b] = state.pins, body = document.getElementById("compare-body");
  if (a === null || b === null) { body.innerHTML = `Pinned: A = ${a === null ? "none" : esc(label(a))}, B = ${b === null ? "none" : esc(label(b))}. Pin two designs to compare them.`; return; }
  const rel = (x, y, span) => { if (x === null || y === null) return x !== y; const s = span || Math.max(Math.abs(x), Math.abs(y)); return s > 0 && Math.abs(x - y) / s > D.diff_tol; };
  const row = (name, x, y, span, d, id) => { const diff = rel(x, y, span);
    return `<tr><td class="l">${esc(name)}</td><td>${fmt(x, d)}</td><td>${fmt(y, d)}</td><td class="${diff ? "diff" : ""}" ${id ? `id="${id}"` : ""}>${x === null || y === null ? "" : fmt(y - x, d)}</td></tr>`; };
  let h = `<table id="compare-table"><tr><th class="l"></th><th style="color:#0050d0">A: ${esc(label(a))}</th><th style="color:#e07000">B: ${esc(label(b))}</th><th>B − A</th></tr>`;
  OBJ.forEach(f => h += row(D.task.labels[f] + " (N)", val(a, f), val(b, f), 0, 4, "cmp-" + f));
  GR.forEach(g => ["F_A", ...D.forces, "std"].forEach(k => h += row(`${g} ${k === "std" ? "σ" : k} (N)`, val(a, g + "_" + k), val(b, g + "_" + k), 0, 3)));
  const pa = D.runs[POOL[a].run].params, pb = D.runs[POOL[b].run].params;
  const names = [...new Set([...pa.map(p => p.name), ...pb.map(p => p.name)])];
  names.forEach(n => { const p = pa.find(q => q.name === n) || pb.find(q => q.name === n);
    h += row(`${n} (${p.unit})`, pa.some(q => q.name === n) ? val(a, n) : null, pb.some(q => q.name === n) ? val(b, n) : null, p.hi - p.lo, 3, "cmp-p-" + n); });
  h += "</table>";
  const imgs = s => { const pre = D.precomputed[String(s)]; return pre && Object.keys(pre.render).length ? GR.map(g => pre.render[g] ? `<img src="${pre.render[g]}" alt="${esc(g)}">` : "").join("") : "<span class='small'>no rendering</span>"; };
  body.innerHTML = `<div style="display:flex;gap:12px;flex-wrap:wrap"><div>${h}<div class="small">highlighted: differences above ${100 * D.diff_tol} % of the parameter's range (or of the larger value)</div></div>`
    + `<div><div id="compare-schematic">${schematicSvg([{id: String(a), stroke: "#0050d0"}, {id: String(b), stroke: "#e07000"}], 340, 250)}</div>`
    + `<div class="small">overlaid: <span style="color:#0050d0">A</span> and <span style="color:#e07000">B</span>, to scale</div>`
    + `<div class="imgs">A: ${imgs(a)}<br>B: ${imgs(b)}</div></div></div>`;
}

const T = Object.assign({start: performance.now()}, window.explorerLoad);
computeRule(); state.current = state.rulePick;  // the first view: the rule's pick at its defaults, drawn with the plots
buildPairs(); T.pairs = performance.now();
// the parallel coordinates (WebGL) are drawn when they first scroll into view, so that the first view opens fast
let pcBuilt = false;
const buildPcOnce = () => { if (!pcBuilt) { pcBuilt = true; buildParcoords(); T.parcoords = performance.now(); } };
if ("IntersectionObserver" in window) {
  new IntersectionObserver((es, ob) => { if (es.some(e => e.isIntersecting)) { ob.disconnect(); buildPcOnce(); } })
    .observe(document.getElementById("parcoords"));
} else buildPcOnce();
window.explorer.buildParcoords = buildPcOnce;
if (state.current !== null) renderPanel(state.current);
else document.getElementById("panel-body").textContent = "No feasible design in the runs' last populations.";
renderCompare(); T.done = performance.now();
window.explorerTimings = T;
window.explorerReady = true;
"""
