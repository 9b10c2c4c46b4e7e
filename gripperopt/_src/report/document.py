"""The report of one or more stored runs: figures, tables, schematics and renderings,
written as ``report.html`` (self-contained, images base64-embedded) and
``report.md`` (images under ``figures/``), with the tables also as CSV.

Everything comes from the run folders; the only simulations are the renderings
of the best designs (skipped with ``render=False``), their robustness under
seeded perturbations (``robustness_samples`` per design; 0 skips it), their
printed parts against the grasped objects, and their grasps closed at the other
closing speed (``evaluate.closing_check``; issue 33).
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as _dt
import html
import json
from pathlib import Path
from typing import Sequence

from . import figures, tables
from ..sim.numerics import RUN_SETTINGS, physics_option, run_numerics
from ..sim.presets import PAPER_MEAN_F2_REDUCTION_PCT, PAPER_REPORTED
from ..opt.selection import rule_text
from ..sim.shapes import perturbed_sizes, shape_of
from ..sim.task import Task, is_paper
from ..sim.design_space import MODES
from ..errors import GripperoptError
from ..opt.store import Run, RunError, read_run
from .summary import (
    QUESTION,
    answer_summary,
    best_grasps,
    best_member,
    grasp_stats,
    parameter_stats,
    reductions,
    seed_comparison,
)
from ..versions import machine_drift, version_drift


@dataclasses.dataclass
class Figure:
    name: str  # file stem under figures/
    caption: str
    png: bytes


@dataclasses.dataclass
class ReportResult:
    html_path: Path
    md_path: Path
    figures: list[Figure]
    notes: list[str]  # every note of the report's Notes section but the warnings
    warnings: list[str] = dataclasses.field(default_factory=list)  # runs made under other versions or machines


def _robust_text(table: dict) -> str:
    from ..opt.robust import check_robust

    try:
        return check_robust(table).describe()
    except GripperoptError:
        return str(table)


def _polish_row(c: dict) -> list[tuple[str, str]]:
    """The polish after the generations (opt/polish.py), a row only when it was on: its
    evaluations are stored as the generations after the asked ones."""
    alg = c.get("algorithm") or {}
    if not alg.get("polish_evaluations"):
        return []
    return [
        (
            "polish",
            f"CMA-ES from the rule's pick, {alg['polish_evaluations']} evaluations after generation "
            f"{int(c.get('n_gen', 0)) - 1} (stored as the generations after it), sigma "
            f"{alg.get('polish_sigma', 0.03):g}, {alg.get('polish_restarts', 0)} restarts",
        )
    ]


def _run_settings(run: Run) -> list[tuple[str, str]]:
    c, s = run.config, run.status
    elapsed = s.elapsed_s
    rows = [
        ("folder", str(run.path)),
        ("mode", run.mode),
        ("preset", str(c.get("preset", "-"))),
        ("population size", str(c.get("pop_size", s.pop_size if s.pop_size is not None else "-"))),
        ("generations asked", str(c.get("n_gen", s.n_gen if s.n_gen is not None else "-"))),
        ("seed", str(c.get("seed", "-"))),
        *_polish_row(c),
        ("task", run.task.summary()),
        ("created", str(c.get("created", "-"))),
        ("progress", run.progress_text()),
        ("run time", f"{float(elapsed):.1f} s ({float(elapsed) / 3600:.2f} h)" if elapsed is not None else "-"),
        ("last update", str(s.updated if s.updated is not None else "-")),
    ]
    versions = c.get("versions", {})
    if isinstance(versions, dict):
        rows += [(f"version of {k}", str(v)) for k, v in versions.items()]
    machine = c.get("machine", {})
    if isinstance(machine, dict):  # what decides the last bits besides the versions
        rows += [(f"machine: {k}", str(v)) for k, v in machine.items()]
    physics = c.get("physics", {})
    if isinstance(physics, dict):  # |F|'s definition, spring torque limit, tendon friction
        rows += [
            (f"physics: {k}", physics_option(k).words(v) if k in RUN_SETTINGS else str(v)) for k, v in physics.items()
        ]
    alg = c.get("algorithm")
    if isinstance(alg, dict):  # the GA's settings, as the run ran (store.read_config)
        rows += [(f"algorithm: {k}", str(v)) for k, v in alg.items()]
    robust = c.get("robustness")
    if isinstance(robust, dict):  # the robust-design option, when on (opt/robust.py)
        rows.append(("robust designs", _robust_text(robust)))
    rows.append(
        (
            "buildable designs",
            run.task.build.summary()
            if run.task.build is not None
            else "not asked (--buildable: no printed part in an object, catalogue springs)",
        )
    )
    # any other scalar settings of config.toml
    shown = {"preset", "pop_size", "n_gen", "seed", "created", "versions", "machine", "mode", "task"}
    rows += [(k, str(v)) for k, v in c.items() if k not in shown and not isinstance(v, (dict, list))]
    return rows


ROBUSTNESS_SAMPLES = 20  # per best design, in a report


def build_report(
    run_dirs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    render: bool = True,
    robustness_samples: int = ROBUSTNESS_SAMPLES,
) -> ReportResult:
    """Writes the report of ``run_dirs`` into ``out_dir``; raises RunError (one line) for a non-run folder.

    The simulations the report needs (the best designs' robustness and renderings) run once, first
    (:func:`_simulate`); then the report is a sequence of sections, each a function of the runs' data
    and those results (:class:`_Context`) that writes into the one document (:class:`_Doc`, Markdown
    and HTML together); the summary is written last, from what the sections found, and put first."""
    runs = [read_run(p) for p in run_dirs]
    if not runs:
        raise RunError("give at least one run folder")
    task = runs[0].task
    for r in runs[1:]:
        if r.task.without_build() != task.without_build():
            raise RunError(
                f"the runs '{runs[0].path}' and '{r.path}' have different tasks ('{task.name}' and "
                f"'{r.task.name}'); allowed: runs of one task in one report"
            )
    limits, total = rule_text(task)
    labels = _unique_labels(runs)
    sim = _simulate(runs, task, labels, render=render, robustness_samples=robustness_samples)
    doc = _Doc(Path(out_dir), runs)
    c = _Context(
        runs=runs,
        task=task,
        labels=labels,
        objectives=task.objective_names,
        limits=limits,
        total=total,
        robustness_samples=robustness_samples,
        sim=sim,
    )
    for section in (
        _preamble,
        _figures_section,
        _best_designs_section,
        _robustness_section,
        _comparison_sections,
        _parameters_section,
        _drawings_section,
        _appendix_and_summary,
    ):
        section(doc, c)
    return doc.write()


@dataclasses.dataclass(frozen=True)
class _Rendered:
    """One rendering of a best design's grasp, or why there is none."""

    obj: str
    result: object | None  # render.render_grasp_annotated's result; None where it could not be made
    error: str = ""  # the first line of why not


@dataclasses.dataclass(frozen=True)
class _Simulated:
    """What the report derives or simulates once, before its sections (keys: id(run))."""

    with_pop: list  # the runs with a stored generation
    bests: dict  # -> its best member (or None)
    stored: dict  # -> the best member's grasps as the run stored them (summary.best_grasps)
    robust: dict  # -> the best member's RobustnessResult (robustness_samples > 0)
    renders: dict  # -> the best member's renderings, enveloping grasps first (render)
    buildable: dict = dataclasses.field(default_factory=dict)  # -> why the best member cannot be built ([]: it can)
    # -> the best member's grasps at the other closing speed (evaluate.closing_check)
    closing: dict = dataclasses.field(default_factory=dict)

    @property
    def robust_shares(self) -> dict:
        """-> the best member's feasible share under perturbation."""
        return {k: float(res.summary()["feasible_share"]) for k, res in self.robust.items()}


def _simulate(runs, task, labels, *, render: bool, robustness_samples: int) -> _Simulated:
    """The best member of each run, its stored grasps, and the simulations of it the report shows:
    robustness under seeded perturbations and the settled grasps rendered; each once."""
    with_pop = [r for r in runs if r.population]
    bests, stored, robust, renders, built, closing = {}, {}, {}, {}, {}, {}
    from ..sim.evaluate import closing_check

    if robustness_samples > 0:
        from ..sim.robustness import Perturbation, robustness
    from ..fab.buildable import simulated_problems

    for r in with_pop:
        b = best_member(r.final_population(), r.mode, task=task)
        bests[id(r)] = b
        if b is None:
            continue
        stored[id(r)] = best_grasps(r.final_population(), b, task)
        num = run_numerics(r.config.get("physics"))
        st = r.task.build.settings if r.task.build is not None else None  # None: the default settings
        found = simulated_problems(b.design, task, numerics=num, settings=st)
        built[id(r)] = [p.text for p in found]
        closing[id(r)] = closing_check(b.design, stored[id(r)], numerics=num, task=task)
        if robustness_samples > 0:
            robust[id(r)] = robustness(
                b.design, samples=robustness_samples, seed=0, perturbation=Perturbation(), numerics=num, task=task
            )
        if render:
            renders[id(r)] = [_render(r, b, g.name, task, labels) for g in task.by_type]  # enveloping first
    return _Simulated(
        with_pop=with_pop, bests=bests, stored=stored, robust=robust, renders=renders, buildable=built, closing=closing
    )


def _render(r, b, obj: str, task, labels) -> _Rendered:
    try:
        from .render import render_grasp_annotated

        rd = render_grasp_annotated(
            b.design, obj, title=f"best design, {labels[id(r)]}", task=task, physics=r.config.get("physics")
        )
    except Exception as e:  # RenderError, or a design the simulator cannot settle
        return _Rendered(obj, None, str(e).splitlines()[0])
    return _Rendered(obj, rd)


@dataclasses.dataclass
class _Context:
    """What the sections share: the runs, their task and labels, the simulations' results
    (:class:`_Simulated`), and where the summary goes."""

    runs: list
    task: Task
    labels: dict
    objectives: tuple
    limits: str
    total: str
    robustness_samples: int
    sim: _Simulated
    summary_at: tuple = (0, 0)  # where the summary goes (md, hb positions), set by _preamble


class _Doc:
    """The report being written: Markdown lines and HTML parts side by side, its figures (also
    written under figures/), its tables (also as CSV under tables/) and its notes."""

    def __init__(self, out: Path, runs) -> None:
        self.out = out
        (out / "figures").mkdir(parents=True, exist_ok=True)
        (out / "tables").mkdir(parents=True, exist_ok=True)
        self.figs: list[Figure] = []
        self.notes: list[str] = []
        self.warnings: list[str] = []  # listed first under Notes; the command line prints them as warnings
        generated = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
        provenance = f"Generated {generated} from {len(runs)} run(s): " + ", ".join(str(r.path) for r in runs) + "."
        self.md: list[str] = ["# Gripper design optimisation report", "", provenance, ""]
        self.hb: list[str] = [f'<p class="provenance">{html.escape(provenance)}</p>']  # html body parts

    def section(self, title):
        self.md.extend([f"## {title}", ""])
        self.hb.append(f"<h2>{html.escape(title)}</h2>")

    def para(self, text):
        self.md.extend([text, ""])
        self.hb.append(f"<p>{html.escape(text)}</p>")

    def table(self, t, csv_name=None):
        self.md.append(tables.to_markdown(t))
        self.hb.append(tables.to_html(t))
        if csv_name:
            (self.out / "tables" / f"{csv_name}.csv").write_text(tables.to_csv(t))
            (self.out / "tables" / f"{csv_name}.md").write_text(tables.to_markdown(t))

    def figure(self, name, caption, data):
        self.figs.append(Figure(name, caption, data))
        (self.out / "figures" / f"{name}.png").write_bytes(data)
        self.md.extend([f"![{caption}](figures/{name}.png)", "", f"*{caption}*", ""])
        b64 = base64.b64encode(data).decode("ascii")
        self.hb.append(
            f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{b64}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )

    def write(self) -> ReportResult:
        """The notes, then report.md and report.html."""
        md, hb, out = self.md, self.hb, self.out
        listed = self.warnings + self.notes
        if listed:
            self.section("Notes")
            md.extend(f"- {n}" for n in listed)
            md.append("")
            hb.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in listed) + "</ul>")

        md_path = out / "report.md"
        md_path.write_text("\n".join(md))
        html_path = out / "report.html"
        html_path.write_text(_HTML.format(body="\n".join(hb)))
        return ReportResult(
            html_path=html_path, md_path=md_path, figures=self.figs, notes=self.notes, warnings=self.warnings
        )


