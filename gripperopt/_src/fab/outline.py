"""The printed parts' outline in the plane of the hand: one geometry for the CAD parts
(``parts.py`` extrudes these pieces) and for the check that no part reaches into a grasped
object (``buildable.py``, which the optimiser calls for every design). Plain numbers: no CAD
kernel.

Every part is a union of convex *pieces*, each given in its body's frame in mm: a phalanx in the
frame of ``R_phalanx{i}`` (origin at joint i's rotation point, X = -n toward the outer side,
Z = u along the finger), the palm in the world's (x, z). A piece is the convex hull of an
optional circle and some points, extruded over a slab of the depth (the whole depth, the
middle *tongue* or the two outer *cheeks*, ``parts.py``). ``modelled`` marks the phalanx and
palm boxes, which the MuJoCo model has as contact geoms; the rest (joint bosses, lugs, the
joint-1 cheeks and stops) is material the model has no contacts for.

How close the check is: a piece is the union of discs along its hull (:func:`sample_discs`:
17 steps from the circle to the points, 9 along the points' edge). The union lies inside the
hull and misses at most ~0.03 mm of its boundary for the bounds' radii (a sliver between
neighbouring discs, spacing^2 / 8r); the tendon slots and reliefs are not cut out (they only
take material away, so the check errs on the side of finding an intrusion).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..sim.builder import FINGER_DEPTH, PALM_THICKNESS
from ..sim.design_space import Design, to_si
from ..sim.geometry import FingerLayout, finger_layout
from .settings import FabSettings

MM = 1e3  # mm per m
DEPTH = FINGER_DEPTH * MM  # 15 mm along Y
TONGUE = DEPTH / 2  # the tongue's thickness (middle slab)
PALM_T = PALM_THICKNESS * MM
PART_NAMES = ("palm", "phalanx1", "phalanx2", "phalanx3")
SLABS = ("full", "tongue", "cheeks")
LAMBDA_STEPS = 17  # discs from a piece's circle to its points
EDGE_STEPS = 9  # points along the edge between a piece's first and last point


@dataclasses.dataclass(frozen=True)
class Dims:
    """The design's finger in mm (from ``geometry.finger_layout``)."""

    layout: FingerLayout
    L0: float
    theta: float  # rad
    W: float
    R: tuple[float, ...]
    u0: tuple[float, ...]
    u1: tuple[float, ...]
    n_c: tuple[float, ...]
    n_p: tuple[float, ...]
    next_joint: tuple[tuple[float, float] | None, ...]  # (u, n) of joint i+1 in phalanx i's frame
    q_max: tuple[float, ...]
    gaps: tuple[float, ...]  # L1, L3, L5: joint to the next body


def dims(design: Design) -> Dims:
    lay = finger_layout(to_si(design, None))
    ph = lay.phalanges
    return Dims(
        layout=lay,
        L0=lay.palm_half * MM,
        theta=lay.theta,
        W=lay.width * MM,
        R=tuple(r * MM for r in lay.radii),
        u0=tuple(p.u0 * MM for p in ph),
        u1=tuple(p.u1 * MM for p in ph),
        n_c=tuple(p.n_centre * MM for p in ph),
        n_p=tuple(p.n_pulley * MM for p in ph),
        next_joint=tuple(None if p.next_joint is None else (p.next_joint[0] * MM, p.next_joint[1] * MM) for p in ph),
        q_max=lay.q_max,
        gaps=tuple(design[f"L{k}"] for k in (1, 3, 5)),
    )


@dataclasses.dataclass(frozen=True)
class Piece:
    """Convex hull of ``circle`` (cx, cz, r) or none and ``points`` ((x, z), ...), mm, in its
    part's frame, extruded over ``slab``."""

    part: str
    role: str
    circle: tuple[float, float, float] | None
    points: tuple[tuple[float, float], ...]
    slab: str
    modelled: bool = False
    left: bool = False  # the palm's left-finger half: the mirror image of a right one (the check skips it)

    @property
    def disc(self) -> tuple[float, float, float]:
        """The piece's circle (cx, cz, r); for a piece that has one."""
        if self.circle is None:
            raise ValueError(f"{self.part} {self.role}: this piece has no circle")
        return self.circle


