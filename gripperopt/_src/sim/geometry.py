"""Planar finger geometry, in SI, shared by the model builder, the scenes and the drawing.

Every point of a phalanx is given in that phalanx's frame as (u, n): u along
the finger axis measured from the phalanx's proximal joint rotation point, n
across the finger toward the inner (flexor, object-facing) side, measured from
that joint's rotation point. Following ``model-conventions.md``:

* phalanx i spans u in [L_{2i-1}, L_{2i-1} + 2 L_{2i}] of its own frame;
* the phalanges share one centre line in the straight pose, which sits at
  n = +H_i from joint i's rotation point (H_i < 0: the rotation point lies on
  the inner side of the centre line), so the inner face is at n = W/2 + H_i;
* the tendon pulleys of phalanx i sit at both ends of the phalanx, K_i off the
  centre line toward the inner side (n = H_i + K_i);
* joint i+1 sits L_{2i+1} beyond the end of phalanx i, at n = H_i - H_{i+1}.

(H's sign was the opposite before 2026-12-14; see docs/model.md.)

World frame: x across the palm, z along the palm normal. The right finger's
joint 1 is at (+L0, 0); the left finger is its mirror image. A finger whose
joint angles are q (flexion positive) has its phalanx i axis at the angle
phi_i = theta - (q_1 + ... + q_i) from +z, outward positive.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .design_space import DesignSI


@dataclasses.dataclass(frozen=True)
class PhalanxLayout:
    """Phalanx i in its own joint frame (u, n), metres."""

    u0: float  # proximal end
    u1: float  # distal end
    n_centre: float  # centre line
    n_pulley: float  # both pulleys
    next_joint: tuple[float, float] | None  # (u, n) of joint i+1, None for phalanx 3


@dataclasses.dataclass(frozen=True)
class FingerLayout:
    """One finger of a design: phalanges, joint circles, limits, palm exit (SI)."""

    phalanges: tuple[PhalanxLayout, ...]
    radii: tuple[float, ...]
    q_max: tuple[float, ...]  # flexion limits, rad
    width: float
    palm_half: float
    theta: float
    tendon_exit: tuple[float, float]  # (x, z) in the world, right finger

    @property
    def reach(self) -> float:
        """An upper bound (m) on the distance from joint 1 to any point of the finger, in any pose:
        the joint-to-joint distances up to a phalanx plus that phalanx's farthest corner."""
        return self.reach_from(0)

    def reach_from(self, joint: int) -> float:
        """``reach`` from joint ``joint`` + 1 (0-based) to any point of the phalanges it moves."""
        best = along = 0.0
        for ph in self.phalanges[joint:]:
            corner = math.hypot(max(abs(ph.u0), abs(ph.u1)), abs(ph.n_centre) + self.width / 2)
            best = max(best, along + corner)
            if ph.next_joint is not None:
                along += math.hypot(*ph.next_joint)
        return best


# The tendon leaves joint 1's circle downward into the palm, tangent to the
# circle's inner side, and runs to the actuator below. 20 mm below the palm
# top is deep enough that the last straight segment is vertical for every
# design in the bounds (the pulley of phalanx 1 is at most 10 mm from joint 1).
TENDON_EXIT_DEPTH = 0.020