def _preamble(doc: "_Doc", c: "_Context") -> None:
    """Version and machine warnings, and a line for each incomplete run; marks where the summary goes."""
    para = doc.para
    md, hb = doc.md, doc.hb
    runs, labels = c.runs, c.labels
    summary_at = (len(md), len(hb))  # the summary goes first; it is written last, from what follows
    for run in runs:
        for drift in (
            version_drift(run.config.get("versions"), what=f"the run {labels[id(run)]}"),
            machine_drift(run.config.get("machine"), what=f"the run {labels[id(run)]}"),
        ):
            if drift:
                doc.warnings.append(drift)
        if not run.finished:
            para(
                f"Note: the run {labels[id(run)]} is incomplete; {run.progress_text()}. The figures and tables use "
                f"the last stored population (generation {run.last_generation if run.population else 'none'})."
            )
    c.summary_at = summary_at


def _figures_section(doc: "_Doc", c: "_Context") -> None:
    """Figs 3-6 of the runs that have a stored generation."""
    section, para, figure = doc.section, doc.para, doc.figure
    notes = doc.notes
    runs, labels, with_pop = c.runs, c.labels, c.sim.with_pop
    for r in runs:
        if not r.population:
            notes.append(f"{labels[id(r)]}: no generation stored yet; it appears only in the settings")
            para(f"{labels[id(r)]}: no generation has been stored yet, so it has no figures or tables.")
    if with_pop:
        section("Constraint violation (Fig. 3)")
        figure(
            "fig3_constraints",
            "Constraint violation over generations. cv is the sum of the positive "
            "constraint values, in N for the force constraints (8)-(10) plus mm for the finger length (7) "
            "(and the bounds' excess as a share of the range); zero means feasible. Top: mean and max cv of the "
            "population and its feasible share; bottom, on its own log scale: max and mean cv of the offspring "
            "evaluated in each generation.",
            figures.constraint_figure(with_pop, labels),
        )
        section("Objectives over generations (Figs 4, 5)")
        for r in with_pop:
            figure(
                f"fig_objectives_{_slug(labels[id(r)])}",
                f"Objectives over generations, {labels[id(r)]}: min, median and inter-quartile band "
                "over the feasible members of the population.",
                figures.objectives_figure(r, labels[id(r)]),
            )
        section("Last population (Fig. 6)")
        figure(
            "fig6_pareto",
            "Pairwise objectives of the last population: fixed stiffness cyan, variable "
            "magenta (open circles: infeasible); best design red star (fixed) / blue square (variable).",
            figures.pareto_figure(with_pop, labels),
        )


