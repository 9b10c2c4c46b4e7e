"""Robust designs, a study option: the feasible share under perturbation as a constraint or objective.

A run's ``[robustness]`` table (config.toml; a run file's, or ``--robust-samples K``) sets it:

* ``samples`` K: perturbed evaluations per design (0, the default: off, and nothing changes:
  the run, its config.toml and its records are those of a run without the option);
* ``use``: ``"constraint"`` (``robust = min_share - share <= 0``) or ``"objective"``
  (``f_robust = 1 - share``, minimised);
* ``min_share``: the constraint's least feasible share, in [0, 1];
* ``stiffness_rel``, ``size_mm``, ``force_n``: the perturbation sizes
  (:class:`~gripperopt._src.sim.robustness.Perturbation`, the same defaults and limits as
  ``gripperopt robustness``).

With K > 0, a design that is feasible nominally is evaluated under K perturbations
(``sim/robustness.py``: its springs, the objects' sizes and F_C); its share is the fraction of
them that stays feasible (all grasps and contact/length constraints; not the Table I bounds).
A design that is infeasible nominally is not perturbed (that keeps the cost at 1 evaluation for
it, against 1 + K): its ``robust_share`` is NaN and it counts as share 0, so its ``robust`` is
``min_share`` (or its ``f_robust`` 1). That is a constant added to the violation of every
nominally infeasible design, so it changes neither their order nor the feasibility of any of
them, and every nominally feasible design (violation at most ``min_share``) ranks before every
nominally infeasible one.

With the constraint, a row's ``feasible``, ``cv`` and ``reason`` include it (a design feasible
nominally but with share < min_share is infeasible, ``reason`` says so), so the best design, the
Pareto set and the report hold robust designs only; with the objective, ``feasible`` stays the
nominal one and the Pareto set is taken over the task's objectives and ``f_robust``.

The perturbations of a design are seeded by :func:`design_seed` from the bytes of its full
design vector and the run's seed: the same design gets the same K samples in any process,
worker, order and after resume, so a run is as reproducible as one without the option.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from typing import Any, Mapping

import numpy as np

from ..errors import GripperoptError
from ..sim.robustness import LIMITS, Perturbation

USES = ("constraint", "objective")
SHARE = "robust_share"  # the record's column: the feasible share (NaN: not perturbed)
CONSTRAINT = "robust"  # the constraint's name (column g_robust)
OBJECTIVE = "f_robust"  # the objective's name and column
MAX_SAMPLES = 1000
KEYS = ("samples", "use", "min_share", *LIMITS)  # the [robustness] table's keys, in order


class RobustError(GripperoptError, ValueError):
    """A bad [robustness] setting (one line naming the field, the value and what is allowed)."""


@dataclasses.dataclass(frozen=True)
class RobustSetting:
    """The run's robust-design option (the module's text); ``samples = 0`` is off."""

    samples: int = 0
    use: str = "constraint"
    min_share: float = 0.5
    perturbation: Perturbation = Perturbation()
    run_seed: int = 0  # the run's seed (RunConfig.seed), not a [robustness] key

    @property
    def on(self) -> bool:
        return self.samples > 0

    @property
    def objective_names(self) -> tuple[str, ...]:
        """What the option adds to the task's objectives."""
        return (OBJECTIVE,) if self.on and self.use == "objective" else ()

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """What the option adds to the task's constraints."""
        return (CONSTRAINT,) if self.on and self.use == "constraint" else ()

    def table(self) -> dict[str, Any]:
        """The [robustness] table of config.toml (empty when off: the key is left out)."""
        if not self.on:
            return {}
        return {
            "samples": self.samples,
            "use": self.use,
            "min_share": self.min_share,
            **dataclasses.asdict(self.perturbation),
        }

    def describe(self) -> str:
        """One line for the report's settings."""
        if not self.on:
            return "off"
        p = self.perturbation
        what = (
            f"constraint: feasible share >= {self.min_share:g}"
            if self.use == "constraint"
            else "objective f_robust = 1 - feasible share"
        )
        return (
            f"{what}, {self.samples} perturbations per nominally feasible design (springs ±"
            f"{p.stiffness_rel * 100:g} %, sizes ±{p.size_mm:g} mm, F_C ±{p.force_n:g} N)"
        )

    def share_value(self, share: float) -> float:
        """The constraint's or objective's value for a feasible share (NaN, not perturbed: 0)."""
        s = 0.0 if not math.isfinite(share) else share
        return self.min_share - s if self.use == "constraint" else 1.0 - s


def check_robust(table: Mapping[str, Any] | None, *, run_seed: int = 0) -> RobustSetting:
    """The [robustness] table -> a checked :class:`RobustSetting`; raises :class:`RobustError`."""
    table = dict(table or {})
    for k in table:
        if k not in KEYS:
            raise RobustError(f"robustness.{k} is not a known setting; allowed: {', '.join(KEYS)}")
    base = RobustSetting()
    samples = table.get("samples", base.samples)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 0 <= samples <= MAX_SAMPLES:
        raise RobustError(
            f"robustness.samples = {samples!r} is not allowed; it must be an integer in [0, {MAX_SAMPLES}] (0: off)",
            setting="robustness.samples",
        )
    use = table.get("use", base.use)
    if use not in USES:
        raise RobustError(
            f"robustness.use = {use!r} is not known; allowed: {', '.join(USES)}", setting="robustness.use"
        )
    sizes = {}
    for k, v in (
        ("min_share", table.get("min_share", base.min_share)),
        *((k, table.get(k, getattr(base.perturbation, k))) for k in LIMITS),
    ):
        lo, hi = (0.0, 1.0) if k == "min_share" else LIMITS[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise RobustError(
                f"robustness.{k} = {v!r} is not allowed; it must be a number in [{lo:g}, {hi:g}]",
                setting=f"robustness.{k}",
            )
        sizes[k] = float(v)
    min_share = sizes.pop("min_share")
    return RobustSetting(
        samples=samples, use=use, min_share=min_share, perturbation=Perturbation(**sizes), run_seed=int(run_seed)
    )


def design_seed(vector: np.ndarray, run_seed: int) -> int:
    """The perturbation seed of a design: from its full vector's float64 bytes and the run seed."""
    data = int(run_seed).to_bytes(8, "little") + np.ascontiguousarray(vector, dtype="<f8").tobytes()
    return int.from_bytes(hashlib.sha256(data).digest()[:8], "little")


def feasible_share(design, vector: np.ndarray, robust: RobustSetting, *, numerics=None, task=None) -> float:
    """The share of ``robust.samples`` seeded perturbations of ``design`` that stays feasible."""
    from ..sim.evaluate import evaluate
    from ..sim.robustness import feasible_ignoring_bounds, perturbed_samples

    samples = perturbed_samples(
        design,
        samples=robust.samples,
        seed=design_seed(vector, robust.run_seed),
        perturbation=robust.perturbation,
        task=task,
    )
    ok = [feasible_ignoring_bounds(evaluate(d, numerics=numerics, task=t)) for d, t in samples]
    return float(np.mean(ok))


__all__ = [
    "CONSTRAINT",
    "KEYS",
    "OBJECTIVE",
    "SHARE",
    "USES",
    "RobustError",
    "RobustSetting",
    "check_robust",
    "design_seed",
    "feasible_share",
]
