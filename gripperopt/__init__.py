"""gripperopt: simulation-based design of underactuated tendon-driven grippers.

The public surface, one name per line; the code lives under ``gripperopt._src`` in folders by
role (``sim``, ``opt``, ``report``, ``fab``, ``cli``; see docs/architecture.md), which nothing outside
the package imports. The README's "Python API" section and ``examples/api_tour.py`` show it in use.
"""

import os as _os

# MuJoCo picks its OpenGL backend when it is first imported. On a machine without a display,
# choose headless EGL (unless the user chose, e.g. MUJOCO_GL=osmesa) so that renderings work
# in-process; see gripperopt/_src/report/render.py. This runs before anything imports mujoco.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

# errors
from gripperopt._src.errors import GripperoptError

# design -> model -> grasp -> objectives (sim), loaded at once
from gripperopt._src.sim.design_space import Design
from gripperopt._src.sim.design_space import DesignError
from gripperopt._src.sim.design_space import Parameter
from gripperopt._src.sim.design_space import bounds
from gripperopt._src.sim.design_space import design_from_dict
from gripperopt._src.sim.design_space import design_from_vector
from gripperopt._src.sim.design_space import design_to_vector
from gripperopt._src.sim.design_space import finger_length_mm
from gripperopt._src.sim.design_space import load_design
from gripperopt._src.sim.design_space import parameters
from gripperopt._src.sim.design_space import random_designs
from gripperopt._src.sim.design_space import save_design
from gripperopt._src.sim.design_space import to_si
from gripperopt._src.sim.numerics import Numerics
from gripperopt._src.sim.numerics import default_config
from gripperopt._src.sim.numerics import tight_config
from gripperopt._src.sim.builder import build_spec
from gripperopt._src.sim.builder import compile_grasp_model
from gripperopt._src.sim.builder import export_mjcf
from gripperopt._src.sim.scene_cache import SceneCache
from gripperopt._src.sim.grasp import GraspResult
from gripperopt._src.sim.grasp import GraspSimulator
from gripperopt._src.sim.grasp import PATH_FORCE_SPREAD_MAX
from gripperopt._src.sim.grasp import PATH_SPREAD_MAX
from gripperopt._src.sim import linalg  # the static solve's BLAS-free pseudo-inverse
from gripperopt._src.sim import native  # the compiled kernels: native.status()
from gripperopt._src.sim.evaluate import Evaluation
from gripperopt._src.sim.evaluate import check_grasp
from gripperopt._src.sim.evaluate import evaluate
from gripperopt._src.sim.evaluate import finish_checks
from gripperopt._src.sim.evaluate import grasp
from gripperopt._src.sim.evaluate import grasp_to_dict
from gripperopt._src.sim.presets import PAPER_REPORTED
from gripperopt._src.sim.presets import preset
from gripperopt._src.sim.presets import preset_names
from gripperopt._src.sim.bench import feasible_designs
from gripperopt._src.sim.robustness import Perturbation
from gripperopt._src.sim.robustness import RobustnessResult
from gripperopt._src.sim.robustness import perturbed_samples
from gripperopt._src.sim.robustness import robustness
from gripperopt._src.sim.scenes import GraspObject
from gripperopt._src.sim.shapes import SHAPES
from gripperopt._src.sim.shapes import Shape
from gripperopt._src.sim.shapes import ShapeError
from gripperopt._src.sim.grasp_types import GRASP_TYPES
from gripperopt._src.sim.grasp_types import GraspType
from gripperopt._src.sim.grasp_types import GraspTypeError
from gripperopt._src.sim.scenes import get_object

# the grasps of a study (tasks)
from gripperopt._src.sim.task import Grasp
from gripperopt._src.sim.task import Task
from gripperopt._src.sim.task import TaskError
from gripperopt._src.sim.task import load_task
from gripperopt._src.sim.task import paper_task
from gripperopt._src.sim.task import task_from_dict

__version__ = "0.1.0"