def _best_designs_section(doc: "_Doc", c: "_Context") -> None:
    """The best design of each run (the paper's rule or its fallback) and the grasps behind it."""
    section, para, table = doc.section, doc.para, doc.table
    out, notes = doc.out, doc.notes
    task, labels, objectives, limits, total, with_pop = (
        c.task,
        c.labels,
        c.objectives,
        c.limits,
        c.total,
        c.sim.with_pop,
    )
    section("Best designs")
    if not is_paper(task):
        para(
            f"Task '{task.name}': "
            + "; ".join(
                g.describe() + f", F_C = {g.force_target:g} N, contact forces >= {g.force_min:g} N" for g in task.grasps
            )
            + ". Objectives: "
            + ", ".join(task.objective_label(f) for f in objectives)
            + "."
        )
    para(
        f"Rule (paper Section III-A): among feasible members of the last population with {limits}, "
        f"the smallest {total}."
    )
    bests = c.sim.bests
    rows = []
    per_grasp = []
    for r in with_pop:
        b = bests[id(r)]
        if b is None:
            rows.append([labels[id(r)], "none feasible", *(float("nan") for _ in objectives), "-"])
            continue
        rule = (
            "yes"
            if b.by_rule
            else f"no: {b.why_not or 'no member meets the std limits'}; least {total} of the feasible"
        )
        why = c.sim.buildable.get(id(r), [])
        rows.append(
            [labels[id(r)], rule, *(b.objectives[k] for k in objectives), "yes" if not why else "no: " + "; ".join(why)]
        )
        slug = _slug(labels[id(r)])
        (out / f"best_{slug}.json").write_text(json.dumps(b.design.to_dict(), indent=2) + "\n")
        if not b.by_rule:
            notes.append(f"{labels[id(r)]}: no member meets {limits}")
        stored = c.sim.stored[id(r)]
        per_grasp.append([labels[id(r)], *(_grasp_cell(stored[g]) for g in task.names)])
    table(
        tables.simple_table(["run", "by the rule", *(f"{f} (N)" for f in objectives), "built as simulated"], rows),
        "best_designs",
    )
    para(
        "Each grasp over the last population: the share of members whose grasp reaches F_C as a unique settled "
        "state, and the lowest F_A and σ(F) among them (whether or not the member is feasible)."
    )
    stat_rows = []
    for r in with_pop:
        gs = grasp_stats(r.final_population(), task)
        stat_rows.append(
            [
                labels[id(r)],
                *(
                    f"{100 * v['reached_share']:.0f} %; F_A >= {v['F_A_min']:.4g} N; σ >= {v['std_min']:.4g} N"
                    if v["reached_share"] > 0
                    else f"{100 * v['reached_share']:.0f} %"
                    for v in gs.values()
                ),
            ]
        )
    table(tables.simple_table(["run", *task.names], stat_rows), "grasps_last_population")
    if per_grasp:
        para("The best designs per grasp: F_A (N) / σ(F) (N) of each grasp of the task as stored by the run.")
        table(tables.simple_table(["run", *task.names], per_grasp), "best_per_grasp")
    grasp_rows = []
    for r in with_pop:
        b = bests[id(r)]
        if b is None:
            continue
        for obj, g in c.sim.stored[id(r)].items():
            grasp_rows.append(
                [
                    labels[id(r)],
                    obj,
                    g["F_A"],
                    g["F0"],
                    g["FL1"],
                    g["FL2"],
                    g["FL3"],
                    g["norm"],
                    g["std"],
                    "yes" if g["feasible"] else f"no: {g['reason']}",
                ]
            )
    if grasp_rows:
        para(
            "The grasps of the best designs as stored by the run: the tendon tension F_A at |F| = F_C and the "
            "contact forces on the palm (F0) and the left phalanges (FL1..FL3; the right ones mirror them)."
        )
        table(
            tables.simple_table(
                [
                    "run",
                    "object",
                    "F_A (N)",
                    "F0 (N)",
                    "FL1 (N)",
                    "FL2 (N)",
                    "FL3 (N)",
                    "‖F‖ (N)",
                    "σ(F) (N)",
                    "grasp held",
                ],
                grasp_rows,
            ),
            "best_grasps",
        )
    _closing_table(doc, c)


