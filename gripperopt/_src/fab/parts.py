"""The printable parts of a design: the palm and the three phalanges of the right finger (the
left finger is its mirror image), built with build123d (OpenCASCADE), in millimetres.

Every part is built in the frame of its MuJoCo body (``builder.py``): a phalanx in the frame of
``R_phalanx{i}``, whose origin is joint i's rotation point, X = -n (n toward the inner side,
``geometry.py``), Y the pin axis (the finger's depth), Z = u along the finger; the palm in the
world frame. So a part placed with its body's pose is where the model puts it.

How a joint is made (the same for all three):
- a pin of ``pin_diameter_mm`` along Y through a bore of pin + ``pin_clearance_mm`` in both parts;
- the part that carries the model's joint circle (the palm for joint 1, phalanx i for joint i >
  1) has a *tongue* in the middle slab |Y| <= DEPTH/4: the disc around the pin of radius R_i -
  d_tendon/2 (the tendon's centre line wraps at R_i, as in the model), joined to the part's body;
- the other part has two *cheeks* in the outer slabs (|Y| >= DEPTH/4 + clearance): a lug of
  radius bore + min wall around the pin, joined to its body. A lug closer to the joint than the
  other part's body (lug < L_{2i-1}) cannot touch it anywhere in the joint's range (0..q_max,
  whose limit the model derives from the bodies' corners meeting).
- joint 1: phalanx 1's cheeks are the lug joined to the body's outer corner, plus a triangle from
  the pin's centre to the end face (so at q1_max their inner edge lies on the palm top, with the
  body's corner, instead of dipping under it); the palm's cheek slabs are relieved where they
  sweep over 0..q1_max (the lug and outer edge with the clearance), and a stop on the palm touches
  the cheeks' outer edge in the rest pose, so the spring holds the finger at the starting angle
  theta (the model's q1 >= 0).
- the tendon: a slot of width d_tendon + tendon clearance in the middle plane, cut wherever the
  model's tendon path (MuJoCo's wrap points, arcs on the joint circles) passes in any pose of the
  joints' ranges; inside a phalanx this is the channel between its two pulley sites (n = H_i +
  K_i, the guide holes in its end faces); in the palm the vertical exit at x = L0 - R1.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ..sim.builder import build_spec
from ..sim.design_space import Design, to_si
from ..sim.geometry import finger_layout, phalanx_frames
from .outline import (
    DEPTH,
    MM,
    PALM_T,
    TONGUE,
    Dims,
    Outline,
    Piece,
    circle_points,
    convex_hull,
    dims,
    outline,
    to_world,
)
from .buildable import OBJECT_SHRINK, wall_problems  # the rule's walls, and its threshold (the CAD check below)
from .settings import FabricationError, FabSettings

POSE_SAMPLES = 10  # poses per joint range for the tendon slots
ARC_POINTS = 8  # points per wrapped arc
COLLISION_VOLUME = 1e-3  # mm³: a common volume above this between two parts at rest is a collision


def _bd():
    try:
        import build123d
    except ImportError:  # pragma: no cover - depends on the install
        raise FabricationError(
            "fabricate needs the CAD kernel: pip install 'gripperopt[fab]' (build123d, trimesh, manifold3d)"
        ) from None
    return build123d


# ---------------------------------------------------------------------------------------------
# solids


def _prism(points, y0: float, y1: float):
    """The polygon ``points`` (X, Z) extruded over y0 <= Y <= y1."""
    bd = _bd()
    face = bd.Face(bd.Wire.make_polygon([bd.Vector(x, y0, z) for x, z in points], close=True))
    return bd.Solid.extrude(face, bd.Vector(0, y1 - y0, 0))


def _disc(cx: float, cz: float, r: float, y0: float, y1: float):
    bd = _bd()
    return bd.Solid.make_cylinder(r, y1 - y0, bd.Plane(origin=(cx, y0, cz), x_dir=(1, 0, 0), z_dir=(0, 1, 0)))


def _hull_prism(circle, points, y0, y1):
    """Convex hull of a circle (cx, cz, r) and points, extruded; the circle exact."""
    cx, cz, r = circle
    hull = convex_hull(circle_points(cx, cz, r) + list(points))
    return _prism(hull, y0, y1).fuse(_disc(cx, cz, r, y0, y1))


def _slabs(c: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The two cheek slabs (Y ranges) with the gap ``c`` to the tongue."""
    return (TONGUE / 2 + c, DEPTH / 2), (-DEPTH / 2, -TONGUE / 2 - c)


