"""The versions of the packages whose releases can move a run's numbers, as a run records them
(config.toml's ``[versions]``), and the one line that says they changed."""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version
from typing import Mapping

# mujoco: the physics; pymoo: the search; numpy: its random numbers and linear algebra
WATCHED = ("mujoco", "pymoo", "numpy")


def package_versions() -> dict[str, str]:
    """{"gripperopt": ..., "mujoco": ..., "pymoo": ..., "numpy": ...} of this environment."""
    out = {}
    for name in ("gripperopt", *WATCHED):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "unknown"
    return out


def machine_info() -> dict[str, str]:
    """The machine facts that decide the last bits of a run's numbers besides the versions: the
    CPU (numpy's OpenBLAS picks its kernels for it when it loads: AVX2, AVX-512 and older CPUs
    give different last bits in the static solve's pseudo-inverse), and the C library (libm)."""
    cpu = "unknown"
    flags: set[str] = set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and cpu == "unknown":
                    cpu = value.strip()
                elif key.strip() == "flags":
                    flags = set(value.split())
                    break
    except OSError:
        cpu = platform.processor() or "unknown"
    simd = "avx512f" if "avx512f" in flags else ("avx2" if "avx2" in flags else ("sse" if flags else "unknown"))
    libc, libc_version = platform.libc_ver()
    return {"arch": platform.machine(), "cpu": cpu, "simd": simd, "libc": f"{libc} {libc_version}".strip() or "unknown"}


def _changed(recorded, now: Mapping[str, str], keys) -> tuple[str, str] | None:
    """("k1 old, k2 old", "k1 new, k2 new") over the ``keys`` whose recorded value differs from
    ``now``; None when none does or nothing was recorded."""
    if not isinstance(recorded, Mapping):
        return None
    changed = [k for k in keys if k in recorded and str(recorded[k]) != now[k]]
    if not changed:
        return None
    return ", ".join(f"{k} {recorded[k]}" for k in changed), ", ".join(f"{k} {now[k]}" for k in changed)


def machine_drift(recorded: Mapping[str, str] | None, *, what: str = "this run") -> str:
    """One line when ``recorded`` (a run's ``machine`` table) has another architecture, SIMD
    class or C library than this machine; '' otherwise (another CPU model of the same class
    gives the same bits)."""
    diff = _changed(recorded, machine_info(), ("arch", "simd", "libc"))
    if diff is None:
        return ""
    return (
        f"{what} was made on a machine with {diff[0]} and is read on one with {diff[1]}; its numbers agree "
        "to about 1e-11 relative per evaluation, but a resumed search can take another path"
    )


def version_drift(recorded: Mapping[str, str] | None, *, what: str = "this run") -> str:
    """One line naming every watched package whose version differs from the one ``recorded``
    (a run's ``versions`` table): "this run was made with mujoco 4.0.1 and is read now with
    mujoco 4.1.0; ..."; '' when none differs or nothing was recorded."""
    diff = _changed(recorded, package_versions(), WATCHED)
    if diff is None:
        return ""
    return (
        f"{what} was made with {diff[0]} and is read now with {diff[1]}; a resumed or re-simulated run "
        "need not reproduce its numbers bit for bit"
    )