def _closing_table(doc: "_Doc", c: "_Context") -> None:
    """The best designs' grasps at both closing speeds (issue 33): the run's own answer against the
    other close's (evaluate.closing_check), and whether they agree (F_A within 2 %, both held or both not)."""
    rows = []
    for r in c.sim.with_pop:
        for obj, a in c.sim.closing.get(id(r), {}).items():
            rows.append(
                [
                    c.labels[id(r)],
                    obj,
                    a["closing"],
                    a["fast_F_A"] if a["fast_F_A"] is not None else "not held",
                    a["slow_F_A"] if a["slow_F_A"] is not None else "not held",
                    "yes" if a["agree"] else f"no: {a['why']}",
                ]
            )
            if not a["agree"]:
                doc.notes.append(
                    f"{c.labels[id(r)]}: the best design's {obj} grasp depends on the closing speed ({a['why']})"
                )
    if not rows:
        return
    doc.para(
        'The best designs at both closing speeds (docs/model.md, "The loading path"): each grasp as the run '
        "closed it and closed again at the other speed, with all its checks; they agree where both hold "
        "with F_A within 2 % or neither holds. A grasp that does not agree depends on how fast the hand closes."
    )
    doc.table(
        tables.simple_table(
            ["run", "object", "run's closing", "F_A fast (N)", "F_A slow (N)", "the same at both speeds"], rows
        ),
        "closing_speeds",
    )