def _one_solid(shape, name: str):
    bd = _bd()
    solids = shape.solids()
    if len(solids) != 1:
        raise FabricationError(
            f"{name}: the part falls apart into {len(solids)} pieces; the tendon slots or "
            "reliefs cut it through (try a smaller tendon or pin clearance)"
        )
    s = solids[0]
    if not s.is_valid:
        raise FabricationError(f"{name}: the CAD kernel made an invalid solid")
    return bd.Solid(s.wrapped)


# ---------------------------------------------------------------------------------------------
# the tendon path from the model


def tendon_paths(design: Design, samples: int = POSE_SAMPLES) -> dict[str, list[np.ndarray]]:
    """The right tendon's centre line in each part's frame, (X, Z) mm, one polyline per pose:
    every joint at t q_max for t in linspace(0, 1, samples). Sites and wrap points from MuJoCo's
    tendon path; each wrapped arc filled in on its circle."""
    import mujoco

    m = build_spec(design, None).compile()
    d = mujoco.MjData(m)
    lay = finger_layout(to_si(design, None))
    jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
    bid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    ten = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "R_tendon")
    bodies = {"palm": bid("palm"), **{f"phalanx{i}": bid(f"R_phalanx{i}") for i in (1, 2, 3)}}
    out: dict[str, list[np.ndarray]] = {k: [] for k in bodies}
    for t in np.linspace(0.0, 1.0, samples):
        for side in ("L", "R"):
            for i in (1, 2, 3):
                d.qpos[m.jnt_qposadr[jid(f"{side}_joint{i}")]] = t * lay.q_max[i - 1]
        mujoco.mj_forward(m, d)
        world, sites = tendon_world_path(m, d, ten, sites=True)
        for name, b in bodies.items():
            first, last = SITE_RANGE[name]
            piece = world[sites[first] : sites[last] + 1]
            local = (piece - d.xpos[b]) @ d.xmat[b].reshape(3, 3)
            out[name].append(local[:, [0, 2]] * MM)
    return out


# The part of the tendon each part's slot is cut for, as (first, last) site of the path
# p3b, p3a, p2b, p2a, p1b, p1a, exit (0..6): from the site before the part's proximal joint
# to the one after its distal joint. Elsewhere the tendon is inside another part, and cutting
# it through this one in a pose where the two would overlap (a fully curled finger) would be wrong.
SITE_RANGE = {"phalanx3": (0, 2), "phalanx2": (1, 4), "phalanx1": (3, 6), "palm": (5, 6)}


def tendon_world_path(m, d, ten: int, sites: bool = False):
    """MuJoCo's path of tendon ``ten`` (world, m), arcs on wrapped cylinders filled in; with
    ``sites``, also the index in it of each site point (fingertip first)."""
    adr, num = d.ten_wrapadr[ten], d.ten_wrapnum[ten]
    # one point and one object per wrap point (MuJoCo 4 stores them two to a row)
    pts = d.wrap_xpos.reshape(-1, 3)[adr : adr + num].copy()
    obj = d.wrap_obj.reshape(-1)[adr : adr + num].copy()
    out: list[Any] = []
    site_at: list[int] = []
    k = 0
    while k < num:
        if obj[k] < 0:
            site_at.append(len(out))
        out.append(pts[k])
        if obj[k] >= 0 and k + 1 < num and obj[k + 1] == obj[k]:
            c = d.geom_xpos[obj[k]]
            a0 = math.atan2(pts[k][2] - c[2], pts[k][0] - c[0])
            a1 = math.atan2(pts[k + 1][2] - c[2], pts[k + 1][0] - c[0])
            da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi  # the shorter way round
            r = math.hypot(pts[k][2] - c[2], pts[k][0] - c[0])
            for s in np.linspace(0, 1, ARC_POINTS)[1:-1]:
                a = a0 + s * da
                out.append(np.array([c[0] + r * math.cos(a), pts[k][1], c[2] + r * math.sin(a)]))
            out.append(pts[k + 1])
            k += 2
            continue
        k += 1
    return (np.array(out), site_at) if sites else np.array(out)


