"""The genetic algorithm's settings (:class:`AlgorithmSettings`) and the named presets, as data.

No pymoo here: the CLI builds its ``--search`` help from :data:`PRESETS` and :data:`PRESET_NOTES`
(:func:`preset_help`) without loading the optimiser; ``algorithm.py`` builds pymoo's NSGA-II from
the settings and re-exports these names. :data:`DEFAULT_PRESET` is the one default preset name
(``optimize``, ``study``, ``make_config``, a run file without ``preset``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

CROWDING_FUNCS = ("mnn", "2nn", "pcd", "cd", "ce")
SELECTIONS = ("random", "tournament")
CONSTRAINT_HANDLINGS = ("feasibility-first", "epsilon")
INITIAL_POPULATIONS = ("random", "feasible-designs")
UNIQUE_CHECKS = ("all", "survivors")


# What each setting may be, in one place (AlgorithmSettings checks itself against it): an integer
# with its least value, a number with its closed range, one of a list of names, or true/false.
INT_MIN = {"pop_size": 4, "n_gen": 1, "polish_evaluations": 0, "polish_restarts": 0}
FLOAT_RANGE = {
    "sbx_prob": (0.0, 1.0),
    "sbx_prob_var": (0.0, 1.0),
    "sbx_eta": (1e-9, 1e3),
    "pm_eta": (1e-9, 1e3),
    "pm_prob_var": (0.0, 1.0),
    "eps_until": (0.0, 1.0),
    "eps_power": (0.1, 20.0),
    "elite_share": (0.0, 0.5),
    "stiffness_base": (1.0, 1e6),
    "decision_crowding": (0.0, 100.0),
    "polish_sigma": (1e-6, 1.0),
}
CHOICES = {
    "crowding_func": CROWDING_FUNCS,
    "selection": SELECTIONS,
    "constraint_handling": CONSTRAINT_HANDLINGS,
    "initial_population": INITIAL_POPULATIONS,
    "unique_check": UNIQUE_CHECKS,
}
BOOLS = ("eliminate_duplicates",)


class SettingsError(ValueError):
    """A setting outside what INT_MIN, FLOAT_RANGE, CHOICES and BOOLS allow: one line naming the
    field, the value and what is allowed; ``setting`` is the field."""

    def __init__(self, message: str, *, setting: str):
        super().__init__(message)
        self.setting = setting


def _int_error(name: str, v: Any, lo: int, also: str = "") -> SettingsError | None:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        return SettingsError(f"{name} = {v!r} is not allowed; it must be {also}an integer >= {lo}", setting=name)
    return None


def _float_error(name: str, v: Any, lo: float, hi: float) -> SettingsError | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
        return SettingsError(f"{name} = {v!r} is not allowed; it must be a number in [{lo:g}, {hi:g}]", setting=name)
    return None


@dataclasses.dataclass(frozen=True)
class AlgorithmSettings:
    """The genetic algorithm's settings. ``pm_prob_var=None`` means 1/n_var. Made only valid: a
    value outside INT_MIN, FLOAT_RANGE, CHOICES or BOOLS raises :class:`SettingsError` (one line)."""

    pop_size: int = 1000
    n_gen: int = 500
    sbx_prob: float = 0.5
    sbx_prob_var: float = 0.5
    sbx_eta: float = 15.0
    pm_eta: float = 20.0
    pm_prob_var: float | None = None
    crowding_func: str = "mnn"
    eliminate_duplicates: bool = True
    selection: str = "random"  # SELECTIONS
    constraint_handling: str = "feasibility-first"  # CONSTRAINT_HANDLINGS
    eps_until: float = 0.5  # epsilon handling: share of n_gen after which eps is 0
    eps_power: float = 1.0  # epsilon handling: eps = eps0 (1 - t / eps_until)^eps_power; 1 is linear
    elite_share: float = 0.0  # share of each generation's survivors kept for the smallest f1 + f2 (0: off)
    stiffness_base: float = 1.0  # stiffness searched as u in [0, 1], S = lo + (hi - lo)(b^u - 1)/(b - 1); 1: S itself
    decision_crowding: float = 0.0  # weight of the design vector in the last front's crowding (0: objectives only)
    initial_population: str = "random"  # INITIAL_POPULATIONS; "feasible-designs": FeasibleDesignsSampling
    # UNIQUE_CHECKS: "all" runs every grasp's uniqueness check as it is evaluated; "survivors" puts it
    # off and runs it only for the designs the survival would keep (opt/deferred_checks.py)
    unique_check: str = "all"
    # the local polish after the generations (polish.py): CMA-ES from the rule's pick, this many
    # evaluations (0: off, every preset), step polish_sigma in the unit box, polish_popsize designs
    # per step (0: CMA-ES's 4 + floor(3 ln n_var)), the budget split into polish_restarts + 1 legs
    polish_evaluations: int = 0
    polish_sigma: float = 0.03
    polish_popsize: int = 0
    polish_restarts: int = 0

    def __post_init__(self):
        error = self.first_error()
        if error is not None:
            raise error

    def first_error(self) -> SettingsError | None:
        """The first setting that is not allowed, in field order, or None."""
        for f in dataclasses.fields(self):
            name, v = f.name, getattr(self, f.name)
            if name in INT_MIN:
                error = _int_error(name, v, INT_MIN[name])
            elif name == "polish_popsize":
                error = (
                    None if v == 0 and not isinstance(v, bool) else _int_error(name, v, 2, "0 (CMA-ES's default) or ")
                )
            elif name in FLOAT_RANGE:
                error = None if name == "pm_prob_var" and v is None else _float_error(name, v, *FLOAT_RANGE[name])
            elif name in CHOICES:
                error = (
                    None
                    if v in CHOICES[name]
                    else SettingsError(
                        f"{name} = {v!r} is not known; allowed: {', '.join(CHOICES[name])}", setting=name
                    )
                )
            elif name in BOOLS:
                error = (
                    None
                    if isinstance(v, bool)
                    else SettingsError(f"{name} = {v!r} is not allowed; it must be true or false", setting=name)
                )
            else:  # pragma: no cover - every field is in one of the tables (test_every_setting_is_checked)
                raise KeyError(name)
            if error is not None:
                return error
        return None

    def to_dict(self, *, preset: "AlgorithmSettings | None" = None) -> dict[str, Any]:
        """The settings as config.toml's [algorithm] table. With the polish off, and off in the run's
        ``preset`` too, its settings are left out, so that a run's config.toml is what it was before
        they existed (and reads back as off); where the preset polishes (standard), an explicit 0 is
        written, or the file would read back as the preset's polish."""
        d = dataclasses.asdict(self)
        if d["pm_prob_var"] is None:
            d["pm_prob_var"] = "1/n_var"
        if not self.polish_evaluations and not (preset is not None and preset.polish_evaluations):
            for k in POLISH_FIELDS:
                del d[k]
        return d