def _robustness_section(doc: "_Doc", c: "_Context") -> None:
    """The best designs under seeded perturbations (skipped with robustness_samples = 0)."""
    section, para, table, figure = doc.section, doc.para, doc.table, doc.figure
    task, labels, with_pop, robustness_samples = c.task, c.labels, c.sim.with_pop, c.robustness_samples
    robust = [(r, c.sim.robust[id(r)]) for r in with_pop if id(r) in c.sim.robust]
    if robust:
        from ..sim.robustness import Perturbation

        section("Robustness of the best designs")
        p = Perturbation()
        para(
            f"Each best design evaluated under {robustness_samples} seeded perturbations (seed 0): every joint "
            f"stiffness x (1 + U(-{p.stiffness_rel:g}, {p.stiffness_rel:g})), every object size "
            f"({perturbed_sizes(g.object for g in task.grasps)}) + U(-{p.size_mm:g}, {p.size_mm:g}) mm, the target force "
            f"F_C + U(-{p.force_n:g}, {p.force_n:g}) N. Feasible: every grasp reaches F_C and every contact and "
            "length constraint holds. `gripperopt robustness DESIGN --samples N` does this for any design."
        )
        rob_rows = []
        for r, res in robust:
            summ = res.summary()
            for obj, g in summ["grasps"].items():
                rob_rows.append(
                    [
                        labels[id(r)],
                        obj,
                        100 * summ["feasible_share"],
                        100 * g["reached_share"],
                        g["nominal_F_A"],
                        g["F_A_median"],
                        g["F_A_p5"],
                        g["F_A_p95"],
                        g["nominal_std"],
                        g["std_median"],
                        g["std_p5"],
                        g["std_p95"],
                    ]
                )
            figure(
                f"robustness_{_slug(labels[id(r)])}",
                f"Best design of {labels[id(r)]} under perturbations: "
                "F_A and σ(F) per grasp, the unperturbed design in red.",
                figures.robustness_figure(res, title=f"best design, {labels[id(r)]}"),
            )
        table(
            tables.simple_table(
                [
                    "run",
                    "object",
                    "feasible (%)",
                    "reach F_C (%)",
                    "F_A nominal (N)",
                    "F_A median (N)",
                    "F_A 5 % (N)",
                    "F_A 95 % (N)",
                    "σ nominal (N)",
                    "σ median (N)",
                    "σ 5 % (N)",
                    "σ 95 % (N)",
                ],
                rob_rows,
            ),
            "robustness",
        )