@dataclasses.dataclass(frozen=True)
class Outline:
    dims: Dims
    settings: FabSettings
    pieces: tuple[Piece, ...]

    def of(self, part: str, role: str | None = None) -> list[Piece]:
        return [p for p in self.pieces if p.part == part and (role is None or p.role == role)]


def lug_radius(st: FabSettings) -> float:
    return st.bore_radius + st.min_wall_mm


def wrap_radius(dm: Dims, st: FabSettings, j: int) -> float:
    """The boss of joint j (0-based) that the tendon wraps: R_j less half the tendon (mm)."""
    return dm.R[j] - st.tendon_diameter_mm / 2


# ---------------------------------------------------------------------------------------------
# plane geometry


def circle_points(cx: float, cz: float, r: float, n: int = 48) -> list[tuple[float, float]]:
    return [(cx + r * math.cos(2 * math.pi * k / n), cz + r * math.sin(2 * math.pi * k / n)) for k in range(n)]


def convex_hull(points) -> list[tuple[float, float]]:
    """Counter-clockwise convex hull (monotone chain)."""
    pts = sorted(set((round(x, 9), round(z, 9)) for x, z in points))
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    upper: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def clip_half_plane(poly, point, normal) -> list[tuple[float, float]]:
    """The part of the convex polygon ``poly`` where (p - point) . normal >= 0 (Sutherland-Hodgman)."""
    px, pz = point
    nx, nz = normal
    side = [(x - px) * nx + (z - pz) * nz for x, z in poly]
    out = []
    for k, (a, sa) in enumerate(zip(poly, side)):
        b, sb = poly[(k + 1) % len(poly)], side[(k + 1) % len(poly)]
        if sa >= 0:
            out.append(a)
        if (sa >= 0) != (sb >= 0):
            t = sa / (sa - sb)
            out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return out


def to_world(p, phi: float, s: int, jx: float) -> tuple[float, float]:
    """A point (X, Z) of phalanx 1's frame (X = -n, Z = u) in the world (x, z), the axis at phi."""
    x, z = p
    n, u = -x, z
    u_dir = (s * math.sin(phi), math.cos(phi))
    n_dir = (-s * math.cos(phi), math.sin(phi))
    return (jx + u * u_dir[0] + n * n_dir[0], u * u_dir[1] + n * n_dir[1])


# ---------------------------------------------------------------------------------------------
# the pieces


def _phalanx_pieces(dm: Dims, st: FabSettings, i: int) -> list[Piece]:
    part = f"phalanx{i + 1}"
    nI, nO = dm.n_c[i] + dm.W / 2, dm.n_c[i] - dm.W / 2
    u0, u1 = dm.u0[i], dm.u1[i]
    x_in, x_out = -nI, -nO  # X = -n
    rl = lug_radius(st)
    out = [Piece(part, "body", None, ((x_in, u0), (x_out, u0), (x_out, u1), (x_in, u1)), "full", modelled=True)]
    if i == 0:  # joint 1's tongue is the palm's: cheeks here
        # the lug joined to the outer corner (a full outer edge for the stop), and a triangle from the
        # joint to the end face: its inner edge runs from the pin's centre, so at q1_max it lies on the
        # palm top with the body's corner instead of dipping under it (the hull's tangent would)
        out.append(Piece(part, "cheek", (0.0, 0.0, rl), ((x_out, u0),), "cheeks"))
        out.append(Piece(part, "cheek-triangle", None, ((0.0, 0.0), (x_out, u0), (x_in, u0)), "cheeks"))
    else:
        out.append(Piece(part, "tongue", (0.0, 0.0, wrap_radius(dm, st, i)), ((x_in, u0), (x_out, u0)), "tongue"))
    nj = dm.next_joint[i]
    if nj is not None:
        jx, jz = -nj[1], nj[0]
        out.append(Piece(part, "lug", (jx, jz, rl), ((x_in, u1), (x_out, u1)), "cheeks"))
    return out


