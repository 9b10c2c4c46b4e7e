"""A 2-D, to-scale schematic of a design in the style of the paper's Fig. 1.

Palm and phalanges are red boxes, joints magenta circles with a black dot at
the rotation point, tendons green (pulley -> pulley, wrapping a joint circle on
its inner side where the straight line would cut it, and down into the palm).
The right finger carries the lengths (L0..L6, theta), the left one the joint
parameters (R, H, K, the stiffness), the width W, each label in a column beside the drawing with a leader.

Everything is drawn in millimetres in the world x-z plane of
:mod:`gripperopt._src.sim.geometry` (x across the palm, z up, palm top at z = 0).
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

from ..sim.builder import PALM_THICKNESS  # noqa: E402
from ..sim.design_space import Design, to_si  # noqa: E402
from ..sim.geometry import FingerLayout, finger_layout, phalanx_corners, phalanx_frames  # noqa: E402

MM = 1e3  # m -> mm
PHALANX_RED = "#d62728"
JOINT_MAGENTA = "#e377c2"
TENDON_GREEN = "#2ca02c"
PALM_GREY = "#8c8c8c"
PALM_THICKNESS_MM = PALM_THICKNESS * MM  # as in the model builder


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
    (mirrored); the right finger carries the lengths, the left one R, H and K.
    """
    lay = finger_layout(to_si(design, None))  # the geometry; the stiffness set does not matter here
    q = (0.0, 0.0, 0.0) if q is None else tuple(float(v) for v in q)
    if ax is None:
        fig, ax = plt.subplots(figsize=(10.0, 6.4), dpi=110)
    else:
        fig = ax.figure
    L0 = lay.palm_half * MM
    ax.add_patch(
        Rectangle((-L0, -PALM_THICKNESS_MM), 2 * L0, PALM_THICKNESS_MM, fc=PALM_GREY, ec="k", lw=0.8, alpha=0.6)
    )
    for side in (-1, +1):
        corners = phalanx_corners(lay, q, side) * MM
        for rect in corners:
            ax.add_patch(Polygon(rect, closed=True, fc="none", ec=PHALANX_RED, lw=1.5))
        frames = phalanx_frames(lay, q, side)
        for (o, _, _), r in zip(frames, lay.radii):
            ax.add_patch(Circle((float(o[0] * MM), float(o[1] * MM)), r * MM, fc="none", ec=JOINT_MAGENTA, lw=1.3))
            ax.plot(*(o * MM), "k.", ms=3)
        path = tendon_path(lay, q, side) * MM
        ax.plot(path[:, 0], path[:, 1], color=TENDON_GREEN, lw=1.1)
        for (o, u, n), ph in zip(frames, lay.phalanges):
            for uu in (ph.u0, ph.u1):
                p = (o + uu * u + ph.n_pulley * n) * MM
                ax.plot(*p, "o", color=TENDON_GREEN, ms=2.5)
    pts = np.vstack([phalanx_corners(lay, q, s).reshape(-1, 2) * MM for s in (-1, 1)])
    pad = 12.0
    x0, x1 = min(pts[:, 0].min(), -L0) - pad, max(pts[:, 0].max(), L0) + pad
    if labels:  # a label column on each side
        span = (x1 - x0) / (1 - 2 * _COLUMN)
        x0, x1 = x0 - _COLUMN * span, x1 + _COLUMN * span
    ax.set_xlim(x0, x1)
    ax.set_ylim(-PALM_THICKNESS_MM - 25.0, pts[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)", fontsize=LABEL_PT)
    ax.set_ylabel("z (mm)", fontsize=LABEL_PT)
    ax.tick_params(labelsize=LABEL_PT)
    ax.grid(True, lw=0.2, alpha=0.5)
    ax.set_title(title if title is not None else f"{design.mode} stiffness design (to scale)", fontsize=11)
    fig.tight_layout()
    if labels:
        _label_fingers(ax, design, lay, q)
    return fig


LABEL_PT = 9.5  # every label's font size (pt)
_LINE = 1.55  # label column line spacing, in font sizes


def _dim(ax, p0: np.ndarray, p1: np.ndarray, *, offset: np.ndarray, color="k") -> np.ndarray:
    """A dimension arrow between two points (mm) shifted by ``offset`` (mm); returns its midpoint."""
    a, b = p0 + offset, p1 + offset
    ax.annotate("", xy=b, xytext=a, arrowprops=dict(arrowstyle="<->", lw=0.6, color=color, shrinkA=0, shrinkB=0))
    for p, q in ((p0, a), (p1, b)):
        ax.plot([p[0], q[0]], [p[1], q[1]], lw=0.3, color="0.5")
    return (a + b) / 2


def _spread(wanted: list[float], gap: float, lo: float, hi: float) -> list[float]:
    """Positions as close to ``wanted`` (sorted ascending) as possible, at least ``gap`` apart, in [lo, hi]."""
    y = [min(max(v, lo), hi) for v in wanted]
    for _ in range(200):
        moved = False
        for i in range(1, len(y)):
            d = y[i] - y[i - 1]
            if d < gap - 1e-12:
                shift = (gap - d) / 2
                y[i - 1] -= shift
                y[i] += shift
                moved = True
        lo_over = lo - y[0]
        hi_over = y[-1] - hi
        if lo_over > 0:
            y = [v + lo_over for v in y]
        elif hi_over > 0:
            y = [v - hi_over for v in y]
        if not moved and lo_over <= 0 and hi_over <= 0:
            break
    return y


def _label_column(ax, items: list[tuple[np.ndarray, str, str]], x_frac: float, side: str) -> None:
    """Labels (anchor in mm, text, colour) in a column at axes fraction ``x_frac``, each joined to its
    anchor by a thin leader; stacked in the order of their anchors' height so leaders do not cross,
    and at least one line apart, so that no two labels overlap."""
    if not items:
        return
    fig = ax.figure
    fig.canvas.draw()  # fixes the axes box (equal aspect) before converting positions
    to_axes = ax.transData + ax.transAxes.inverted()
    height_pt = ax.get_window_extent().height * 72.0 / fig.dpi
    gap = LABEL_PT * _LINE / height_pt
    items = sorted(items, key=lambda it: float(to_axes.transform(it[0])[1]))
    ys = _spread([float(to_axes.transform(a)[1]) for a, _, _ in items], gap, gap, 1 - gap)
    for (anchor, text, color), y in zip(items, ys):
        ax.annotate(
            text,
            xy=anchor,
            xycoords="data",
            xytext=(x_frac, y),
            textcoords="axes fraction",
            fontsize=LABEL_PT,
            color=color,
            ha=side,
            va="center",
            arrowprops=dict(arrowstyle="-", lw=0.45, color="0.55", shrinkA=2, shrinkB=1),
        )


def _label_fingers(ax, design: Design, lay: FingerLayout, q) -> None:
    """Lengths on the right finger (dimension arrows, labels in a column on the right), joint
    parameters R, H, K on the left finger (labels in a column on the left): the fingers are
    mirror images, so each parameter is shown once, and no label sits in the drawing."""
    v = design.values
    right: list[tuple[np.ndarray, str, str]] = []
    left: list[tuple[np.ndarray, str, str]] = []
    L0 = lay.palm_half * MM
    m = _dim(ax, np.array([0.0, -PALM_THICKNESS_MM]), np.array([L0, -PALM_THICKNESS_MM]), offset=np.array([0.0, -5.0]))
    ax.text(m[0], m[1] - 2.5, f"L0 = {v['L0']:.1f} mm", fontsize=LABEL_PT, ha="center", va="top")
    left.append((np.array([-L0 / 2, -PALM_THICKNESS_MM / 2]), f"W = {v['W']:.1f} mm (width, out of plane)", "k"))
    w2 = lay.width / 2
    gaps: dict[str, list[np.ndarray]] = {}  # L1, L3, L5: the arrows of each (L3, L5: one each side of a joint)
    for side, frames in ((+1, phalanx_frames(lay, q, +1)), (-1, phalanx_frames(lay, q, -1))):
        for i, ((o, u, n), ph) in enumerate(zip(frames, lay.phalanges)):
            j = i + 1
            o_mm = o * MM

            def at(uu, nn=0.0):
                return o_mm + uu * MM * u + nn * MM * n

            if side == +1:
                off = n * (-(w2 - ph.n_centre) * MM - 4.0)  # the outer side of the phalanx, a little beyond
                gap_name, half_name = f"L{2 * i + 1}", f"L{2 * i + 2}"
                gaps.setdefault(gap_name, []).append(_dim(ax, at(0.0), at(ph.u0), offset=off))
                right.append(
                    (_dim(ax, at(ph.u0), at(ph.u1), offset=off), f"2{half_name} = 2 × {v[half_name]:.1f} mm", "k")
                )
                if ph.next_joint is not None:  # L_{2i+3} also lies beyond this phalanx, before joint i+2
                    gaps.setdefault(f"L{2 * i + 3}", []).append(_dim(ax, at(ph.u1), at(ph.next_joint[0]), offset=off))
                continue
            # left finger: R (radius line), H (centre line to rotation point), K (pulley offset)
            r = lay.radii[i] * MM
            d = -(u + n) / math.sqrt(2)
            tip = o_mm + r * d
            ax.plot([o_mm[0], tip[0]], [o_mm[1], tip[1]], color=JOINT_MAGENTA, lw=0.8)
            left.append((tip, f"R{j} = {v[f'R{j}']:.1f} mm", "purple"))
            sets = ("S",) if design.mode == "fixed" else tuple(design.stiffness_sets)
            # the stiffness in the right column, at the right finger's (mirror) joint, where there is room
            right.append(
                (
                    o_mm * np.array([-1.0, 1.0]),
                    ", ".join(f"{st}{j} = {v[f'{st}{j}']:.3g}" for st in sets) + " N·m/rad",
                    "purple",
                )
            )
            c = at(0.0, ph.n_centre)
            ax.plot([c[0], o_mm[0]], [c[1], o_mm[1]], color="k", lw=0.7, ls=":")
            left.append(((c + o_mm) / 2, f"H{j} = {v[f'H{j}']:.1f} mm", "k"))
            pc, pk = at(ph.u1, ph.n_centre), at(ph.u1, ph.n_pulley)
            ax.plot([pc[0], pk[0]], [pc[1], pk[1]], color=TENDON_GREEN, lw=0.8, ls="--")
            left.append(((pc + pk) / 2, f"K{j} = {v[f'K{j}']:.1f} mm", "darkgreen"))
    for name, mids in gaps.items():
        where = f" (each side of joint {int(name[1:]) // 2 + 1})" if len(mids) > 1 else ""
        right.append((np.mean(mids, axis=0), f"{name} = {v[name]:.1f} mm{where}", "k"))
    # theta: angle of the first phalanx from the palm normal, at joint 1 of the right finger
    o, u, _ = phalanx_frames(lay, q, +1)[0]
    rr = 14.0
    phi = math.degrees(math.atan2(u[1], u[0]))
    ax.add_patch(
        Arc(
            (float(o[0] * MM), float(o[1] * MM)),
            2 * rr,
            2 * rr,
            theta1=min(phi, 90.0),
            theta2=max(phi, 90.0),
            color="b",
            lw=0.8,
        )
    )
    ax.plot([o[0] * MM, o[0] * MM], [0.0, rr + 4.0], color="b", lw=0.5, ls="--")
    mid = math.radians((phi + 90.0) / 2)
    right.append((o * MM + rr * np.array([math.cos(mid), math.sin(mid)]), f"θ = {design['theta']:.1f}°", "b"))
    _label_column(ax, right, 1.0 - _COLUMN, "left")
    _label_column(ax, left, _COLUMN, "right")


_COLUMN = 0.17  # width of each label column, as a share of the axes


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