def _comparison_sections(doc: "_Doc", c: "_Context") -> None:
    """Variable against fixed stiffness: over seeds, and for one run per mode."""
    section, para, table = doc.section, doc.para, doc.table
    notes = doc.notes
    task, limits, total = c.task, c.limits, c.total
    with_pop, robust_shares = c.sim.with_pop, c.sim.robust_shares
    fixed = [r for r in with_pop if r.mode == "fixed"]
    variable = [r for r in with_pop if r.mode == "variable"]
    comparison = seed_comparison(with_pop)
    if comparison and len(comparison["seeds"]) > 1:
        seeds = comparison["seeds"]
        section("Variable vs fixed stiffness over seeds")
        para(
            f"This comparison rests on {len(seeds)} seeds ({', '.join(map(str, seeds))}), each a fixed and a "
            "variable run with the same settings. Per seed as in the paper: the F_A objectives of the design "
            f'the paper\'s rule selects ("(fallback)": no member meets {limits}; the feasible member with the '
            f"least {total}) and the mean F_A of the enveloping grasps over the feasible "
            "members; reduction = (fixed - variable) / fixed. Then the median and range over the seeds."
        )
        seed_rows = []
        for seed, red in comparison["per_seed"]:
            for k, v in red.items():
                seed_rows.append(
                    [
                        seed,
                        k,
                        _marked(v["fixed"], v["fixed_source"]),
                        _marked(v["variable"], v["variable_source"]),
                        v["reduction_pct"],
                    ]
                )
        table(
            tables.simple_table(["seed", "quantity", "fixed", "variable", "reduction (%)"], seed_rows),
            "reductions_per_seed",
        )
        stat_rows = []
        for k, st in comparison["stats"].items():
            cells = [k]
            for col in ("fixed", "variable", "reduction_pct"):
                cell = st[col]
                cells.append(f"{cell['median']:.4g} [{cell['min']:.4g}, {cell['max']:.4g}]" if cell["n"] else "-")
            cells.append(min(st[col]["n"] for col in st))
            stat_rows.append(cells)
        table(
            tables.simple_table(
                [
                    "quantity",
                    "fixed: median [min, max]",
                    "variable: median [min, max]",
                    "reduction (%): median [min, max]",
                    "seeds",
                ],
                stat_rows,
            ),
            "reductions_over_seeds",
        )
    if len(fixed) == 1 and len(variable) == 1:
        red = reductions(fixed[0], variable[0])
        if red:
            section("Variable vs fixed stiffness")
            pf, pv = PAPER_REPORTED["paper-fixed-best"], PAPER_REPORTED["paper-variable-best"]
            sf, sv = fixed[0].config.get("seed", "?"), variable[0].config.get("seed", "?")
            which = f"seed {sf}" if sf == sv else f"seed {sf} for fixed, {sv} for variable"
            para(f"This comparison rests on one seed ({which}); `gripperopt study --seeds N` gives its spread.")
            paper_says = (
                f"The paper reports best f1 {pf['f1']} -> {pv['f1']} N, best f2 {pf['f2']} -> {pv['f2']} N "
                f"and a mean f2 of the last population {PAPER_MEAN_F2_REDUCTION_PCT} % lower. {PAPER_DIFFERS} "
                if is_paper(task)
                else ""
            )
            para(
                f"Reduction = (fixed - variable) / fixed. {paper_says}A value marked "
                '"(fallback)" is not from a design the paper\'s rule selects: no member of that run meets '
                f"{limits}, so it is the feasible member with the least {total}."
            )
            red_rows = []
            for k, v in red.items():
                how = [f"{m}: {_SOURCE[v[f'{m}_source']]}" for m in MODES]
                red_rows.append(
                    [
                        k,
                        _marked(v["fixed"], v["fixed_source"]),
                        _marked(v["variable"], v["variable_source"]),
                        v["reduction_pct"],
                        "; ".join(how),
                    ]
                )
                if "fallback" in (v["fixed_source"], v["variable_source"]):
                    notes.append(
                        f"variable vs fixed, {k}: compares a fallback design, not one the paper's rule selects"
                    )
            table(
                tables.simple_table(["quantity", "fixed", "variable", "reduction (%)", "values from"], red_rows),
                "reductions",
            )
            shares = [
                f"{r.mode} {100 * robust_shares[id(r)]:.0f} %"
                for r in (fixed[0], variable[0])
                if id(r) in robust_shares
            ]
            if shares:
                para(
                    "The best designs compared here stay feasible under the perturbations of 'Robustness of the "
                    f"best designs' in: {', '.join(shares)} of the samples."
                )


