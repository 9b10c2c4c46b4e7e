"""Named designs: the "Best" and "Average" rows of the paper's Tables II-V.

The Average rows are the means over the paper's final population, which it reports as all
feasible, so they stand for a typical member of it (not a design the GA produced).
"""

from __future__ import annotations

from .design_space import Design, DesignError, design_from_dict

_LENGTHS_FIXED = dict(L0=22.10, L1=10.00, L2=7.70, L3=7.50, L4=5.00, L5=9.50, L6=18.50, W=15.0, theta=44.50)
_JOINTS_FIXED = dict(
    R1=3.50, H1=-4.50, S1=0.010, K1=5.50, R2=4.00, H2=-3.60, S2=0.049, K2=3.20, R3=3.00, H3=-0.40, S3=0.010, K3=2.30
)
_LENGTHS_VARIABLE = dict(L0=15.00, L1=10.00, L2=6.20, L3=10.00, L4=9.80, L5=9.90, L6=5.10, W=15.0, theta=45.00)
_JOINTS_VARIABLE = dict(
    R1=3.20,
    H1=-4.50,
    SE1=0.151,
    SP1=0.000,
    K1=5.50,
    R2=3.10,
    H2=-4.50,
    SE2=0.000,
    SP2=0.077,
    K2=5.40,
    R3=4.90,
    H3=1.40,
    SE3=0.000,
    SP3=1.901,
    K3=-5.50,
)

_LENGTHS_FIXED_AVG = dict(L0=22.31, L1=9.99, L2=8.26, L3=9.06, L4=6.11, L5=9.65, L6=15.75, W=15.0, theta=44.24)
_JOINTS_FIXED_AVG = dict(
    R1=3.90, H1=-4.40, S1=0.010, K1=5.48, R2=3.58, H2=-2.57, S2=0.102, K2=4.95, R3=3.27, H3=0.25, S3=0.230, K3=0.29
)
_LENGTHS_VARIABLE_AVG = dict(L0=19.86, L1=9.97, L2=11.92, L3=8.68, L4=9.81, L5=9.48, L6=5.66, W=15.0, theta=44.80)
_JOINTS_VARIABLE_AVG = dict(
    R1=3.54,
    H1=-4.49,
    SE1=0.013,
    SP1=0.004,
    K1=5.49,
    R2=4.33,
    H2=-4.01,
    SE2=0.013,
    SP2=0.217,
    K2=5.32,
    R3=4.70,
    H3=1.35,
    SE3=0.100,
    SP3=1.911,
    K3=-3.97,
)

_PRESETS = {
    # Tables II + III, row "Best" (fixed stiffness).
    "paper-fixed-best": {"mode": "fixed", **_LENGTHS_FIXED, **_JOINTS_FIXED},
    # Tables IV + V, row "Best" (variable stiffness).
    "paper-variable-best": {"mode": "variable", **_LENGTHS_VARIABLE, **_JOINTS_VARIABLE},
    # Tables II + III, row "Average" (fixed stiffness).
    "paper-fixed-average": {"mode": "fixed", **_LENGTHS_FIXED_AVG, **_JOINTS_FIXED_AVG},
    # Tables IV + V, row "Average" (variable stiffness).
    "paper-variable-average": {"mode": "variable", **_LENGTHS_VARIABLE_AVG, **_JOINTS_VARIABLE_AVG},
}

# What the paper reports for these designs (Section III-A), in N.
PAPER_REPORTED = {
    "paper-fixed-best": {"f1": 18.5, "f2": 11.7},
    "paper-variable-best": {"f1": 16.2, "f2": 10.0},
}
PAPER_MEAN_F2_REDUCTION_PCT = 14.83  # the last populations' mean f2, variable vs fixed (Section III-A)


def preset_names() -> tuple[str, ...]:
    return tuple(_PRESETS)


def preset(name: str) -> Design:
    """The named design; raises DesignError listing the available names."""
    if name not in _PRESETS:
        raise DesignError(f"preset '{name}' not found; available: {', '.join(_PRESETS)}")
    return design_from_dict(_PRESETS[name])