def _signed_area(poly) -> float:
    p = np.asarray(poly, float)
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def _region_solids(polys, y0: float, y1: float) -> list:
    """The union of the polygons ``polys`` (X, Z) extruded over y0 <= Y <= y1, as one solid per
    connected piece (holes kept). The union is taken in the plane (manifold3d's CrossSection):
    fusing dozens of overlapping thin prisms in OpenCASCADE takes minutes."""
    import manifold3d

    bd = _bd()
    if not polys:
        return []
    sections = []
    for poly in polys:
        poly = [tuple(map(float, p)) for p in poly]
        if _signed_area(poly) < 0:
            poly = poly[::-1]
        sections.append(manifold3d.CrossSection([poly]))
    union = manifold3d.CrossSection.batch_boolean(sections, manifold3d.OpType.Add).simplify(1e-5)
    out = []
    for piece in union.decompose():
        rings = piece.to_polygons()
        outer = [r for r in rings if _signed_area(r) > 0]
        holes = [r for r in rings if _signed_area(r) < 0]
        wire = lambda r: bd.Wire.make_polygon([bd.Vector(x, y0, z) for x, z in r], close=True)  # noqa: E731
        for o in outer:  # decompose gives one outer ring per piece
            face = bd.Face(wire(o), [wire(h) for h in holes])
            out.append(bd.Solid.extrude(face, bd.Vector(0, y1 - y0, 0)))
    return out


def _slot_polygons(polylines, half: float, box, extend_last: float = 0.0) -> list:
    """The slot around every segment of ``polylines`` that comes near ``box`` ((xmin, zmin, xmax,
    zmax)): each segment thickened by ``half`` (square caps), as polygons."""
    seen, polys = set(), []
    x0, z0, x1, z1 = box
    for poly in polylines:
        n = len(poly)
        for k in range(n - 1):
            a, b = np.asarray(poly[k], float), np.asarray(poly[k + 1], float)
            seg = b - a
            length = float(np.hypot(*seg))
            if length < 1e-6:
                continue
            e = seg / length
            if k == 0 and extend_last:  # the fingertip end: out through the face
                a = a - extend_last * e
            key = (round(a[0], 3), round(a[1], 3), round(b[0], 3), round(b[1], 3))
            if key in seen:
                continue
            seen.add(key)
            if (
                max(a[0], b[0]) + half < x0
                or min(a[0], b[0]) - half > x1
                or max(a[1], b[1]) + half < z0
                or min(a[1], b[1]) - half > z1
            ):
                continue
            p = np.array([-e[1], e[0]]) * half
            a2, b2 = a - e * half, b + e * half
            polys.append([tuple(a2 + p), tuple(b2 + p), tuple(b2 - p), tuple(a2 - p)])
    return polys


def _slot_tools(polylines, half: float, box, extend_last: float = 0.0) -> list:
    return _region_solids(_slot_polygons(polylines, half, box, extend_last), -half, half)


# ---------------------------------------------------------------------------------------------
# checks before building


def check_walls(dm: Dims, st: FabSettings) -> None:
    """Walls under the minimum, lugs that reach the next part and a finger across the symmetry
    plane at rest (buildable.wall_problems): the first as one line."""
    found = wall_problems(dm, st)
    if found:
        raise FabricationError(found[0].text)


# ---------------------------------------------------------------------------------------------
# the parts


