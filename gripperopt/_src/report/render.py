"""Offscreen renderings of a settled grasp (paper Fig. 7) with ``mujoco.Renderer``.

MuJoCo picks its OpenGL backend once, when the ``mujoco`` package is first
imported, from the environment variable ``MUJOCO_GL``. ``gripperopt/__init__.py``
sets ``MUJOCO_GL=egl`` on a machine without a display (unless the user set it,
e.g. to ``osmesa``) before anything imports mujoco. If mujoco was already
imported with a backend that needs a display and there is none, :func:`render_grasp`
renders in a fresh subprocess instead (``python -m gripperopt._src.report.render``),
so callers never have to care.

Headless rendering needs the system's EGL (Debian: ``libegl1``,
``libegl-mesa0``, ``libgl1-mesa-dri``) or OSMesa (``libosmesa6``, then
``MUJOCO_GL=osmesa``).
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Mapping

import mujoco
import numpy as np

from ..errors import GripperoptError
from ..opt.record import FORCE_KEYS
from ..sim.builder import OBJECT_RGBA, compile_grasp_model
from ..sim.design_space import Design, design_from_dict
from ..sim.grasp import GraspResult, GraspSimulator
from ..sim.numerics import run_numerics
from ..sim.task import Task, paper_task, task_from_dict

OBJECT_RGB = OBJECT_RGBA[:3]  # the object's colour in the builder
HEADLESS_BACKENDS = ("egl", "osmesa")
DEFAULT_SIZE = (480, 640)  # (height, width) in pixels


class RenderError(GripperoptError, RuntimeError):
    """Rendering is not possible here (no OpenGL). The message is one line."""


def _backend_in_process() -> str:
    """The MUJOCO_GL value mujoco read when it was imported in this process."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # other layouts of the bindings
        return os.environ.get("MUJOCO_GL", "").lower()
    return getattr(gl_context, "_MUJOCO_GL", os.environ.get("MUJOCO_GL", "")).lower()


def _in_process_ok() -> bool:
    return _backend_in_process() in HEADLESS_BACKENDS or bool(os.environ.get("DISPLAY"))


def settled_data(
    design: Design, obj: str, *, task: Task | None = None, physics: Mapping[str, Any] | None = None
) -> tuple[mujoco.MjModel, mujoco.MjData, GraspResult]:
    """Solves the grasp ``obj`` of ``task`` (default the paper's: 'box' or 'cylinder') for
    ``design`` with a run's ``physics`` table (None: the defaults; see ``numerics.RUN_SETTINGS``)
    and returns (model, data at the settled pose, result)."""
    return _settled(design, obj, task=task, physics=physics)[:3]


def _settled(design: Design, obj: str, *, task: Task | None = None, physics: Mapping[str, Any] | None = None):
    spec = (task or paper_task()).grasp(obj)
    num = dataclasses.replace(run_numerics(physics), force_target=spec.force_target)
    gm = compile_grasp_model(design, spec.object, numerics=num)
    res = GraspSimulator(gm, numerics=num).solve()
    m = gm.model
    d = mujoco.MjData(m)
    q = np.asarray(res.q, dtype=float)  # (2, 3) rows L, R
    if q.shape == (2, 3) and np.all(np.isfinite(q)):
        d.qpos[gm.finger_qadr.ravel()] = q.ravel()
    if gm.object_qadr >= 0 and np.isfinite(res.object_z):
        d.qpos[gm.object_qadr] = res.object_z - gm.start_z
    mujoco.mj_forward(m, d)
    return m, d, res, gm


@dataclasses.dataclass(frozen=True)
class Rendering:
    """An annotated rendering of a grasp and what it shows."""

    png: bytes  # the annotated image: title, F_A, F0 and FL1..FL3, a 10 mm scale bar
    image: np.ndarray  # (height, width, 3) uint8, the bare MuJoCo rendering
    feasible: bool  # False: the grasp failed, the image shows its last settled state (if any)
    reason: str  # why it failed ('' when feasible)
    F_A: float  # N, the tendon tension of the state shown (NaN: no settled state)
    forces: dict[str, float]  # F0, FL1..FR3 (N) of the state shown
    mm_per_pixel: float

    def failure_line(self) -> str:
        """One line saying that and why the grasp failed ('' when it did not)."""
        return "" if self.feasible else f"the grasp failed: {self.reason}"