# The names below are loaded when first used (the optimiser, the run store and the report pull
# in pymoo, pyarrow and matplotlib, which `import gripperopt` and the worker processes need not
# pay for): name -> (module, attribute; None: the module itself).
_LAZY = {
    # the result record and the best-design rule
    "CONSTRAINTS": ("gripperopt._src.opt.record", "CONSTRAINTS"),
    "FORCE_KEYS": ("gripperopt._src.opt.record", "FORCE_KEYS"),
    "OBJECTIVES": ("gripperopt._src.opt.record", "OBJECTIVES"),
    "OBJECTS": ("gripperopt._src.opt.record", "OBJECTS"),
    "STD_LIMIT_N": ("gripperopt._src.opt.selection", "STD_LIMIT_N"),
    "best_row": ("gripperopt._src.opt.selection", "best_row"),
    # runs (opt)
    "ConfigError": ("gripperopt._src.opt.optimize", "ConfigError"),
    "Interrupted": ("gripperopt._src.opt.optimize", "Interrupted"),
    "RunConfig": ("gripperopt._src.opt.optimize", "RunConfig"),
    "config_from_run": ("gripperopt._src.opt.optimize", "config_from_run"),
    "extend": ("gripperopt._src.opt.optimize", "extend"),
    "make_config": ("gripperopt._src.opt.optimize", "make_config"),
    "resume": ("gripperopt._src.opt.optimize", "resume"),
    "run_optimization": ("gripperopt._src.opt.optimize", "run_optimization"),
    "DaskRunner": ("gripperopt._src.opt.runners", "DaskRunner"),
    "LocalPoolRunner": ("gripperopt._src.opt.runners", "LocalPoolRunner"),
    "SerialRunner": ("gripperopt._src.opt.runners", "SerialRunner"),
    "make_runner": ("gripperopt._src.opt.runners", "make_runner"),
    # the closing speed (issue 33): do a grasp's fast and slow closes agree; a run's numerics
    "closing_agreement": ("gripperopt._src.sim.evaluate", "closing_agreement"),
    "closing_check": ("gripperopt._src.sim.evaluate", "closing_check"),
    "run_numerics": ("gripperopt._src.sim.numerics", "run_numerics"),
    # reading a run (the run store)
    "Run": ("gripperopt._src.opt.store", "Run"),
    "RunError": ("gripperopt._src.opt.store", "RunError"),
    "RunInfo": ("gripperopt._src.opt.store", "RunInfo"),
    "Status": ("gripperopt._src.opt.store", "Status"),
    "open_run": ("gripperopt._src.opt.store", "open_run"),
    "read_evaluations": ("gripperopt._src.opt.store", "read_evaluations"),
    "read_population": ("gripperopt._src.opt.store", "read_population"),
    "read_run": ("gripperopt._src.opt.store", "read_run"),
    # the report
    "ReportResult": ("gripperopt._src.report.document", "ReportResult"),
    "build_report": ("gripperopt._src.report.document", "build_report"),
    "best_member": ("gripperopt._src.report.summary", "best_member"),
    # the explorer page and the rule's pick on the command line
    "ExplorerResult": ("gripperopt._src.report.explorer", "ExplorerResult"),
    "PickError": ("gripperopt._src.report.explorer", "PickError"),
    "Picked": ("gripperopt._src.report.explorer", "Picked"),
    "build_explorer": ("gripperopt._src.report.explorer", "build_explorer"),
    "make_pool": ("gripperopt._src.report.explorer", "make_pool"),
    "pick_design": ("gripperopt._src.report.explorer", "pick"),
    "read_runs": ("gripperopt._src.report.explorer", "read_runs"),
    # fabrication: parts, springs, drawings, BOM (the `fab` extra: build123d, trimesh, manifold3d)
    "BuildRule": ("gripperopt._src.fab.buildable", "BuildRule"),
    "buildable_problems": ("gripperopt._src.fab.buildable", "problems"),
    "check_buildable": ("gripperopt._src.fab.fabricate", "check"),
    "FabResult": ("gripperopt._src.fab.fabricate", "FabResult"),
    "FabSettings": ("gripperopt._src.fab.settings", "FabSettings"),
    "FabricationError": ("gripperopt._src.fab.settings", "FabricationError"),
    "build_parts": ("gripperopt._src.fab.parts", "build_parts"),
    "choose_spring": ("gripperopt._src.fab.springs", "choose_spring"),
    "fab_settings_from_dict": ("gripperopt._src.fab.settings", "settings_from_dict"),
    "fabricate": ("gripperopt._src.fab.fabricate", "fabricate"),
    "load_fab_settings": ("gripperopt._src.fab.settings", "load_settings"),
    "torsion_rate": ("gripperopt._src.fab.springs", "torsion_rate"),
    # the layers' modules, for what the names above leave out (tests, benchmarks, tinkering)
    "builder": ("gripperopt._src.sim.builder", None),
    "geometry": ("gripperopt._src.sim.geometry", None),
    "scenes": ("gripperopt._src.sim.scenes", None),
    "loading_path": ("gripperopt._src.sim.loading_path", None),
    "grasp_checks": ("gripperopt._src.sim.grasp_checks", None),
    "algorithm": ("gripperopt._src.opt.algorithm", None),
    "checkpoint": ("gripperopt._src.opt.checkpoint", None),
    "deferred_checks": ("gripperopt._src.opt.deferred_checks", None),
    "optimize": ("gripperopt._src.opt.optimize", None),
    "problem": ("gripperopt._src.opt.problem", None),
    "record": ("gripperopt._src.opt.record", None),
    "selection": ("gripperopt._src.opt.selection", None),
    "robust": ("gripperopt._src.opt.robust", None),
    "runners": ("gripperopt._src.opt.runners", None),
    "store": ("gripperopt._src.opt.store", None),
    "study_bench": ("gripperopt._src.opt.study_bench", None),
    "search_quality": ("gripperopt._src.opt.search_quality", None),
    "draw": ("gripperopt._src.report.draw", None),
    "explorer": ("gripperopt._src.report.explorer", None),
    "figures": ("gripperopt._src.report.figures", None),
    "render": ("gripperopt._src.report.render", None),
    "summary": ("gripperopt._src.report.summary", None),
    "tables": ("gripperopt._src.report.tables", None),
    "cli": ("gripperopt._src.cli.main", None),
    "fab_parts": ("gripperopt._src.fab.parts", None),
    "fab_outline": ("gripperopt._src.fab.outline", None),
    "fab_bom": ("gripperopt._src.fab.bom", None),
    "versions": ("gripperopt._src.versions", None),
    "buildable": ("gripperopt._src.fab.buildable", None),
    "springs": ("gripperopt._src.fab.springs", None),
}


def __getattr__(name):
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'gripperopt' has no attribute {name!r}") from None
    import importlib

    value = importlib.import_module(module)
    if attr is not None:
        value = getattr(value, attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