POLISH_FIELDS = ("polish_evaluations", "polish_sigma", "polish_popsize", "polish_restarts")


DEFAULT_PRESET = "quick"  # the preset of a run that names none
STANDARD = "standard"  # the preset whose answer holds across seeds

PRESETS: dict[str, AlgorithmSettings] = {
    # the paper: 1000 x 500, feasibility first (pymoo's constraint handling)
    "paper": AlgorithmSettings(),
    # the paper's operators with epsilon constraint handling (EpsilonRankAndCrowding): at
    # 100 x 60, seeds 1 and 2, the best feasible f1 + f2 fell from 121 / 115 N (fixed) and
    # 161 / 82 N (variable) to 22 / 47 N and 18 / 24 N (docs/notebook/2026-12-14-population-collapse-epsilon.md)
    # (linear eps to 0 at half the run; the long reference run of docs/results/reference-1000x200)
    "epsilon": AlgorithmSettings(constraint_handling="epsilon"),
    # epsilon with Takahama and Sakai's cp = 4: eps0 (1 - t / 0.8)^4, so eps is small for longer
    # and 0 from 80 % of the run; at 160 x 100, seeds 1 and 2, the variable mode's best f1 + f2
    # fell from 20.0 / 97.4 N (linear to 0.5) to 8.4 / 10.0 N (docs/notebook/2026-12-14-eps-schedule-cp4.md)
    "epsilon-cp4": AlgorithmSettings(constraint_handling="epsilon", eps_until=0.8, eps_power=4.0),
    # epsilon-cp4 searching each joint stiffness on a log-like scale (stiffness_base 1000: half of
    # the optimiser's range maps onto [0, 0.061] N·m/rad, where the good designs' stiffnesses lie;
    # problem.py): at 160 x 100 over seeds 1-5 the median best f1 + f2 fell from 17.33 to 12.49 N
    # (fixed) and from 12.18 to 10.48 N (variable) (docs/notebook/2026-12-15-log-stiffness.md)
    "epsilon-cp4-log-stiffness": AlgorithmSettings(
        constraint_handling="epsilon", eps_until=0.8, eps_power=4.0, stiffness_base=1000.0
    ),
    # the README's main job: "epsilon-cp4-log-stiffness" at 160 x 100 = 16 000 evaluations per mode,
    # about 5 minutes for both modes on 2 cores
    DEFAULT_PRESET: AlgorithmSettings(
        pop_size=160, n_gen=100, constraint_handling="epsilon", eps_until=0.8, eps_power=4.0, stiffness_base=1000.0
    ),
    # the preset whose answer holds across seeds (issue 10's criterion over 5 seeds, both modes; the
    # table in docs/notebook/2026-12-22-standard-inside-10-minutes.md): quick's search, uniqueness checks for the survivors only, a
    # larger budget per mode (MODE_BUDGETS; pop_size and n_gen here are the fixed mode's) and a
    # CMA-ES polish of 4,000 evaluations in two legs
    STANDARD: AlgorithmSettings(
        pop_size=240,
        n_gen=150,
        constraint_handling="epsilon",
        eps_until=0.8,
        eps_power=4.0,
        stiffness_base=1000.0,
        unique_check="survivors",
        polish_evaluations=4000,
        polish_restarts=1,
    ),
}