def _parameters_section(doc: "_Doc", c: "_Context") -> None:
    """Tables II-V: mean, StdDev and best value of every parameter."""
    section, para, table = doc.section, doc.para, doc.table
    md, hb = doc.md, doc.hb
    task, labels, with_pop, bests = c.task, c.labels, c.sim.with_pop, c.sim.bests
    section("Parameters of the last population (Tables II-V)")
    para(
        "Average and StdDev over all members of the last population (StdDev is the population standard "
        "deviation, ddof = 0); Best is the best design above, marked where it lies within 1 % of its range "
        "from a Table I bound. Stiffnesses (N·m/rad) with 3 significant digits: they are searched on a log "
        "scale and span decades."
    )
    for r in with_pop:
        st = parameter_stats(r.final_population(), r.mode, bests[id(r)], task)
        tabs = tables.parameter_tables(st, r.mode, task)
        slug = _slug(labels[id(r)])
        for key, title in (("joints", "joint parameters"), ("lengths", "lengths and starting angle")):
            md.extend([f"### {labels[id(r)]}: {title}", ""])
            hb.append(f"<h3>{html.escape(labels[id(r)])}: {html.escape(title)}</h3>")
            table(tabs[key], f"params_{key}_{slug}")


def _drawings_section(doc: "_Doc", c: "_Context") -> None:
    """The best designs' schematics and (with render) their settled grasps."""
    section, para, figure = doc.section, doc.para, doc.figure
    notes = doc.notes
    task, labels, with_pop, bests = c.task, c.labels, c.sim.with_pop, c.sim.bests
    drawn = [(r, bests[id(r)]) for r in with_pop if bests.get(id(r)) is not None]
    if drawn:
        from .draw import design_png

        section("Best designs drawn and simulated (Figs 1, 7)")
        for r, b in drawn:
            slug = _slug(labels[id(r)])
            figure(
                f"schematic_{slug}",
                f"Schematic of the best design of {labels[id(r)]}, to scale (rest pose).",
                design_png(b.design, title=f"best design, {labels[id(r)]}"),
            )
            for done in c.sim.renders.get(id(r), ()):
                obj, rd = done.obj, done.result
                if rd is None:
                    msg = f"rendering of {labels[id(r)]} with the {obj} skipped: {done.error}"
                    notes.append(msg)
                    para(msg)
                    continue
                caption = (
                    f"Best design of {labels[id(r)]} grasping the {obj} (simulation; F_A and the forces "
                    "in the header, 10 mm scale bar; orthographic view along +y)."
                )
                note = shape_of(task.grasp(obj).object).render_note
                if note:
                    caption += " " + note
                if not rd.feasible:
                    caption += f" The grasp failed: {rd.reason}; the image shows its last settled state."
                    notes.append(f"{labels[id(r)]} with the {obj}: {rd.failure_line()}")
                figure(f"render_{slug}_{obj}", caption, rd.png)


def _appendix_and_summary(doc: "_Doc", c: "_Context") -> None:
    """The run settings as an appendix, then the summary put first."""
    section, table = doc.section, doc.table
    md, hb, out = doc.md, doc.hb, doc.out
    runs, task, labels, robust_shares, summary_at = c.runs, c.task, c.labels, c.sim.robust_shares, c.summary_at
    section("Appendix: run settings")
    for run in runs:
        md.extend([f"### {labels[id(run)]}", ""])
        hb.append(f"<h3>{html.escape(labels[id(run)])}</h3>")
        table(tables.simple_table(["setting", "value"], _run_settings(run)))

    # `gripperopt study` writes the explorer first (report/explorer.py); the summary links it
    _insert_summary(
        md,
        hb,
        summary_at,
        runs,
        robust_shares,
        task,
        explorer=(out / "explorer.html").exists(),
        buildable=c.sim.buildable,
    )


