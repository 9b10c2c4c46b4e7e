"""The optional compiled kernels: the static solve, contact sums and start-height gaps, one library
(gripperopt/_src/sim/_kernels*.so, from _static_native.c, _contacts_native.c and _gaps_native.c;
native.KERNELS); everything else is in pyproject.toml.

Why a setuptools build step: the set-up (scripts/setup.sh, .ci/run) ends with
``pip install --no-deps --no-build-isolation -e .``, which runs it with the locked mujoco
installed, so the library is compiled against that mujoco's headers and linked to exactly the
``libmujoco.so.<version>`` file the bindings load (one MuJoCo in the process). It is a plain C
shared library loaded with ctypes (no Python.h, so no python3-dev is needed). If mujoco, its
headers or a C compiler are missing, or the build fails, the install goes on without it and
gripperopt uses the Python paths (native.py says so); nothing else depends on it.
"""

from __future__ import annotations

import glob
import os
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

NATIVE = "gripperopt._src.sim._kernels"  # native.py's _NAME
# The bits must be the Python path's (docs/model.md, "The BLAS-free static solve"): no fused
# multiply-add contraction (gcc contracts by default where the CPU has FMA, e.g. on ARM), no
# fast-math reassociation.
CFLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math", "-std=c99", "-fvisibility=default"]


def _mujoco_paths() -> tuple[str, str]:
    """(include dir, path of libmujoco.so.<version>) of the installed mujoco wheel."""
    import mujoco  # the build runs without isolation: the locked mujoco

    root = os.path.dirname(mujoco.__file__)
    lib = os.path.join(root, f"libmujoco.so.{mujoco.__version__}")
    if not os.path.exists(lib):
        found = sorted(glob.glob(os.path.join(root, "libmujoco.so*")))
        if not found:
            raise RuntimeError(f"no libmujoco.so* in {root}")
        lib = found[0]
    include = os.path.join(root, "include")
    if not os.path.exists(os.path.join(include, "mujoco", "mujoco.h")):
        raise RuntimeError(f"no mujoco/mujoco.h under {include}")
    return include, lib


class OptionalNativeBuild(build_ext):
    """Builds the kernels against the installed mujoco, or skips them with one line."""

    def build_extension(self, ext: Extension) -> None:
        try:
            include, lib = _mujoco_paths()
            ext.include_dirs = [include]
            # link to the file itself (its soname: at run time the copy the bindings loaded); where it
            # is looked up otherwise: next to an installed wheel's (site-packages/mujoco, $ORIGIN
            # being site-packages/gripperopt/_src/sim), then the build's (an editable install)
            ext.extra_link_args = [lib, "-Wl,-rpath,$ORIGIN/../../../mujoco", f"-Wl,-rpath,{os.path.dirname(lib)}"]
            ext.extra_compile_args = CFLAGS
            super().build_extension(ext)
        except Exception as e:  # noqa: BLE001 - optional: the Python path is the fallback
            print(
                f"gripperopt: the compiled kernels were not built ({type(e).__name__}: {e}); "
                "the Python paths will be used",
                file=sys.stderr,
            )

    def get_outputs(self) -> list[str]:
        return [p for p in super().get_outputs() if os.path.exists(p)]


setup(
    ext_modules=[
        Extension(
            NATIVE,
            sources=[
                "gripperopt/_src/sim/_static_native.c",
                "gripperopt/_src/sim/_gaps_native.c",
                "gripperopt/_src/sim/_contacts_native.c",
            ],
            optional=True,
        )
    ],
    cmdclass={"build_ext": OptionalNativeBuild},
)
