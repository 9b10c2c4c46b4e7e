"""The compiled kernels: the static solve (``_static_native.c``), the contact sums
(``_contacts_native.c``) and the start-height gaps (``_gaps_native.c``), one library
(``_kernels*.so``, built by setup.py) loaded with ctypes, or the reason it is not.

Why a fallback and not an error: the library is an optional build product (setup.py) and the
Python paths (grasp.py + linalg.py; geometry.py's numpy gaps; grasp.py's measure) give the same bits, only slower, so a
missing or unusable library costs time, never answers. ``GRIPPEROPT_NATIVE=0`` forces the Python paths.

The library must have been compiled against the MuJoCo the bindings run (the struct layouts of
mjModel and mjData are read directly) and linked to the same libmujoco file: both are checked
when it loads, and a mismatch falls back with the reason in ``status()``.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from pathlib import Path

import mujoco

from ..errors import GripperoptError

ENV = "GRIPPEROPT_NATIVE"
# The library's calling convention (_static_native.c's gripperopt_abi): a library built from older
# sources, whose functions take other arguments, is refused (2: the static solve's ``warm``).
ABI = 2
_NAME = "_kernels"  # setup.py's extension name; before 2026-12-23 "_static_native"
# What the library holds: each kernel's name (the words of status()) and its C source; each one's
# Python form runs where the library does not load (all three or none).
KERNELS = (
    ("static solve", "_static_native.c"),
    ("contact sums", "_contacts_native.c"),
    ("start-height gaps", "_gaps_native.c"),
)
_HERE = Path(__file__).resolve().parent


class NativeSettingError(GripperoptError, ValueError):
    """GRIPPEROPT_NATIVE has a value other than 0 or 1 (one line, exit code 2 from the CLI)."""


_lib: ctypes.CDLL | None = None
_reason = ""
_loaded = False


def library_path() -> Path | None:
    """The built library next to this module (setuptools names it like an extension module)."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        p = _HERE / f"{_NAME}{suffix}"
        if p.exists():
            return p
    return None


def _load() -> tuple[ctypes.CDLL | None, str]:
    flag = os.environ.get(ENV, "1").strip().lower()
    if flag in ("0", "false", "no", "off"):
        return None, f"{ENV}={os.environ[ENV]} forces it"
    if flag not in ("1", "true", "yes", "on", ""):
        raise NativeSettingError(
            f"{ENV} = {os.environ[ENV]!r}: allowed are 0 (the Python kernels) or 1 (the compiled ones where built)"
        )
    path = library_path()
    if path is None:
        return None, (
            f"the compiled library {_NAME}*.so is not built (build it with "
            "`pip install --no-deps --no-build-isolation -e .` with gcc)"
        )
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as e:
        return None, f"{path.name} does not load ({e})"
    try:
        lib.gripperopt_mujoco_header_version.restype = ctypes.c_int
        lib.gripperopt_mujoco_version_string.restype = ctypes.c_char_p
        header = int(lib.gripperopt_mujoco_header_version())
        linked = lib.gripperopt_mujoco_version_string().decode()
    except AttributeError as e:
        return None, f"{path.name} is not gripperopt's kernels ({e})"
    try:
        lib.gripperopt_abi.restype = ctypes.c_int
        abi = int(lib.gripperopt_abi())
    except AttributeError:
        abi = 1  # before the calling convention had a number
    if abi != ABI:
        return None, (
            f"{path.name} is built from older sources (calling convention {abi}, this code needs {ABI}): "
            "rebuild it with `pip install --no-deps --no-build-isolation -e .`"
        )
    if header != mujoco.mj_version() or linked != mujoco.mj_versionString():
        return None, (
            f"{path.name} was built for mujoco {header} (linked {linked}), the bindings run "
            f"{mujoco.mj_versionString()}: rebuild it with `pip install --no-deps --no-build-isolation -e .`"
        )
    dbl = ctypes.POINTER(ctypes.c_double)
    lib.gripperopt_static_solve.restype = ctypes.c_int
    lib.gripperopt_static_solve.argtypes = [
        ctypes.c_void_p,
        ctypes.c_void_p,
        dbl,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_double,
        ctypes.c_double,
        ctypes.c_double,
        dbl,
        ctypes.c_int,
        ctypes.POINTER(ctypes.c_int),
        ctypes.POINTER(ctypes.c_longlong),
    ]
    lib.gripperopt_pinv.restype = None
    lib.gripperopt_pinv.argtypes = [dbl, ctypes.c_int, ctypes.c_int, ctypes.c_double, dbl]
    lib.gripperopt_max_nv.restype = ctypes.c_int
    try:
        lib.gripperopt_circle_quads_gaps.restype = None
        ptr = ctypes.c_void_p  # numpy arrays' .ctypes.data (geometry.py)
        lib.gripperopt_circle_quads_gaps.argtypes = [ptr, ctypes.c_int, ctypes.c_double, ptr, ctypes.c_int, ptr]
        lib.gripperopt_quad_quads_gaps.restype = None
        lib.gripperopt_quad_quads_gaps.argtypes = [ptr, ptr, ctypes.c_int, ptr, ctypes.c_int, ptr]
        lib.gripperopt_contact_forces.restype = None
        lib.gripperopt_contact_forces.argtypes = [ptr, ctypes.c_int, ptr, ptr, ptr]
    except AttributeError as e:
        return (
            None,
            f"{path.name} is built from older sources ({e}): rebuild it with `pip install --no-deps --no-build-isolation -e .`",
        )
    return lib, ""


def library() -> ctypes.CDLL | None:
    """The loaded library, or None (then ``status()`` says why). Loaded once per process; the
    environment variable is read then."""
    global _lib, _reason, _loaded
    if not _loaded:
        _lib, _reason = _load()
        _loaded = True
    return _lib


def reload() -> ctypes.CDLL | None:
    """Forgets the last load and loads again (after changing GRIPPEROPT_NATIVE; tests)."""
    global _loaded
    _loaded = False
    return library()


def kernel_names() -> str:
    """``static solve, contact sums and start-height gaps``: the kernels, in words."""
    names = [k for k, _ in KERNELS]
    return ", ".join(names[:-1]) + " and " + names[-1]


def status() -> str:
    """One line for users: whether this process runs the kernels compiled or in Python, naming each,
    and why not the compiled ones (config.toml's ``[machine]`` records it, ``--version`` prints it)."""
    path = library_path()
    if library() is not None and path is not None:
        return f"{kernel_names()}: compiled (C, {path.name}, mujoco {mujoco.mj_versionString()})"
    return f"{kernel_names()}: Python (the compiled ones are not used: {_reason})"