def _meta(res: GraspResult, m: mujoco.MjModel, height: int, cam: int) -> dict:
    """The state shown and the scale of the rendering made with camera ``cam`` (its view height
    cam_fovy over ``height`` pixels)."""
    return {
        "feasible": bool(res.feasible),
        "reason": res.reason,
        "F_A": float(res.F_A),
        "forces": {k: float(v) for k, v in res.forces.items()},
        "mm_per_pixel": float(m.cam_fovy[cam]) * 1e3 / height,
    }


def _render_array(
    design: Design,
    obj: str,
    height: int,
    width: int,
    task: Task | None = None,
    physics: Mapping[str, Any] | None = None,
) -> tuple[np.ndarray, dict]:
    m, d, res, gm = _settled(design, obj, task=task, physics=physics)
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 1  # show the joint circles (group 1) too
    try:
        r = mujoco.Renderer(m, height, width)
    except Exception as e:  # missing libEGL / libOSMesa, no display, ...
        raise RenderError(
            f"cannot open an OpenGL context with MUJOCO_GL={_backend_in_process() or '(unset)'}: "
            f"{str(e).splitlines()[0] if str(e) else type(e).__name__}; install libegl1 libegl-mesa0 "
            "libgl1-mesa-dri (egl) or libosmesa6 (MUJOCO_GL=osmesa)"
        ) from None
    try:
        cam = _framing_camera(m, d, height, width)
        r.update_scene(d, camera=cam, scene_option=opt)
        img = r.render().copy()
        r.enable_segmentation_rendering()
        seg = r.render().copy()  # (h, w, 2): object id, object type
        r.disable_segmentation_rendering()
    finally:
        r.close()
    meta = _meta(res, m, height, cam)
    check_rendering(img, seg, gm, mm_per_pixel=meta["mm_per_pixel"])
    return img, meta


# A rendering is refused when one quantised colour covers more than this share of its pixels
# (a flat fill), or when the object's width measured in it disagrees with the object's size by
# more than WIDTH_TOLERANCE (a wrong camera scale).
FLAT_SHARE = 0.97
WIDTH_TOLERANCE = 0.05


def check_rendering(img: np.ndarray, seg: np.ndarray, gm, *, mm_per_pixel: float) -> None:
    """Raises :class:`RenderError` (one line, with the reason) unless ``img`` shows a scene at the
    scale it claims: not nearly one colour, the object's width in pixels (from MuJoCo's
    segmentation rendering ``seg``) times ``mm_per_pixel`` within 5 % of the object's size, and
    the phalanges in view."""
    q = (img[..., :3] // 16).reshape(-1, 3)
    _, counts = np.unique(q, axis=0, return_counts=True)
    top = counts.max() / q.shape[0]
    if top > FLAT_SHARE:
        raise RenderError(
            f"the rendering is nearly one colour ({100 * top:.1f} % of its pixels; allowed: at most "
            f"{100 * FLAT_SHARE:.0f} %); the camera does not frame the grasp"
        )
    geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
    is_geom = seg[..., 1] == geom_type
    obj_px = is_geom & (seg[..., 0] == gm.object_geom)
    cols = np.flatnonzero(obj_px.any(axis=0))
    want_mm = 2e3 * gm.obj.half_width
    got_mm = (cols[-1] - cols[0] + 1) * mm_per_pixel if cols.size else 0.0
    if abs(got_mm - want_mm) > WIDTH_TOLERANCE * want_mm:
        raise RenderError(
            f"the {gm.obj.name} measures {got_mm:.1f} mm wide in the rendering where it is "
            f"{want_mm:.1f} mm (allowed: within {100 * WIDTH_TOLERANCE:.0f} %); the camera's scale "
            "is wrong"
        )
    if not np.isin(seg[..., 0][is_geom], np.asarray(gm.phalanx_geoms).ravel()).any():
        raise RenderError("no phalanx is in view in the rendering; the camera does not frame the grasp")


FRAMING_CAMERA = "front"  # the builder's fixed camera on the world body, looking along +y


def _framing_camera(m: mujoco.MjModel, d: mujoco.MjData, height: int, width: int) -> int:
    """Turns the model's fixed "front" camera (looking along +y) into an orthographic one that
    frames every geom, and returns its id.

    A *fixed* orthographic camera reads ``cam_fovy`` as the view height in length units in every
    MuJoCo release since orthographic cameras exist (mjmodel.h: "ortho ? len : deg"). The *free*
    camera does not: MuJoCo 4.1.0 (changelog, commit ed8323d45) derives an orthographic free
    camera's view height from its distance and ``vis.global.fovy`` read as an angle, where 4.0.x
    read ``vis.global.fovy`` as the height itself. The fixed camera renders the same under both.
    """
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for g in range(m.ngeom):
        r = float(m.geom_rbound[g])
        if r <= 0 or r > 0.2:  # skip planes / unbounded
            continue
        lo = np.minimum(lo, d.geom_xpos[g] - r)
        hi = np.maximum(hi, d.geom_xpos[g] + r)
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, FRAMING_CAMERA)
    if cam < 0:
        raise RenderError(f"the model has no camera '{FRAMING_CAMERA}' to render with")
    half_h = max((hi[2] - lo[2]) / 2, (hi[0] - lo[0]) / 2 * height / width) * 1.1
    # orthographic, so that the object (deeper than the 15 mm fingers) is not magnified
    m.cam_projection[cam] = mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    m.cam_fovy[cam] = float(2 * half_h)  # metres: the view height
    m.cam_mode[cam] = mujoco.mjtCamLight.mjCAMLIGHT_FIXED
    centre = (lo + hi) / 2
    m.cam_pos[cam] = centre - np.array([0.0, 0.5, 0.0])  # 0.5 m in front, on the -y side
    m.cam_pos0[cam] = m.cam_pos[cam]
    mujoco.mj_camlight(m, d)  # the camera's world pose from the new position
    return cam