@dataclasses.dataclass
class Parts:
    """The palm and the right finger's phalanges (build123d solids, mm, each in its body frame)."""

    design: Design
    settings: FabSettings
    dims: Dims
    palm: Any
    phalanges: tuple[Any, ...]
    cheek_profile: list  # phalanx 1's proximal cheeks: [lug and outer edge, triangle] outlines (its frame)
    profiles: dict[str, dict]  # 2-D outlines for the drawings

    def by_name(self) -> dict[str, Any]:
        return {"palm": self.palm, **{f"phalanx{i + 1}": p for i, p in enumerate(self.phalanges)}}


def _slab_ranges(slab: str, c: float) -> tuple[tuple[float, float], ...]:
    if slab == "full":
        return ((-DEPTH / 2, DEPTH / 2),)
    if slab == "tongue":
        return ((-TONGUE / 2, TONGUE / 2),)
    return _slabs(c)


def _piece_solids(piece: Piece, st: FabSettings) -> list:
    """The piece extruded over its slab(s): a circle's hull with the circle exact."""
    out = []
    for y0, y1 in _slab_ranges(piece.slab, st.pin_clearance_mm):
        if piece.circle is None:
            out.append(_prism(list(piece.points), y0, y1))
        elif piece.points:
            out.append(_hull_prism(piece.circle, piece.points, y0, y1))
        else:
            out.append(_disc(*piece.circle, y0, y1))
    return out


def piece_polygon(piece: Piece) -> list[tuple[float, float]]:
    """The piece's outline in its plane (a circle as 48 points), for the drawings."""
    if piece.circle is None:
        return list(piece.points)
    return convex_hull(circle_points(*piece.circle) + list(piece.points))


def _phalanx(ol: Outline, i: int, paths) -> tuple[Any, dict]:
    dm, st = ol.dims, ol.settings
    name = f"phalanx{i + 1}"
    pieces = ol.of(name)
    (body,) = ol.of(name, "body")
    outline_: dict[str, Any] = {"body": list(body.points), "bores": [(0.0, 0.0)]}
    if i == 0:  # joint 1's tongue is the palm's: cheeks here (outline.py)
        outline_["proximal"] = (
            "cheeks",
            [piece_polygon(p) for p in ol.of(name, "cheek") + ol.of(name, "cheek-triangle")],
        )
    else:
        (tongue,) = ol.of(name, "tongue")
        outline_["proximal"] = ("tongue", [piece_polygon(tongue)])
        outline_["wrap"] = tongue.disc
    for lug in ol.of(name, "lug"):
        outline_["distal"] = ("cheeks", [piece_polygon(lug)])
        outline_["bores"].append(lug.disc[:2])
    parts = [s for p in pieces for s in _piece_solids(p, st)]
    solid = parts[0].fuse(*parts[1:]).clean()
    bb = solid.bounding_box()
    tools = _slot_tools(
        paths[name],
        st.channel_half,
        (bb.min.X, bb.min.Z, bb.max.X, bb.max.Z),
        extend_last=2 * st.channel_half if i == 2 else 0.0,
    )
    if tools:
        solid = solid.cut(*tools)
    if i > 0:  # the wrap disc stays whole: the tendon lies on it
        cx, cz, r = outline_["wrap"]
        solid = solid.fuse(_disc(cx, cz, r, -TONGUE / 2, TONGUE / 2))
    bores = [_disc(x, z, st.bore_radius, -DEPTH / 2 - 1, DEPTH / 2 + 1) for x, z in outline_["bores"]]
    solid = solid.cut(*bores).clean()
    outline_["channel"] = (-dm.n_p[i], dm.u0[i], dm.u1[i])
    return _one_solid(solid, name), outline_