def finger_layout(d: DesignSI) -> FingerLayout:
    L, H, K, W = d.L, d.H, d.K, d.W
    phalanges = []
    for i in range(3):
        gap, half = L[2 * i + 1], L[2 * i + 2]
        nxt = None
        if i < 2:
            nxt = (gap + 2 * half + L[2 * i + 3], H[i] - H[i + 1])
        phalanges.append(PhalanxLayout(u0=gap, u1=gap + 2 * half, n_centre=H[i], n_pulley=H[i] + K[i], next_joint=nxt))
    # Flexion limits from the geometry (derivation in docs/model.md):
    # joint 1: phalanx 1's inner proximal corner (u = L1, n = W/2 + H1) reaches the palm top
    # (z = 0): tan(phi) = -L1 / (W/2 + H1), and q1 = theta - phi.
    # joints 2, 3: the inner faces of the two phalanges, each at n = W/2 + H and a gap L
    # from the joint, meet at their corners when tan(q/2) = L / (W/2 + H).
    a = [W / 2 + h for h in H]  # inner face offset from each joint, >= 3 mm for all designs
    q1 = d.theta + math.atan2(L[1], a[0])
    q2 = 2 * math.atan2(L[3], a[1])
    q3 = 2 * math.atan2(L[5], a[2])
    return FingerLayout(
        phalanges=tuple(phalanges),
        radii=tuple(d.R),
        q_max=(q1, q2, q3),
        width=W,
        palm_half=L[0],
        theta=d.theta,
        tendon_exit=(L[0] - d.R[0], -TENDON_EXIT_DEPTH),
    )


def _frames(
    layout: FingerLayout, q, side: int
) -> list[tuple[tuple[float, float], tuple[float, float], tuple[float, float]]]:
    """:func:`phalanx_frames` in Python floats (the same operations, so the same bits; a scene load
    computes the open hand's corners, where numpy's per-call cost on 2-vectors was ~50 us)."""
    ox, oz = side * layout.palm_half, 0.0
    phi = layout.theta
    frames = []
    for i, ph in enumerate(layout.phalanges):
        phi = phi - q[i]
        u = (side * math.sin(phi), math.cos(phi))
        n = (-side * math.cos(phi), math.sin(phi))
        frames.append(((ox, oz), u, n))
        if ph.next_joint is not None:
            a, b = ph.next_joint
            ox, oz = ox + a * u[0] + b * n[0], oz + a * u[1] + b * n[1]
    return frames


def phalanx_frames(layout: FingerLayout, q, side: int = +1) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """World (x, z) frames of the three phalanges: [(origin, u_dir, n_dir)] each of shape (2,).

    ``side`` is +1 for the right finger and -1 for the left one.
    """
    return [(np.array(o), np.array(u), np.array(n)) for o, u, n in _frames(layout, q, side)]


def phalanx_corners(layout: FingerLayout, q, side: int = +1) -> np.ndarray:
    """Corners of the three phalanx rectangles in the world, shape (3, 4, 2)."""
    half_w = layout.width / 2
    out = []
    for ((ox, oz), (ux, uz), (nx, nz)), ph in zip(_frames(layout, q, side), layout.phalanges):
        for uu, nn in ((ph.u0, -half_w), (ph.u1, -half_w), (ph.u1, half_w), (ph.u0, half_w)):
            w = ph.n_centre + nn
            out.append((ox + uu * ux + w * nx, oz + uu * uz + w * nz))
    return np.array(out).reshape(3, 4, 2)


def _dot(p: np.ndarray, a: np.ndarray) -> np.ndarray:
    """p . a over the last axis of length 2, elementwise (no BLAS: the same bits for any batch)."""
    return p[..., 0] * a[..., 0] + p[..., 1] * a[..., 1]


def _unit(v: np.ndarray) -> np.ndarray:
    """``v`` (..., 2) scaled to unit length along its last axis."""
    return v / np.sqrt(_dot(v, v))[..., None]


def _circle_quads_gaps_numpy(centres: np.ndarray, radius: float, quads: np.ndarray) -> np.ndarray:
    """Smallest distance from circles of ``radius`` at ``centres`` (K, 2) to any of the convex quads
    ``quads`` (R, 4, 2, corners in order), shape (K,): > 0 apart, <= 0 overlapping (minus the
    centre's depth inside a quad). All quads in one batch of array operations; every one
    elementwise, as ``_gaps_native.c`` does them."""
    o = quads[:, 0][:, None, :]  # (R, 1, 2)
    e1, e3 = quads[:, 1][:, None, :] - o, quads[:, 3][:, None, :] - o
    l1, l3 = np.sqrt(_dot(e1, e1)), np.sqrt(_dot(e3, e3))  # (R, 1)
    a1, a3 = e1 / l1[..., None], e3 / l3[..., None]
    p = centres[None, :, :] - o  # (R, K, 2)
    s_raw, t_raw = _dot(p, a1), _dot(p, a3)
    s, t = np.clip(s_raw, 0, l1), np.clip(t_raw, 0, l3)
    d = p - s[..., None] * a1 - t[..., None] * a3  # centre minus its closest point of the quad
    dist = np.sqrt(_dot(d, d))
    inside = (s_raw > 0) & (s_raw < l1) & (t_raw > 0) & (t_raw < l3)
    return np.where(inside, -dist - radius, dist - radius).min(axis=0)