def render_grasp(
    design: Design,
    obj: str,
    *,
    height: int = DEFAULT_SIZE[0],
    width: int = DEFAULT_SIZE[1],
    task: Task | None = None,
    physics: Mapping[str, Any] | None = None,
) -> np.ndarray:
    """RGB image of shape (height, width, 3), uint8, of ``design`` holding ``obj`` (a grasp of
    ``task``; the paper's: 'box'|'cylinder') in its settled grasp under a run's ``physics`` table
    (None: the defaults), seen by the model's "front" camera (along +y)."""
    return _render(design, obj, height, width, task, physics)[0]


def _render(
    design: Design,
    obj: str,
    height: int,
    width: int,
    task: Task | None = None,
    physics: Mapping[str, Any] | None = None,
) -> tuple[np.ndarray, dict]:
    task = task or paper_task()
    if obj not in task.names:
        raise ValueError(f"object '{obj}' is not known; available: {', '.join(task.names)}")
    if _in_process_ok():
        return _render_array(design, obj, height, width, task, physics)
    return _render_subprocess(design, obj, height, width, task, physics)


def _render_subprocess(
    design: Design, obj: str, height: int, width: int, task: Task, physics: Mapping[str, Any] | None = None
) -> tuple[np.ndarray, dict]:
    import json

    env = dict(os.environ)
    if env.get("MUJOCO_GL", "").lower() not in HEADLESS_BACKENDS:
        env["MUJOCO_GL"] = "egl"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "img.npy"
        args = [
            sys.executable,
            "-m",
            "gripperopt._src.report.render",
            json.dumps(design.to_dict()),
            obj,
            str(height),
            str(width),
            str(out),
            json.dumps(task.to_dict()),
            json.dumps(dict(physics or {})),
        ]
        p = subprocess.run(args, env=env, capture_output=True, text=True)
        if p.returncode != 0:
            last = (p.stderr.strip().splitlines() or ["unknown error"])[-1]
            raise RenderError(f"rendering subprocess failed: {last}")
        return np.load(out), json.loads(out.with_suffix(".json").read_text())


def _fmt_N(v: float) -> str:
    return f"{v:.2f} N" if math.isfinite(v) else "n/a"