def _palm(ol: Outline, paths, cheek: list) -> tuple[Any, dict]:
    dm, st = ol.dims, ol.settings
    c, L0 = st.pin_clearance_mm, dm.L0
    (body,) = ol.of("palm", "body")
    box = list(body.points)
    solid = _prism(box, -DEPTH / 2, DEPTH / 2)
    # phalanx 1's cheeks swept over 0..q1_max about joint 1: the lug and outer edge enlarged by the
    # clearance; the triangle as it is (its inner edge reaches the palm top only at q1_max, where
    # the body's corner does too: the model's limit)
    tear, tri = cheek
    grown = [convex_hull([(x + dx, z + dz) for x, z in tear for dx in (-c, c) for dz in (-c, c)]), tri]
    stops = ol.of("palm", "stop")
    if not stops:
        raise FabricationError("palm: the joint stop could not be made (theta and the cheek leave no room)")
    relief_polys = []
    for s in (+1, -1):
        jx = s * L0
        for t in np.linspace(0.0, 1.0, 25):
            phi = dm.theta - t * dm.q_max[0]  # phalanx 1's axis from +z, outward positive
            relief_polys += [[to_world(p, phi, s, jx) for p in poly] for poly in grown]
    adds = [s for p in ol.of("palm", "wrap") + stops for s in _piece_solids(p, st)]
    reliefs = [
        r
        for y0, y1 in ((TONGUE / 2, DEPTH / 2 + 1), (-DEPTH / 2 - 1, -TONGUE / 2))
        for r in _region_solids(relief_polys, y0, y1)
    ]
    solid = solid.cut(*reliefs).fuse(*adds).clean()
    mirrored = [np.column_stack([-p[:, 0], p[:, 1]]) for p in paths["palm"]]
    bb = solid.bounding_box()
    box2 = (bb.min.X, bb.min.Z, bb.max.X, bb.max.Z)
    tools = _region_solids(
        _slot_polygons(paths["palm"], st.channel_half, box2) + _slot_polygons(mirrored, st.channel_half, box2),
        -st.channel_half,
        st.channel_half,
    )
    solid = solid.cut(*tools)
    wraps = ol.of("palm", "wrap")
    solid = solid.fuse(*[_disc(*w.disc, -TONGUE / 2, TONGUE / 2) for w in wraps])
    solid = solid.cut(*[_disc(s * L0, 0.0, st.bore_radius, -DEPTH / 2 - 1, DEPTH / 2 + 1) for s in (1, -1)]).clean()
    rb1 = wraps[0].disc[2]
    out = {
        "body": box,
        "stop": list(stops[0].points),
        "bores": [(L0, 0.0), (-L0, 0.0)],
        "wrap": (L0, 0.0, rb1),
        "exit": (L0 - dm.R[0], -PALM_T, 0.0),
    }
    return _one_solid(solid, "palm"), out


def build_parts(design: Design, settings: FabSettings | None = None) -> Parts:
    """The palm and the right finger's three phalanges; raises FabricationError (one line) for a
    wall under the minimum or parts that collide at rest."""
    st = settings or FabSettings()
    dm = dims(design)
    check_walls(dm, st)
    paths = tendon_paths(design)
    ol = outline(design, st, dm=dm)
    phalanges, profiles = [], {}
    for i in range(3):
        solid, prof = _phalanx(ol, i, paths)
        phalanges.append(solid)
        profiles[f"phalanx{i + 1}"] = prof
    cheek = profiles["phalanx1"]["proximal"][1]
    palm, prof = _palm(ol, paths, cheek)
    profiles["palm"] = prof
    parts = Parts(
        design=design,
        settings=st,
        dims=dm,
        palm=palm,
        phalanges=tuple(phalanges),
        cheek_profile=cheek,
        profiles=profiles,
    )
    check_collisions(parts)
    return parts


# ---------------------------------------------------------------------------------------------
# poses and the assembly


def placements(dm: Dims, q, side: int = +1):
    """build123d Locations of phalanges 1..3 at joint angles ``q`` (rad), from the model's
    planar layout (``geometry.phalanx_frames``)."""
    bd = _bd()
    locs = []
    for origin, u_dir, n_dir in phalanx_frames(dm.layout, q, side=+1):
        plane = bd.Plane(
            origin=(origin[0] * MM, 0.0, origin[1] * MM),
            x_dir=(-n_dir[0], 0.0, -n_dir[1]),
            z_dir=(u_dir[0], 0.0, u_dir[1]),
        )
        locs.append(bd.Location(plane))
    return locs