# One line on why our numbers differ from the paper's, wherever the paper's are quoted.
PAPER_DIFFERS = (
    "Ours differ because this model reads what the paper leaves open in its own way (frictionless "
    "contacts, the quasi-static grasp protocol, the force definition; docs/model.md), so the same "
    "design needs another F_A here."
)


def _insert_summary(
    md: list[str],
    hb: list[str],
    at: tuple[int, int],
    runs,
    robust_shares,
    task,
    *,
    explorer: bool = False,
    buildable: dict | None = None,
) -> None:
    """Puts the summary (question, answer with numbers, seeds, fallbacks, what next) right after
    the provenance line."""
    text = answer_summary(
        runs,
        robust_shares=robust_shares,
        paper_mean_reduction_pct=PAPER_MEAN_F2_REDUCTION_PCT if is_paper(task) else None,
        buildable=buildable,
    )
    m = ["## Summary", "", f"**{QUESTION}**", ""]
    h = ['<section class="summary"><h2>Summary</h2>', f"<p><strong>{html.escape(QUESTION)}</strong></p>"]
    if text is None:
        text = [
            "No answer in this report: it needs a fixed and a variable run of the same seed "
            "(`gripperopt study` runs both)."
        ]
    for k, t in enumerate(text):
        m.extend([f"**{t}**" if k == 0 else t, ""])
        h.append(f"<p><strong>{html.escape(t)}</strong></p>" if k == 0 else f"<p>{html.escape(t)}</p>")
    if explorer:
        m.extend(["[Explore the runs in the browser: explorer.html](explorer.html)", ""])
        h.append('<p><a href="explorer.html">Explore the runs in the browser: explorer.html</a></p>')
    h.append("</section>")
    md[at[0] : at[0]] = m
    hb[at[1] : at[1]] = h


_SOURCE = {
    "rule": "best by the rule",
    "fallback": "fallback, no member meets the rule",
    "none": "no feasible member",
    "population": "mean of the feasible members",
}


def _grasp_cell(g: dict) -> str:
    """'F_A / σ' of a stored grasp (N), or why it failed."""
    if not g["feasible"]:
        return f"failed: {g['reason']}"
    return f"{g['F_A']:.4g} / {g['std']:.4g}"


def _marked(v: float, source: str) -> str:
    """A value of the fixed-vs-variable table, marked when it comes from a fallback."""
    text = tables.simple_table(["v"], [[v]])[1][0][0]
    return f"{text} (fallback)" if source == "fallback" else text


def _slug(s: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in s).strip("_")


def _unique_labels(runs: Sequence[Run]) -> dict[int, str]:
    """'fixed', 'variable'; when a mode occurs more than once, 'mode (folder)', with as much of
    the folder's path as it takes to tell the runs apart (never 'fixed (fixed)')."""
    counts: dict[str, int] = {}
    for r in runs:
        counts[r.mode] = counts.get(r.mode, 0) + 1
    out = {}
    for r in runs:
        if counts[r.mode] == 1:
            out[id(r)] = r.mode
            continue
        same = [o for o in runs if o.mode == r.mode]
        parts = r.path.resolve().parts
        for n in range(1, len(parts) + 1):
            tail = "/".join(parts[-n:])
            if sum("/".join(o.path.resolve().parts[-n:]) == tail for o in same) == 1:
                break
        out[id(r)] = f"{r.mode} ({tail})"
    return out


_HTML = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Gripper design optimisation report</title>
<style>
body {{ font-family: sans-serif; max-width: 1200px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }}
th, td {{ border: 1px solid #bbb; padding: 2px 6px; text-align: right; }}
th:first-child, td:first-child {{ text-align: left; }}
figure {{ margin: 1em 0; }} img {{ max-width: 100%; }}
figcaption {{ font-size: 0.85em; color: #555; }}
.provenance {{ color: #555; }}
.summary {{ background: #f3f6fb; border-left: 4px solid #2a5db0; padding: 0.2em 1em; }}
</style></head><body>
<h1>Gripper design optimisation report</h1>
{body}
</body></html>
"""

__all__ = ["build_report", "ReportResult", "RunError"]