def stop_polygon(dm: Dims, st: FabSettings) -> list[tuple[float, float]] | None:
    """The joint stop (right side, world x, z): outward of phalanx 1's cheek's outer edge in the
    rest pose, touching it along that edge, joined to the palm's lower outer corner; None where
    theta and the cheek leave no room for one."""
    # the cheek's outer edge: the hull edge ending at the body's outer proximal corner
    x_out, u0 = -(dm.n_c[0] - dm.W / 2), dm.u0[0]
    rl = lug_radius(st)
    # outer tangent from the corner (x_out, u0) to the lug circle (centre 0, radius rl)
    d = math.hypot(x_out, u0)
    base = math.atan2(u0, x_out)
    off = math.acos(min(1.0, rl / d))
    cands = [(rl * math.cos(base + sg * off), rl * math.sin(base + sg * off)) for sg in (1, -1)]
    # the outer one: smaller Z for the same side (toward the palm); choose the one with larger X - Z
    tang = max(cands, key=lambda p: p[0] - p[1])
    ex, ez = x_out - tang[0], u0 - tang[1]
    length = math.hypot(ex, ez)
    ex, ez = ex / length, ez / length
    mx, mz = ez, -ex  # outward normal (away from the cheek)
    u_lim = (u0 - st.pin_clearance_mm - 0.5 - tang[1]) / max(ez, 1e-9)
    fa, fb = 0.1 * length, min(0.45 * length, u_lim)
    A = (tang[0] + fa * ex, tang[1] + fa * ez)
    B = (tang[0] + fb * ex, tang[1] + fb * ez)
    s = max(3.0, 2 * st.min_wall_mm)
    local = [A, B, (B[0] + s * mx, B[1] + s * mz), (A[0] + s * mx, A[1] + s * mz)]
    world = [to_world(p, dm.theta, +1, dm.L0) for p in local]
    # joined to the palm through its corner below the joint
    world += [(dm.L0 + 0.5, -PALM_T), (dm.L0 - 6.0, -PALM_T), (dm.L0 - 6.0, -rl - st.pin_clearance_mm - 1.0)]
    hull = convex_hull(world)
    # only outward of the cheek's outer edge in the rest pose, which the cheek never crosses
    # for q1 >= 0 (it turns inward about the joint): the stop touches it there and nowhere else
    T = to_world(tang, dm.theta, +1, dm.L0)
    F = to_world((tang[0] + mx, tang[1] + mz), dm.theta, +1, dm.L0)
    poly = clip_half_plane(hull, T, (F[0] - T[0], F[1] - T[1]))
    return poly if len(poly) >= 3 else None


def _palm_pieces(dm: Dims, st: FabSettings) -> list[Piece]:
    L0 = dm.L0
    out = [Piece("palm", "body", None, ((-L0, -PALM_T), (L0, -PALM_T), (L0, 0.0), (-L0, 0.0)), "full", modelled=True)]
    for s in (+1, -1):
        out.append(Piece("palm", "wrap", (s * L0, 0.0, wrap_radius(dm, st, 0)), (), "tongue", left=s < 0))
    stop = stop_polygon(dm, st)
    if stop is not None:
        for s in (+1, -1):
            pts = [(s * x, z) for x, z in stop]
            out.append(Piece("palm", "stop", None, tuple(pts if s > 0 else pts[::-1]), "cheeks", left=s < 0))
    return out


def outline(design: Design, settings: FabSettings | None = None, *, dm: Dims | None = None) -> Outline:
    """The pieces of the palm and the right finger's phalanges (the left finger's are their
    mirror images)."""
    st = settings or FabSettings()
    dm = dm or dims(design)
    pieces = [p for i in range(3) for p in _phalanx_pieces(dm, st, i)] + _palm_pieces(dm, st)
    return Outline(dims=dm, settings=st, pieces=tuple(pieces))


# ---------------------------------------------------------------------------------------------
# the outline against a grasped object

_LAM = np.linspace(0.0, 1.0, LAMBDA_STEPS)
_EDGE = np.linspace(0.0, 1.0, EDGE_STEPS)


def _cones(piece: Piece) -> list[tuple[tuple[float, float], float, tuple[float, float], tuple[float, float]]]:
    """The piece as hulls of a disc (o, r) and an edge [a, b]: itself where it has a circle, a fan
    of triangles from its first point where it is a polygon."""
    if piece.circle is not None:
        cx, cz, r = piece.circle
        pts = piece.points or ((cx, cz),)
        return [((cx, cz), r, pts[0], pts[-1])]
    p = piece.points
    return [(p[0], 0.0, p[k], p[k + 1]) for k in range(1, len(p) - 1)]


