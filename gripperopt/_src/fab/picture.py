"""A picture of the assembly (matplotlib, shaded triangles of the tessellated parts seen along the
pins from the front, -y), at rest and at a grasp's settled angles with the grasped object."""

from __future__ import annotations

import io

import numpy as np

from .parts import Parts, posed

COLOURS = {
    "palm": (0.55, 0.57, 0.62),
    "phalanx1": (0.85, 0.35, 0.3),
    "phalanx2": (0.9, 0.55, 0.3),
    "phalanx3": (0.95, 0.75, 0.35),
}
LIGHT = np.array([0.3, -1.0, 0.6]) / np.linalg.norm([0.3, -1.0, 0.6])


def _draw(ax, shapes: dict, title: str, obj=None) -> list[float]:
    from matplotlib.collections import PolyCollection

    polys, colours, depth = [], [], []
    for name, shape in shapes.items():
        verts, tris = shape.tessellate(0.05, 0.3)
        v = np.array([[p.X, p.Y, p.Z] for p in verts])
        t = np.array(tris)
        a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
        nrm = np.cross(b - a, c - a)
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
        front = nrm[:, 1] < 0  # facing the viewer at -y
        shade = 0.35 + 0.65 * np.clip(np.abs(nrm @ LIGHT), 0, 1)
        base = np.array(COLOURS[name.split("_")[-1]])
        for k in np.nonzero(front)[0]:
            polys.append(np.array([a[k, [0, 2]], b[k, [0, 2]], c[k, [0, 2]]]))
            colours.append(tuple(base * shade[k]))
            depth.append(min(a[k, 1], b[k, 1], c[k, 1]))
    allpts = np.vstack(polys)
    ext = [allpts[:, 0].min(), allpts[:, 0].max(), allpts[:, 1].min(), allpts[:, 1].max()]
    order = np.argsort(-np.array(depth))  # far first
    ax.add_collection(
        PolyCollection([polys[k] for k in order], facecolors=[colours[k] for k in order], edgecolors="none")
    )
    if obj is not None:
        round_, z, (half_w, half_h) = obj
        if round_:
            from matplotlib.patches import Circle

            ax.add_patch(Circle((0, z), half_w, fill=False, ec=(0.2, 0.45, 0.85), lw=1.5))
        else:
            from matplotlib.patches import Rectangle

            ax.add_patch(
                Rectangle((-half_w, z - half_h), 2 * half_w, 2 * half_h, fill=False, ec=(0.2, 0.45, 0.85), lw=1.5)
            )
        ext = [min(ext[0], -half_w), max(ext[1], half_w), min(ext[2], z - half_h), max(ext[3], z + half_h)]
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    return ext


def assembly_png(parts: Parts, q_grasp, grasp_name: str, obj=None) -> bytes:
    """PNG bytes: the assembly at rest and at ``q_grasp`` (rad) with ``obj`` = (round, centre z
    mm, (half width, half height) mm) drawn as an outline (a circle when round, else a rectangle)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 5.2), dpi=130)
    lims = [
        _draw(axes[0], posed(parts, (0.0, 0.0, 0.0)), "assembly at rest"),
        _draw(axes[1], posed(parts, q_grasp), f"at the {grasp_name} grasp's settled angles", obj),
    ]
    x0, x1 = min(lim[0] for lim in lims), max(lim[1] for lim in lims)
    z0, z1 = min(lim[2] for lim in lims), max(lim[3] for lim in lims)
    for ax in axes:
        ax.set_xlim(x0 - 5, x1 + 5)
        ax.set_ylim(z0 - 5, z1 + 5)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
