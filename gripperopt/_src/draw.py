"""A 2-D, to-scale schematic of a design in the style of the paper's Fig. 1.

Palm and phalanges are red boxes, joints magenta circles with a black dot at
the rotation point, tendons green (pulley -> pulley, wrapping a joint circle on
its inner side where the straight line would cut it, and down into the palm).
The right finger carries the parameter labels (L0..L6, H, K, R, theta).

Everything is drawn in millimetres in the world x-z plane of
:mod:`gripperopt._src.geometry` (x across the palm, z up, palm top at z = 0).
Only the Agg backend of matplotlib is used, so this works without a display.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")  # no display; must precede pyplot
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Arc, Circle, Polygon, Rectangle  # noqa: E402

from .design_space import Design, to_si  # noqa: E402
from .geometry import FingerLayout, finger_layout, phalanx_corners, phalanx_frames  # noqa: E402

MM = 1e3  # m -> mm
PHALANX_RED = "#d62728"
JOINT_MAGENTA = "#e377c2"
TENDON_GREEN = "#2ca02c"
PALM_GREY = "#8c8c8c"
PALM_THICKNESS_MM = 10.0  # as in the model builder


def _tangent_points(p: np.ndarray, c: np.ndarray, r: float) -> list[np.ndarray]:
    """The two tangent points on circle (c, r) seen from point p, each shape (2,); [] if p is inside."""
    d = p - c
    dist = float(np.hypot(*d))
    if dist <= r:
        return []
    a = math.acos(r / dist)
    base = math.atan2(d[1], d[0])
    return [c + r * np.array([math.cos(base + s * a), math.sin(base + s * a)]) for s in (+1, -1)]


def _segment_hits_circle(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float) -> bool:
    ab = b - a
    t = float(np.clip(np.dot(c - a, ab) / max(np.dot(ab, ab), 1e-18), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - c))) < r


def _wrap(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float, inner: np.ndarray) -> np.ndarray:
    """Polyline (k, 2) from a to b, wrapping circle (c, r) on the ``inner`` side when the chord cuts it."""
    if not _segment_hits_circle(a, b, c, r):
        return np.vstack([a, b])
    ta = _tangent_points(a, c, r)
    tb = _tangent_points(b, c, r)
    if not ta or not tb:
        return np.vstack([a, b])
    t1 = max(ta, key=lambda t: float(np.dot(t - c, inner)))
    t2 = max(tb, key=lambda t: float(np.dot(t - c, inner)))
    a1 = math.atan2(*(t1 - c)[::-1])
    a2 = math.atan2(*(t2 - c)[::-1])
    # go the short way round, which is the inner side for the chosen tangents
    da = (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
    ang = a1 + np.linspace(0.0, da, 16)
    arc = c + r * np.column_stack([np.cos(ang), np.sin(ang)])
    return np.vstack([a, arc, b])


def tendon_path(layout: FingerLayout, q: Sequence[float], side: int = +1) -> np.ndarray:
    """World (x, z) polyline of one finger's tendon in metres, shape (k, 2), fingertip first."""
    frames = phalanx_frames(layout, q, side)
    pts = []
    for (o, u, n), ph in zip(frames, layout.phalanges):
        pa = o + ph.u0 * u + ph.n_pulley * n
        pb = o + ph.u1 * u + ph.n_pulley * n
        pts.append((pa, pb, o, n))
    ex = np.array([side * layout.tendon_exit[0], layout.tendon_exit[1]])
    path = [pts[2][1], pts[2][0]]
    # joint i+1's circle sits between phalanx i's distal pulley and phalanx i+1's proximal one
    for i in (2, 1, 0):
        start = pts[i][0]
        end = pts[i - 1][1] if i > 0 else ex
        c, n = pts[i][2], pts[i][3]
        seg = _wrap(start, end, c, layout.radii[i], n)
        path.extend(seg[1:])
        if i > 0:
            path.append(pts[i - 1][0])
    return np.array(path)


def _dim(ax, p0: np.ndarray, p1: np.ndarray, label: str, *, offset: np.ndarray, color="k", fontsize=7) -> None:
    """A dimension arrow between two points (mm) shifted by ``offset`` (mm), with a label."""
    a, b = p0 + offset, p1 + offset
    ax.annotate("", xy=b, xytext=a, arrowprops=dict(arrowstyle="<->", lw=0.6, color=color, shrinkA=0, shrinkB=0))
    for p, q in ((p0, a), (p1, b)):
        ax.plot([p[0], q[0]], [p[1], q[1]], lw=0.3, color="0.5")
    m = (a + b) / 2 + 0.6 * offset / max(np.hypot(*offset), 1e-9) * 2.0
    ax.text(m[0], m[1], label, fontsize=fontsize, ha="center", va="center", color=color)