@dataclasses.dataclass(frozen=True)
class Discs:
    """The unmodelled pieces of every part as discs in its frame, mm: ``centres`` (M, 2), ``radii``
    (M,), ``part`` (M,) an index into PART_NAMES."""

    centres: np.ndarray
    radii: np.ndarray
    part: np.ndarray


def sample_discs(ol: Outline) -> Discs:
    """Discs whose union is the unmodelled material of ``ol`` (module text: how close); the palm's
    left half left out (the objects are symmetric about x = 0, so it reaches as deep as the right)."""
    o, r, a, b, part = [], [], [], [], []
    for piece in ol.pieces:
        if piece.modelled or piece.left:
            continue
        for oc, rc, ac, bc in _cones(piece):
            o.append(oc)
            r.append(rc)
            a.append(ac)
            b.append(bc)
            part.append(PART_NAMES.index(piece.part))
    Oc, A, B = np.array(o, float), np.array(a, float), np.array(b, float)
    R, P = np.array(r, float), np.array(part)
    e = A[:, None, :] + _EDGE[None, :, None] * (B - A)[:, None, :]  # (P, E, 2) along the edge
    lam = _LAM[None, :, None, None]
    centres = (1 - lam) * Oc[:, None, None, :] + lam * e[:, None, :, :]  # (P, L, E, 2)
    radii = np.broadcast_to((1 - _LAM)[None, :, None] * R[:, None, None], centres.shape[:3])
    parts = np.broadcast_to(P[:, None, None], centres.shape[:3])
    return Discs(centres=centres.reshape(-1, 2), radii=radii.reshape(-1), part=parts.reshape(-1))


def posed_centres(discs: Discs, layout: FingerLayout, q) -> np.ndarray:
    """The discs' centres in the world (x, z), mm, with the right finger at joint angles ``q`` (rad):
    world = origin + Z u - X n in each phalanx's frame (X = -n), the palm's as they are."""
    from ..sim.geometry import _frames

    table = [(0.0, 0.0, 0.0, 1.0, -1.0, 0.0)]  # the palm: u = +z, n = -x, so world = (X, Z)
    table += [(ox * MM, oz * MM, ux, uz, nx, nz) for (ox, oz), (ux, uz), (nx, nz) in _frames(layout, q, +1)]
    T = np.array(table)[discs.part]  # (M, 6)
    X, Z = discs.centres[:, 0], discs.centres[:, 1]
    return np.column_stack([T[:, 0] + Z * T[:, 2] - X * T[:, 4], T[:, 1] + Z * T[:, 3] - X * T[:, 5]])


def depths(discs: Discs, layout: FingerLayout, q, section: tuple[bool, float, float], z_mm: float) -> dict[str, float]:
    """How deep (mm) each part's unmodelled material reaches into an object whose section
    (``shapes.Shape.section``: round, half width, half height, m) is centred at (0, z_mm), with
    the right finger at ``q``: the largest penetration of any disc (<= 0: clear)."""
    round_, hx, hz = section
    c = posed_centres(discs, layout, q)
    x, z = c[:, 0], c[:, 1] - z_mm
    if round_:
        sd = np.hypot(x, z) - hx * MM
    else:  # the signed distance to a rectangle
        dx, dz = np.abs(x) - hx * MM, np.abs(z) - hz * MM
        sd = np.hypot(np.maximum(dx, 0.0), np.maximum(dz, 0.0)) + np.minimum(np.maximum(dx, dz), 0.0)
    pen = discs.radii - sd
    out = {}
    for k, name in enumerate(PART_NAMES):
        m = discs.part == k
        if np.any(m):
            out[name] = float(pen[m].max())
    return out


__all__ = [
    "Dims",
    "Discs",
    "Outline",
    "PART_NAMES",
    "Piece",
    "clip_half_plane",
    "convex_hull",
    "depths",
    "dims",
    "lug_radius",
    "outline",
    "posed_centres",
    "sample_discs",
    "stop_polygon",
    "to_world",
    "wrap_radius",
]