# Presets whose budget (pop_size, n_gen) differs by mode: the variable mode, with three more parameters,
# needs more evaluations than the fixed mode for an answer that holds across seeds (docs/notebook/
# 2026-12-22-standard-preset-400x180.md). make_config takes the mode's budget; --pop/--gens still override it.
MODE_BUDGETS: dict[str, dict[str, tuple[int, int]]] = {
    STANDARD: {"fixed": (240, 150), "variable": (400, 180)},
}

# what each preset is, for the CLI's help (its budget, pop_size x n_gen, is read from the settings)
PRESET_NOTES: dict[str, str] = {
    "paper": "the paper's algorithm, feasibility first",
    "epsilon": "epsilon constraint handling, linear",
    "epsilon-cp4": "epsilon falling as a 4th power",
    "epsilon-cp4-log-stiffness": "epsilon-cp4, stiffness searched on a log scale",
    DEFAULT_PRESET: "epsilon-cp4-log-stiffness at a small budget, minutes on 2 cores",
    STANDARD: "quick's search, survivors-only uniqueness checks and a 4,000-evaluation polish; over 5 seeds "
    "both modes' answers hold (issue 10's criterion); 8-10 minutes per seed for both modes on 2 cores",
}
assert list(PRESET_NOTES) == list(PRESETS), "every preset has its note"


def mode_budget(preset: str, mode: str, settings: AlgorithmSettings) -> tuple[int, int]:
    """(pop_size, n_gen) of ``preset`` in ``mode``: MODE_BUDGETS's where it has one, else the settings'."""
    return MODE_BUDGETS.get(preset, {}).get(mode, (settings.pop_size, settings.n_gen))


def _budget_text(name: str, s: AlgorithmSettings) -> str:
    if name in MODE_BUDGETS:
        return ", ".join(f"{m} {p} x {g}" for m, (p, g) in MODE_BUDGETS[name].items())
    return f"{s.pop_size} x {s.n_gen}"


def preset_help() -> str:
    """The ``--search`` help of ``optimize`` and ``study``: every preset with its budget and note."""
    items = [f"{name} ({_budget_text(name, s)}: {PRESET_NOTES[name]})" for name, s in PRESETS.items()]
    return f"{', '.join(items[:-1])} or {items[-1]}; default: {DEFAULT_PRESET}"


__all__ = [
    "BOOLS",
    "CHOICES",
    "FLOAT_RANGE",
    "INT_MIN",
    "SettingsError",
    "CONSTRAINT_HANDLINGS",
    "CROWDING_FUNCS",
    "DEFAULT_PRESET",
    "INITIAL_POPULATIONS",
    "MODE_BUDGETS",
    "POLISH_FIELDS",
    "PRESETS",
    "PRESET_NOTES",
    "SELECTIONS",
    "STANDARD",
    "UNIQUE_CHECKS",
    "AlgorithmSettings",
    "mode_budget",
    "preset_help",
]