def annotate(img: np.ndarray, meta: dict, *, title: str, obj: str) -> bytes:
    """The rendering as PNG with a header (title, object, F_A; F0, FL1, FL2, FL3; the failure and
    its reason when the grasp failed) and a 10 mm scale bar in the image."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = img.shape[:2]
    header = 64
    dpi = 100
    fig = plt.figure(figsize=(w / dpi, (h + header) / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, h / (h + header)))
    ax.imshow(img, interpolation="nearest")
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.axis("off")
    F = meta["forces"]
    ok = meta["feasible"]
    state = "" if ok else " (grasp failed)"
    fig.text(
        0.012,
        1 - 6 / (h + header),
        f"{title}, {obj}: F_A = {_fmt_N(meta['F_A'])} per tendon{state}",
        fontsize=11,
        va="top",
        ha="left",
        color="k" if ok else "#b00000",
        weight="bold",
    )
    forces = "   ".join(f"{k} = {_fmt_N(F.get(k, math.nan))}" for k in FORCE_KEYS[:4])
    fig.text(
        0.012,
        1 - 34 / (h + header),
        f"{forces}   (FR1..FR3 mirror FL1..FL3)" if ok else f"last settled state: {forces}",
        fontsize=9.5,
        va="top",
        ha="left",
    )
    if not ok:
        ax.text(
            w / 2,
            0.08 * h,
            f"GRASP FAILED: {meta['reason']}",
            color="white",
            fontsize=11,
            ha="center",
            va="top",
            wrap=True,
            bbox=dict(boxstyle="round", fc="#b00000", ec="none", alpha=0.9),
        )
    # 10 mm scale bar, bottom left (orthographic camera: the same scale everywhere in the plane)
    px = 10.0 / meta["mm_per_pixel"]
    x0, y0 = 0.04 * w, 0.93 * h
    ax.plot([x0, x0 + px], [y0, y0], color="white", lw=3, solid_capstyle="butt")
    ax.text(x0 + px / 2, y0 - 0.015 * h, "10 mm", color="white", fontsize=10, ha="center", va="bottom")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def render_grasp_annotated(
    design: Design,
    obj: str,
    *,
    title: str | None = None,
    height: int = DEFAULT_SIZE[0],
    width: int = DEFAULT_SIZE[1],
    task: Task | None = None,
    physics: Mapping[str, Any] | None = None,
) -> Rendering:
    """The settled grasp of ``design`` on ``obj`` (a grasp of ``task``) under a run's ``physics``
    table (None: the defaults), rendered and annotated (see :class:`Rendering`)."""
    img, meta = _render(design, obj, height, width, task, physics)
    png = annotate(img, meta, title=title or f"{design.mode} stiffness design", obj=obj)
    return Rendering(
        png=png,
        image=img,
        feasible=meta["feasible"],
        reason=meta["reason"],
        F_A=meta["F_A"],
        forces=meta["forces"],
        mm_per_pixel=meta["mm_per_pixel"],
    )


def render_grasp_png(
    design: Design,
    obj: str,
    path: str | Path | None = None,
    *,
    title: str | None = None,
    height: int = DEFAULT_SIZE[0],
    width: int = DEFAULT_SIZE[1],
    task: Task | None = None,
    physics: Mapping[str, Any] | None = None,
) -> bytes:
    """The annotated rendering of :func:`render_grasp_annotated` as PNG bytes; also written to
    ``path`` when given."""
    data = render_grasp_annotated(design, obj, title=title, height=height, width=width, task=task, physics=physics).png
    if path is not None:
        Path(path).write_bytes(data)
    return data


def object_pixel_fraction(img: np.ndarray, *, tol: float = 0.12) -> float:
    """Share of pixels of ``img`` (h, w, 3) that have the object's colour (blue), in [0, 1].

    Lighting and specular highlights scale and whiten the colour, so a pixel
    counts when it is ordered like the object's rgba (0.2, 0.45, 0.85):
    blue > green > red, with blue ahead of red by at least ``tol`` of full
    scale and blue itself above ``tol`` (not near-black). No other part of
    the scene (red phalanges, grey palm, green tendons, magenta joints) is.
    """
    x = img[..., :3].astype(float) / 255.0
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    blue = (b > g) & (g > r) & (b - r > tol) & (b > tol)
    return float(np.mean(blue))


def _main(argv: list[str]) -> int:
    import json

    design_json, obj, h, w, out, task_json, physics_json = argv
    task = task_from_dict(json.loads(task_json))
    design = design_from_dict(json.loads(design_json), task=task)
    try:
        img, meta = _render_array(design, obj, int(h), int(w), task, json.loads(physics_json))
    except RenderError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    np.save(out, img)
    Path(out).with_suffix(".json").write_text(json.dumps(meta))
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))


__all__ = [
    "render_grasp",
    "render_grasp_png",
    "render_grasp_annotated",
    "Rendering",
    "annotate",
    "settled_data",
    "object_pixel_fraction",
    "check_rendering",
    "RenderError",
    "OBJECT_RGB",
]