def posed(parts: Parts, q=(0.0, 0.0, 0.0), *, both: bool = True) -> dict[str, Any]:
    """Every part placed at joint angles ``q``: palm, R_phalanx1..3 and (``both``) their mirror
    images L_phalanx1..3."""
    bd = _bd()
    out: dict[str, Any] = {"palm": parts.palm}
    for i, (p, loc) in enumerate(zip(parts.phalanges, placements(parts.dims, q)), start=1):
        out[f"R_phalanx{i}"] = p.moved(loc)
    if both:
        for i in (1, 2, 3):
            out[f"L_phalanx{i}"] = out[f"R_phalanx{i}"].mirror(bd.Plane.YZ)
    return out


def common_volume(a, b) -> float:
    inter = a.intersect(b)
    return 0.0 if inter is None else float(sum(s.volume for s in inter.solids()))


def check_collisions(parts: Parts, q=(0.0, 0.0, 0.0)) -> None:
    """Parts that overlap at rest: one line naming them and how much."""
    at = posed(parts, q, both=False)
    names = list(at)
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            v = common_volume(at[names[a]], at[names[b]])
            if v > COLLISION_VOLUME:
                raise FabricationError(f"{names[b]} collides with {names[a]} at rest: they overlap by {v:.3g} mm³")
    for i in (1, 2, 3):
        x_min = at[f"R_phalanx{i}"].bounding_box().min.X
        if x_min < -1e-6:
            raise FabricationError(
                f"phalanx{i} collides with the other finger at rest: it reaches x = {x_min:.1f} mm, across the "
                "symmetry plane x = 0 (a larger L0 or theta, or a smaller H1, moves it out)"
            )


def assembly(parts: Parts, q=(0.0, 0.0, 0.0)):
    """One labelled build123d Compound of the palm and both fingers at joint angles ``q``."""
    bd = _bd()
    children = []
    for name, shape in posed(parts, q).items():
        shape = bd.Solid(shape.wrapped) if not isinstance(shape, bd.Solid) else shape
        shape.label = name
        children.append(shape)
    comp = bd.Compound(children=children)
    comp.label = "gripper"
    return comp


# ---------------------------------------------------------------------------------------------
# the parts against the grasped object


def object_solid(obj, z_mm: float, shrink: float = OBJECT_SHRINK):
    """The grasped object (a GraspObject) centred at height z_mm, 60 mm deep along Y, made
    smaller by ``shrink`` all round."""
    from ..sim.shapes import shape_of

    bd = _bd()
    depth = obj.depth * MM
    sh = shape_of(obj)
    round_, hx, hz = sh.section(obj)
    hx, hz = hx * MM - shrink, hz * MM - shrink
    if round_ and not sh.prism:  # a solid of revolution about z (the sphere)
        return bd.Solid.make_sphere(hx, bd.Plane(origin=(0, 0, z_mm)))
    if round_:
        return bd.Solid.make_cylinder(
            hx, depth, bd.Plane(origin=(0, -depth / 2, z_mm), x_dir=(1, 0, 0), z_dir=(0, 1, 0))
        )
    return bd.Solid.make_box(2 * hx, depth, 2 * hz, bd.Plane(origin=(-hx, -depth / 2, z_mm - hz)))


def object_interference(parts: Parts, obj, q, z_m: float) -> dict[str, float]:
    """mm³ of each part (palm, right phalanges at angles ``q``) inside the object at height z_m
    (m) deeper than OBJECT_SHRINK: material where the model has none (its joint circles have no
    contacts, its phalanges are boxes), which the printed hand would push into the object."""
    o = object_solid(obj, z_m * MM)
    out = {}
    for name, shape in posed(parts, q, both=False).items():
        v = common_volume(shape, o)
        if v > COLLISION_VOLUME:
            out[name] = v
    return out
