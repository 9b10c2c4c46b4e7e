"""Robustness of a design: its grasps under seeded perturbations of what a real hand gets wrong.

Each sample scales every joint stiffness of the design by its own factor 1 + U(-rel, rel)
(a spring made to within +-rel), changes every object dimension by U(-size, size) mm (each
shape's size fields, ``shapes.py``: the cylinder's radius; the box's width and height) and the target force F_C by U(-force, force) N,
and evaluates every grasp of the task. A sample is feasible when every grasp reaches the (perturbed) target
force as a unique settled state and every contact and length constraint holds; the Table I
bounds are not applied to the perturbed stiffnesses (a spring 10 % stiffer than the bound is
still the same design built with an error).

Data flows one way: design -> perturbed designs, objects and numerics -> evaluations ->
:class:`RobustnessResult` (frozen) -> its summary.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .design_space import MM, Design, design_from_dict
from .evaluate import Evaluation, evaluate
from .numerics import Numerics, default_config
from .shapes import SHAPES
from .task import Task, paper_task


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """The size of each perturbation (uniform, zero mean)."""

    stiffness_rel: float = 0.1  # each joint stiffness x (1 + U(-rel, rel))
    size_mm: float = 1.0  # each object dimension + U(-size, size) mm
    force_n: float = 0.1  # the target force F_C + U(-force, force) N


LIMITS = {"stiffness_rel": (0.0, 0.9), "size_mm": (0.0, 10.0), "force_n": (0.0, 1.0)}  # allowed sizes


@dataclasses.dataclass(frozen=True)
class RobustnessResult:
    """Every sample's outcome; arrays have one entry per sample, NaN where a grasp failed."""

    design: Design
    perturbation: Perturbation
    seed: int
    nominal: Evaluation
    feasible: np.ndarray  # (n,) bool: the whole design feasible under the sample
    reached: dict[str, np.ndarray]  # grasp -> (n,) bool: |F| = F_C reached as a unique settled state
    F_A: dict[str, np.ndarray]  # grasp -> (n,) N
    std: dict[str, np.ndarray]  # grasp -> (n,) sigma(F), N

    @property
    def samples(self) -> int:
        return int(self.feasible.size)

    @property
    def feasible_share(self) -> float:
        return float(np.mean(self.feasible)) if self.samples else float("nan")

    def summary(self) -> dict:
        """Per grasp: share reaching F_C, and median, 5th and 95th percentile of F_A and sigma."""
        out: dict[str, Any] = {
            "samples": self.samples,
            "seed": self.seed,
            "feasible_share": self.feasible_share,
            "perturbation": dataclasses.asdict(self.perturbation),
            "grasps": {},
        }
        for g in self.F_A:
            row = {
                "reached_share": float(np.mean(self.reached[g])),
                "nominal_F_A": self.nominal.grasps[g].F_A,
                "nominal_std": self.nominal.grasps[g].std,
            }
            for key, arr in (("F_A", self.F_A[g]), ("std", self.std[g])):
                ok = arr[np.isfinite(arr)]
                q = np.percentile(ok, [50, 5, 95]) if ok.size else [float("nan")] * 3
                row.update({f"{key}_median": float(q[0]), f"{key}_p5": float(q[1]), f"{key}_p95": float(q[2])})
            out["grasps"][g] = row
        return out


def _stiffness_names(design: Design) -> list[str]:
    """The joint stiffnesses of the design's mode (Table I: the N·m/rad parameters)."""
    return [p.name for p in design.space if p.unit == "N·m/rad"]


MIN_SIZE_MM = 0.5  # a perturbed object dimension stays at least this


def perturbed_samples(
    design: Design, *, samples: int, seed: int, perturbation: Perturbation, task: Task | None = None
) -> list[tuple[Design, Task]]:
    """The ``samples`` perturbed (design, task), drawn from one seeded generator.

    Per sample, in this order: the stiffness factors (in parameter order), the object sizes
    (shape by shape in the registry's order, ``shapes.SHAPES``, each shape's objects in task order:
    every cylinder's radius, then every box's width and height), the change of F_C (one for every
    grasp)."""
    task = task or paper_task()
    rng = np.random.default_rng(seed)
    names = _stiffness_names(design)
    sized = [(g.name, s) for s in SHAPES.values() for g in task.grasps if g.object.shape == s.name]
    p = perturbation
    floor = MIN_SIZE_MM * MM
    out = []
    for _ in range(samples):
        factors = 1.0 + rng.uniform(-p.stiffness_rel, p.stiffness_rel, len(names))
        dims = rng.uniform(-p.size_mm, p.size_mm, sum(len(s.fields) for _, s in sized)) * MM
        df = rng.uniform(-p.force_n, p.force_n)
        d = design_from_dict(
            {**design.to_dict(), **{n: design[n] * f for n, f in zip(names, factors)}},
            check_bounds=False,
            stiffness_sets=design.stiffness_sets,
        )
        objects, k = {}, 0
        for n, s in sized:
            o = task.grasp(n).object
            objects[n] = dataclasses.replace(o, **s.perturbed(o, dims[k : k + len(s.fields)], floor))  # type: ignore[arg-type]
            k += len(s.fields)
        moved = task.with_objects(objects)
        moved = dataclasses.replace(
            moved, grasps=tuple(dataclasses.replace(g, force_target=g.force_target + df) for g in moved.grasps)
        )
        out.append((d, moved))
    return out


def feasible_ignoring_bounds(ev: Evaluation) -> bool:
    """A perturbed sample's feasibility: every grasp and every constraint but the Table I bounds."""
    return all(g.feasible for g in ev.grasps.values()) and all(
        v <= 0 for k, v in ev.constraints.items() if k != "bounds"
    )


def robustness(
    design: Design,
    *,
    samples: int,
    seed: int = 0,
    perturbation: Perturbation | None = None,
    numerics: Numerics | None = None,
    task: Task | None = None,
    progress=None,
) -> RobustnessResult:
    """Evaluates ``design`` under ``samples`` seeded perturbations of ``task`` (default: the paper's;
    see the module's text). ``progress``, if given, is called with the number of samples done."""
    num = numerics or default_config()
    pert = perturbation or Perturbation()
    task = task or paper_task()
    feas: list[bool] = []
    reached: dict[str, list[bool]] = {g: [] for g in task.names}
    F_A: dict[str, list[float]] = {g: [] for g in task.names}
    std: dict[str, list[float]] = {g: [] for g in task.names}
    for k, (d, t) in enumerate(perturbed_samples(design, samples=samples, seed=seed, perturbation=pert, task=task)):
        ev = evaluate(d, numerics=num, task=t)
        feas.append(feasible_ignoring_bounds(ev))
        for g, r in ev.grasps.items():
            reached[g].append(r.feasible)
            F_A[g].append(r.F_A if r.feasible else np.nan)
            std[g].append(r.std if r.feasible else np.nan)
        if progress is not None:
            progress(k + 1)
    arr = lambda v, t=float: np.array(v, dtype=t)  # noqa: E731
    return RobustnessResult(
        design=design,
        perturbation=pert,
        seed=seed,
        nominal=evaluate(design, numerics=num, task=task),
        feasible=arr(feas, bool),
        reached={g: arr(v, bool) for g, v in reached.items()},
        F_A={g: arr(v) for g, v in F_A.items()},
        std={g: arr(v) for g, v in std.items()},
    )


__all__ = ["LIMITS", "Perturbation", "RobustnessResult", "feasible_ignoring_bounds", "perturbed_samples", "robustness"]