def draw_design(
    design: Design,
    *,
    q: Sequence[float] | None = None,
    labels: bool = True,
    title: str | None = None,
    ax=None,
) -> Figure:
    """Draws ``design`` to scale (mm) in joint pose ``q`` (shape (3,), rad; rest pose by default).

    Returns the matplotlib figure (Agg). Both fingers use the same ``q``
    (mirrored); only the right finger carries labels.
    """
    lay = finger_layout(to_si(design, "cylinder"))
    q = (0.0, 0.0, 0.0) if q is None else tuple(float(v) for v in q)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=150)
    else:
        fig = ax.figure
    L0 = lay.palm_half * MM
    ax.add_patch(Rectangle((-L0, -PALM_THICKNESS_MM), 2 * L0, PALM_THICKNESS_MM, fc=PALM_GREY, ec="k", lw=0.8, alpha=0.6))
    for side in (-1, +1):
        corners = phalanx_corners(lay, q, side) * MM
        for rect in corners:
            ax.add_patch(Polygon(rect, closed=True, fc="none", ec=PHALANX_RED, lw=1.5))
        frames = phalanx_frames(lay, q, side)
        for (o, _, _), r in zip(frames, lay.radii):
            ax.add_patch(Circle(o * MM, r * MM, fc="none", ec=JOINT_MAGENTA, lw=1.3))
            ax.plot(*(o * MM), "k.", ms=3)
        path = tendon_path(lay, q, side) * MM
        ax.plot(path[:, 0], path[:, 1], color=TENDON_GREEN, lw=1.1)
        for (o, u, n), ph in zip(frames, lay.phalanges):
            for uu in (ph.u0, ph.u1):
                p = (o + uu * u + ph.n_pulley * n) * MM
                ax.plot(*p, "o", color=TENDON_GREEN, ms=2.5)
    if labels:
        _label_right_finger(ax, design, lay, q)
    pts = np.vstack([phalanx_corners(lay, q, s).reshape(-1, 2) * MM for s in (-1, 1)])
    pad = 12.0
    ax.set_xlim(min(pts[:, 0].min(), -L0) - pad, max(pts[:, 0].max(), L0) + pad)
    ax.set_ylim(-PALM_THICKNESS_MM - 25.0, pts[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.grid(True, lw=0.2, alpha=0.5)
    ax.set_title(title if title is not None else f"{design.mode} stiffness design (to scale)", fontsize=9)
    fig.tight_layout()
    return fig


def _label_right_finger(ax, design: Design, lay: FingerLayout, q) -> None:
    v = design.values
    L0 = lay.palm_half * MM
    _dim(ax, np.array([0.0, -PALM_THICKNESS_MM]), np.array([L0, -PALM_THICKNESS_MM]), f"L0={v['L0']:.1f}",
         offset=np.array([0.0, -5.0]))
    frames = phalanx_frames(lay, q, +1)
    w2 = lay.width / 2
    for i, ((o, u, n), ph) in enumerate(zip(frames, lay.phalanges)):
        j = i + 1
        o_mm, u_mm, n_mm = o * MM, u, n
        out = -(w2 - ph.n_centre * 1.0) * MM - 4.0  # outer side of phalanx, a little beyond
        off = n_mm * out

        def at(uu, nn=0.0):
            return o_mm + uu * MM * u_mm + nn * MM * n_mm

        gap_name, half_name = f"L{2 * i + 1}", f"L{2 * i + 2}"
        _dim(ax, at(0.0), at(ph.u0), gap_name, offset=off, fontsize=6)
        _dim(ax, at(ph.u0), at(ph.u1), f"2{half_name}", offset=off, fontsize=6)
        if ph.next_joint is not None:
            _dim(ax, at(ph.u1), at(ph.next_joint[0]), f"L{2 * i + 3}", offset=off, fontsize=6)
        # R: a radius line toward the outer side-down, H: centre line to rotation point
        r = lay.radii[i] * MM
        d = -(u_mm + n_mm) / math.sqrt(2)
        ax.plot([o_mm[0], o_mm[0] + r * d[0]], [o_mm[1], o_mm[1] + r * d[1]], color=JOINT_MAGENTA, lw=0.6)
        ax.text(o_mm[0] + 1.6 * r * d[0] + 2.0, o_mm[1] + 1.6 * r * d[1], f"R{j}", fontsize=6, color="purple",
                ha="left", va="center")
        c = at(0.0, ph.n_centre)
        ax.plot([c[0], o_mm[0]], [c[1], o_mm[1]], color="k", lw=0.6, ls=":")
        ax.text(*(at(0.0, ph.n_centre) + np.array([1.0, -2.5])), f"H{j}", fontsize=6, ha="left")
        # K: pulley offset from the centre line, at the distal end
        pc, pk = at(ph.u1, ph.n_centre), at(ph.u1, ph.n_pulley)
        ax.plot([pc[0], pk[0]], [pc[1], pk[1]], color=TENDON_GREEN, lw=0.6, ls="--")
        ax.text(*(pk + 1.5 * u_mm * 1.0 + np.array([0.5, 0.0])), f"K{j}", fontsize=6, color="darkgreen")
    # theta: angle of the first phalanx from the palm normal, at joint 1
    o, u, _ = frames[0]
    rr = 14.0
    phi = math.degrees(math.atan2(u[1], u[0]))
    ax.add_patch(Arc(o * MM, 2 * rr, 2 * rr, theta1=min(phi, 90.0), theta2=max(phi, 90.0), color="b", lw=0.7))
    ax.plot([o[0] * MM, o[0] * MM], [0.0, rr + 4.0], color="b", lw=0.4, ls="--")
    mid = math.radians((phi + 90.0) / 2)
    ax.text(o[0] * MM + (rr + 3.0) * math.cos(mid), (rr + 3.0) * math.sin(mid), f"θ={design['theta']:.1f}°",
            fontsize=6, color="b")


def design_png(design: Design, path: str | Path | None = None, **kwargs) -> bytes:
    """The schematic of :func:`draw_design` as PNG bytes; also written to ``path`` when given."""
    fig = draw_design(design, **kwargs)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    data = buf.getvalue()
    if path is not None:
        Path(path).write_bytes(data)
    return data


__all__ = ["draw_design", "design_png", "tendon_path"]
