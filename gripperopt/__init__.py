"""gripperopt: simulation-based design of underactuated tendon-driven grippers.

The public surface; everything else lives under ``gripperopt._src``.
"""

import os as _os

# MuJoCo picks its OpenGL backend when it is first imported. On a machine without a display,
# choose headless EGL (unless the user chose, e.g. MUJOCO_GL=osmesa) so that renderings work
# in-process; see gripperopt/_src/render.py.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

from gripperopt._src.sim.builder import build_spec
from gripperopt._src.sim.builder import compile_grasp_model
from gripperopt._src.sim.builder import export_mjcf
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
from gripperopt._src.sim.design_space import save_design
from gripperopt._src.sim.evaluate import Evaluation
from gripperopt._src.sim.evaluate import evaluate
from gripperopt._src.sim.evaluate import grasp
from gripperopt._src.sim.grasp import GraspResult
from gripperopt._src.sim.grasp import GraspSimulator
from gripperopt._src.sim.numerics import Numerics
from gripperopt._src.sim.numerics import default_config
from gripperopt._src.sim.presets import preset
from gripperopt._src.sim.presets import preset_names

__version__ = "0.1.0"