def _quad_quads_gaps_numpy(a: np.ndarray, shifts: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Smallest separating-axis gap between quad ``a`` (4, 2) moved by each row of ``shifts`` (K, 2)
    and any of the quads ``quads`` (R, 4, 2), shape (K,): > 0 apart, <= 0 touching or overlapping."""
    own = _unit(np.stack([a[1] - a[0], a[2] - a[1]]))  # (2, 2): a moved keeps its axes
    theirs = _unit(np.stack([quads[:, 1] - quads[:, 0], quads[:, 2] - quads[:, 1]], axis=1))  # (R, 2, 2)
    axes = np.concatenate([np.broadcast_to(own, theirs.shape), theirs], axis=1)  # (R, 4, 2)
    pa = _dot(a[None, :, None, :], axes[:, None, :, :])  # (R, 4 corners, 4 axes)
    pb = _dot(quads[:, :, None, :], axes[:, None, :, :])
    off = _dot(shifts[None, :, None, :], axes[:, None, :, :])  # (R, K, 4)
    gaps = np.maximum(
        pb.min(1)[:, None, :] - (pa.max(1)[:, None, :] + off), (pa.min(1)[:, None, :] + off) - pb.max(1)[:, None, :]
    )
    return gaps.max(axis=2).min(axis=0)


def _native_gaps():
    """The compiled gap scans (native.py's library), or None."""
    from . import native

    return native.library()


def circle_quads_gaps(centres: np.ndarray, radius: float, quads: np.ndarray) -> np.ndarray:
    """Smallest distance from circles of ``radius`` at ``centres`` (K, 2) to any of the convex quads
    ``quads`` (R >= 1, 4, 2, corners in order), shape (K,): > 0 apart, <= 0 overlapping (minus the
    centre's depth inside a quad). Compiled (``_gaps_native.c``) where built, else numpy: the same
    bits (tests/test_native_kernels.py)."""
    lib = _native_gaps()
    if lib is None:
        return _circle_quads_gaps_numpy(centres, radius, quads)
    c = np.ascontiguousarray(centres, dtype=np.float64)
    q = np.ascontiguousarray(quads, dtype=np.float64)
    out = np.empty(len(c))
    lib.gripperopt_circle_quads_gaps(c.ctypes.data, len(c), float(radius), q.ctypes.data, len(q), out.ctypes.data)
    return out


def quad_quads_gaps(a: np.ndarray, shifts: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Smallest separating-axis gap between quad ``a`` (4, 2) moved by each row of ``shifts`` (K, 2)
    and any of the quads ``quads`` (R >= 1, 4, 2), shape (K,): > 0 apart, <= 0 touching or
    overlapping. Compiled where built, else numpy, as :func:`circle_quads_gaps`."""
    lib = _native_gaps()
    if lib is None:
        return _quad_quads_gaps_numpy(a, shifts, quads)
    a = np.ascontiguousarray(a, dtype=np.float64)
    sh = np.ascontiguousarray(shifts, dtype=np.float64)
    q = np.ascontiguousarray(quads, dtype=np.float64)
    out = np.empty(len(sh))
    lib.gripperopt_quad_quads_gaps(a.ctypes.data, sh.ctypes.data, len(sh), q.ctypes.data, len(q), out.ctypes.data)
    return out
