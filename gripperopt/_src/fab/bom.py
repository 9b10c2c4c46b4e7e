"""The bill of materials: parts, pins, springs, tendons (with the tendon's length at rest and in
each grasp, from the model's tendon path)."""

from __future__ import annotations

import math

import numpy as np

from ..sim.builder import FINGER_DEPTH, build_spec
from .springs import SpringRow

BOM_FIELDS = ("item", "qty", "description", "size", "file")


def tendon_lengths(design, grasps: dict) -> dict[str, float]:
    """mm: the right tendon's length in the model (fingertip pulley to the palm exit) at rest and
    at each grasp's settled angles."""
    import mujoco

    m = build_spec(design, None).compile()
    d = mujoco.MjData(m)
    jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
    ten = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "R_tendon")
    out = {}
    poses: dict[str, tuple[float, ...]] = {"rest": (0.0, 0.0, 0.0)}
    for name, g in grasps.items():
        settled = np.asarray(g.q[1], float)
        if np.all(np.isfinite(settled)):
            poses[name] = tuple(float(v) for v in settled)
    for name, q in poses.items():
        for side in ("L", "R"):
            for i in (1, 2, 3):
                d.qpos[m.jnt_qposadr[jid(f"{side}_joint{i}")]] = q[i - 1]
        mujoco.mj_forward(m, d)
        out[name] = float(d.ten_length[ten]) * 1e3
    return out


def bom_rows(parts, rows: list[SpringRow], lengths: dict[str, float], files: dict[str, str]) -> list[dict]:
    st, dm = parts.settings, parts.dims
    depth = FINGER_DEPTH * 1e3
    out = [
        {
            "item": "palm",
            "qty": 1,
            "description": "printed part (both joint 1s, stops, tendon exits)",
            "size": f"{2 * dm.L0:.1f} x {depth:.1f} x 10.0 mm",
            "file": files.get("palm", ""),
        }
    ]
    for i in (1, 2, 3):
        k = i - 1
        out.append(
            {
                "item": f"phalanx{i}",
                "qty": 2,
                "description": "printed part; the left finger's is the same part turned over (it is symmetric "
                "in the pin direction)",
                "size": f"body {dm.u1[k] - dm.u0[k]:.1f} x {dm.W:.1f} x {depth:.1f} mm",
                "file": files.get(f"phalanx{i}", ""),
            }
        )
    bodies: dict[int, list[float]] = {}  # the springs on each joint's pin, one per seat (springs.SEATS)
    for r in rows:
        if r.spring is not None:
            bodies.setdefault(r.joint, []).append(r.spring.body_mm)
    for j in (1, 2, 3):
        on_pin = bodies.get(j, [])
        length = depth + sum(b + 1.0 for b in on_pin)
        out.append(
            {
                "item": f"pin joint {j}",
                "qty": 2,
                "description": f"steel dowel pin (bore {2 * st.bore_radius:.1f} mm; R{j} = {dm.R[j - 1]:.1f} mm is "
                "the tendon's wrap radius around it)"
                + (
                    ""
                    if not on_pin
                    else "; longer by the spring's body, which sits on it beside the part"
                    if len(on_pin) == 1
                    else "; longer by both springs' bodies, one on each side of the finger"
                ),
                "size": f"d {st.pin_diameter_mm:.1f} x {length:.1f} mm",
                "file": "",
            }
        )
    for r in rows:
        if r.spring is None:
            out.append(
                {
                    "item": f"spring joint {r.joint} ({r.stiffness_set})",
                    "qty": 0 if r.S <= 0 else 2,
                    "description": r.note or "none",
                    "size": "",
                    "file": "springs.csv",
                }
            )
            continue
        sp = r.spring
        out.append(
            {
                "item": f"spring joint {r.joint} ({r.stiffness_set})",
                "qty": 2,
                "description": f"music-wire torsion spring, k = {sp.rate:.4g} N·m/rad for S = {r.S:g}"
                + (f" ({r.note})" if r.note else ""),
                "size": f"wire {sp.wire_mm:.2f}, mean coil {sp.coil_mm:.1f}, {sp.coils:g} coils, legs {sp.leg_mm:.1f} mm",
                "file": "springs.csv",
            }
        )
    for r in rows:
        if r.stiffness_set.startswith("lock"):
            out.append(
                {
                    "item": f"lock joint {r.joint} ({r.stiffness_set.split()[-1]})",
                    "qty": 2,
                    "description": "a pawl on the joint's parent part that holds the lock spring's free leg, "
                    f"engaged with the finger open for the {r.stiffness_set.split()[-1]} grasps "
                    "(not designed here: its actuation is the paper's open question)",
                    "size": "",
                    "file": "",
                }
            )
    rest = lengths.get("rest", math.nan)
    grasp_text = ", ".join(f"{k} {v:.1f} mm" for k, v in lengths.items() if k != "rest")
    out.append(
        {
            "item": "tendon",
            "qty": 2,
            "description": f"braided line; model length fingertip to palm exit: rest {rest:.1f} mm"
            + (f", {grasp_text}" if grasp_text else "")
            + "; add the run to the actuator and knots",
            "size": f"d {st.tendon_diameter_mm:.1f} mm",
            "file": "",
        }
    )
    return out
