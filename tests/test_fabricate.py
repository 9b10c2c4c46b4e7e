"""`gripperopt fabricate`: the parts agree with the MuJoCo model, the files are sound, the spring
formula, and the errors (issue 26)."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

import gripperopt as g

build123d = pytest.importorskip("build123d", reason="the fab extra (build123d) is not installed")
trimesh = pytest.importorskip("trimesh")

PRESETS = ("paper-fixed-best", "paper-variable-best", "paper-fixed-average", "paper-variable-average")
GEOMETRY_TOL_MM = 0.05  # the parts vs the model's joints, sites and geoms
CONTACT_TOL_MM = 0.2  # the posed assembly vs the simulation's contact points
STEP_VOLUME_REL = 1e-3
CLI = [sys.executable, "-m", "gripperopt"]

_PARTS: dict[str, object] = {}


def parts_of(name: str):
    if name not in _PARTS:
        _PARTS[name] = g.build_parts(g.preset(name))
    return _PARTS[name]


def signed_distance(shape, p) -> float:
    """mm from the point p (mm) to the part's material: > 0 outside, < 0 inside."""
    v = build123d.Vector(*map(float, p))
    dist = shape.distance_to(v)
    return -dist if shape.is_inside(v) else dist


def model_at(design, q):
    m = g.build_spec(design, None).compile()
    d = mujoco.MjData(m)
    for side in "LR":
        for i in (1, 2, 3):
            d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_joint{i}")]] = q[i - 1]
    mujoco.mj_forward(m, d)
    return m, d


def _id(m, kind, name):
    i = mujoco.mj_name2id(m, kind, name)
    assert i >= 0, name
    return i


@pytest.mark.parametrize("name", [*PRESETS[:2], *(pytest.param(n, marks=pytest.mark.slow) for n in PRESETS[2:])])
def test_parts_lie_where_the_model_puts_joints_sites_and_geoms(name):
    ps = parts_of(name)
    st = ps.settings
    for frac in (0.0, 0.6):
        q = tuple(frac * qm for qm in ps.dims.q_max)
        at = g.fab_parts.posed(ps, q, both=False)
        m, d = model_at(ps.design, q)
        where = f"{name} at {frac:g} q_max"
        # joint bores: every bore edge of a part lies on one of its joints, and each joint has its bore
        anchor = {
            n: d.xanchor[_id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] * 1e3
            for n in ("L_joint1", "R_joint1", "R_joint2", "R_joint3")
        }
        expected = {
            "palm": ("L_joint1", "R_joint1"),
            "R_phalanx1": ("R_joint1", "R_joint2"),
            "R_phalanx2": ("R_joint2", "R_joint3"),
            "R_phalanx3": ("R_joint3",),
        }
        for part, joints in expected.items():
            centres = [
                e.arc_center
                for e in at[part].edges()
                if e.geom_type == build123d.GeomType.CIRCLE and abs(e.radius - st.bore_radius) < 1e-6
            ]
            hits = {j: 0 for j in joints}
            for c in centres:
                off, j = min((math.hypot(c.X - anchor[j][0], c.Z - anchor[j][2]), j) for j in joints)
                assert off < GEOMETRY_TOL_MM, f"{where}: a bore of {part} is {off:.4f} mm from its nearest joint {j}"
                hits[j] += 1
            assert all(v >= 2 for v in hits.values()), f"{where}: {part} lacks a bore (edges per joint: {hits})"
        # tendon holes: each pulley site lies in its phalanx's channel, a channel half-width from the walls
        for i in (1, 2, 3):
            for end in "ab":
                p = d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE, f"R_p{i}{end}")] * 1e3
                dist = signed_distance(at[f"R_phalanx{i}"], p)
                assert abs(dist - st.channel_half) < GEOMETRY_TOL_MM, (
                    f"{where}: site p{i}{end} is {dist:.4f} mm from phalanx {i}'s material, not {st.channel_half:.2f}"
                )
        # contact faces: the 8 corners of each phalanx geom lie on the part's surface
        for i in (1, 2, 3):
            gid = _id(m, mujoco.mjtObj.mjOBJ_GEOM, f"R_phalanx{i}")
            c, R, h = d.geom_xpos[gid] * 1e3, d.geom_xmat[gid].reshape(3, 3), m.geom_size[gid] * 1e3
            for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
                dist = signed_distance(at[f"R_phalanx{i}"], c + R @ (h * s))
                assert abs(dist) < GEOMETRY_TOL_MM, (
                    f"{where}: a corner of geom R_phalanx{i} is {dist:.4f} mm off the part"
                )
            # the contact face's centre, and just outside it is outside the part
            inner = c + R @ (h * np.array([-1.0, 0.0, 0.0]))  # x_local = -n: the inner face is at -x
            assert abs(signed_distance(at[f"R_phalanx{i}"], inner)) < GEOMETRY_TOL_MM
            assert signed_distance(at[f"R_phalanx{i}"], inner + R @ np.array([-0.2, 0, 0])) > 0.1
        # the palm's contact face (top, z = 0): the middle slab up to the tendon exits; the outer slabs up
        # to the relief around joint 1's pin for phalanx 1's lugs; beside the tendon slot (near joint 1's
        # limit the model's tendon runs straight from phalanx 1's pulley to the palm exit, through the
        # palm's corner)
        dm = ps.dims
        reach = g.fab_outline.lug_radius(st) + st.pin_clearance_mm + 1.0
        y_mid = st.channel_half + 0.5
        for y, x_max in (
            (-y_mid, dm.L0 - dm.R[0] - 1.5),
            (y_mid, dm.L0 - dm.R[0] - 1.5),
            (-6.0, dm.L0 - reach),
            (6.0, dm.L0 - reach),
        ):
            for x in np.linspace(-x_max, x_max, 7):
                dist = signed_distance(at["palm"], (x, y, 0.0))
                assert abs(dist) < GEOMETRY_TOL_MM, (
                    f"{where}: the palm top at x = {x:.1f}, y = {y} is {dist:.4f} mm off"
                )


@pytest.mark.parametrize("name", [PRESETS[0], pytest.param(PRESETS[1], marks=pytest.mark.slow)])
def test_the_tendon_path_runs_free_of_every_part(name):
    """The model's tendon centre line (wrap points and arcs) keeps half the tendon's diameter from
    every part: the whole path at rest and at 0.35 q_max; and with each joint alone at 0.9 of its
    limit, the piece each part's slot is cut for (elsewhere a fully flexed joint puts the tendon
    inside the neighbouring part, which the model allows)."""
    ps = parts_of(name)
    need = ps.settings.tendon_diameter_mm / 2 - GEOMETRY_TOL_MM
    qm = ps.dims.q_max
    poses = [("rest", (0.0, 0.0, 0.0), False), ("0.35 q_max", tuple(0.35 * v for v in qm), False)]
    poses += [
        (f"joint {j + 1} at 0.9 q_max", tuple(0.9 * qm[k] if k == j else 0.0 for k in range(3)), True) for j in range(3)
    ]
    for label, q, pieces in poses:
        at = g.fab_parts.posed(ps, q, both=False)
        m, d = model_at(ps.design, q)
        path, sites = g.fab_parts.tendon_world_path(m, d, _id(m, mujoco.mjtObj.mjOBJ_TENDON, "R_tendon"), sites=True)
        for part, shape in at.items():
            piece = path
            if pieces:
                first, last = g.fab_parts.SITE_RANGE[part.removeprefix("R_")]
                piece = path[sites[first] : sites[last] + 1]
            piece = piece * 1e3
            pts = [a + t * (b - a) for a, b in zip(piece[:-1], piece[1:]) for t in (0.0, 0.5)] + [piece[-1]]
            worst = min(signed_distance(shape, p) for p in pts)
            assert worst >= need, f"{name}, {label}: the tendon comes {worst:.3f} mm near {part} (needs {need:.2f})"


def test_joint_stop_holds_the_rest_angle_and_the_range_is_free():
    ps = parts_of("paper-fixed-best")
    rest = g.fab_parts.posed(ps, (0.0, 0.0, 0.0), both=False)
    gap = rest["palm"].distance_to(rest["R_phalanx1"])
    assert gap < GEOMETRY_TOL_MM, f"phalanx 1 does not rest on the palm's stop at theta: gap {gap:.4f} mm"
    opened = g.fab_parts.posed(ps, (math.radians(-1.0), 0.0, 0.0), both=False)
    v = g.fab_parts.common_volume(opened["palm"], opened["R_phalanx1"])
    assert v > 0.1, f"opening joint 1 by 1 deg past theta overlaps the stop by only {v:.4f} mm³"
    names = list(rest)
    qm = ps.dims.q_max
    for j, frac in ((0, 0.5), (0, 0.97), (1, 0.97), (2, 0.97)):  # each joint through its range, the others at rest
        at = g.fab_parts.posed(ps, tuple(frac * qm[k] if k == j else 0.0 for k in range(3)), both=False)
        for a in range(len(names)):
            for b in range(a + 1, len(names)):
                v = g.fab_parts.common_volume(at[names[a]], at[names[b]])
                assert v < g.fab_parts.COLLISION_VOLUME, (
                    f"{names[a]} and {names[b]} overlap by {v:.4f} mm³ with joint {j + 1} at {frac} q_max"
                )


def test_the_posed_assembly_touches_the_box_where_the_simulation_does():
    design = g.preset("paper-fixed-best")
    ps = parts_of("paper-fixed-best")
    res = g.grasp(design, "box")
    gm = g.compile_grasp_model(design, "box")
    m, d = gm.model, mujoco.MjData(gm.model)
    for row, qs in zip(gm.finger_qadr, res.q):
        d.qpos[row] = qs
    d.qpos[gm.object_qadr] = res.object_z - gm.start_z  # the slide joint moves the body from its start
    mujoco.mj_forward(m, d)
    at = g.fab_parts.posed(ps, res.q[1], both=False)
    by_geom = {gm.palm_geom: "palm", **{int(gm.phalanx_geoms[1, i]): f"R_phalanx{i + 1}" for i in range(3)}}
    checked = 0
    for c in d.contact[: d.ncon]:
        other = c.geom2 if c.geom1 == gm.object_geom else c.geom1 if c.geom2 == gm.object_geom else None
        if other not in by_geom:
            continue
        dist = signed_distance(at[by_geom[other]], c.pos * 1e3)
        assert abs(dist) < CONTACT_TOL_MM, f"a box contact on {by_geom[other]} is {dist:.3f} mm from the part"
        checked += 1
    assert checked >= 2, f"only {checked} contacts with the right finger and the palm"
    # and no part reaches into the box deeper than the model's contacts do
    hit = g.fab_parts.object_interference(ps, gm.obj, res.q[1], res.object_z)
    assert not hit, f"parts inside the box: {hit}"


def test_fabricate_writes_sound_files(tmp_path):
    design = g.preset("paper-variable-best")
    res = g.fabricate(design, tmp_path / "fab")
    out = res.out
    for name in ("palm", "phalanx1", "phalanx2", "phalanx3"):
        solid = res.parts.by_name()[name]
        mesh = trimesh.load_mesh(out / f"{name}.stl")
        assert mesh.is_watertight and mesh.is_winding_consistent, f"{name}.stl is not watertight"
        assert mesh.volume > 0, f"{name}.stl has volume {mesh.volume}"
        assert abs(mesh.volume - solid.volume) / solid.volume < 5e-3, f"{name}.stl: {mesh.volume} vs {solid.volume}"
        back = build123d.import_step(str(out / f"{name}.step"))
        rel = abs(back.volume - solid.volume) / solid.volume
        assert rel < STEP_VOLUME_REL, f"{name}.step reads back {back.volume:.3f} mm³ vs {solid.volume:.3f} ({rel:.2e})"
    # this design's box rests on the palm over joint 1 (L0 = 15 mm = the box's half width): the joint's
    # hardware (the palm's wrap disc, phalanx 1's lugs) is where the model has only a massless circle
    assert set(res.interference) == {"box"} and set(res.interference["box"]) == {"palm", "phalanx1"}, res.interference
    assert "box: palm reaches" in (out / "README.md").read_text()
    asm = build123d.import_step(str(out / "assembly_rest.step"))
    assert len(asm.solids()) == 7, f"the assembly has {len(asm.solids())} solids, not palm + 2 x 3 phalanges"
    # spring sheet: per joint a base spring (the softer set) and a lock spring (the difference) for the
    # stiffer set; S and the angle from the design and the grasps
    rows = list(csv.DictReader(open(out / "springs.csv")))
    for j in (1, 2, 3):
        se, sp = design[f"SE{j}"], design[f"SP{j}"]
        mine = {r["set"]: float(r["S_Nm_per_rad"]) for r in rows if r["joint"] == str(j)}
        stiffer = "SE" if se > sp else "SP"
        assert mine == {"base": min(se, sp), f"lock {stiffer}": abs(se - sp)}, (j, mine)
    for r in rows:
        if r["wire_d_mm"]:
            k = g.torsion_rate(float(r["wire_d_mm"]) * 1e-3, float(r["coil_D_mm"]) * 1e-3, float(r["active_coils"]))
            assert math.isclose(k, float(r["rate_Nm_per_rad"]), rel_tol=1e-3)
            assert float(r["coil_D_mm"]) + float(r["wire_d_mm"]) <= 2 * float(r["R_mm"]) + 1e-9
        elif float(r["S_Nm_per_rad"]) > 0:
            assert r["flags"], f"joint {r['joint']} {r['set']}: no spring and no flag saying why"
    sp3 = next(r for r in rows if r["joint"] == "3" and r["set"] == "lock SP")  # 1.901 N·m/rad on R3 = 4.9 mm
    assert "too-stiff" in sp3["flags"], sp3
    # BOM: the tendon's length at rest is the model's
    bom = list(csv.DictReader(open(out / "bom.csv")))
    m, d = model_at(design, (0.0, 0.0, 0.0))
    rest = d.ten_length[_id(m, mujoco.mjtObj.mjOBJ_TENDON, "R_tendon")] * 1e3
    tendon = next(r for r in bom if r["item"] == "tendon")
    assert f"rest {rest:.1f} mm" in tendon["description"], tendon
    assert {r["item"] for r in bom} >= {
        "palm",
        "phalanx1",
        "phalanx2",
        "phalanx3",
        "pin joint 1",
        "pin joint 2",
        "pin joint 3",
        "lock joint 1 (SE)",
        "lock joint 2 (SP)",
        "lock joint 3 (SP)",
    }
    # drawings: SVG that parses, with the design's values to 0.1 mm
    palm_svg = ET.parse(out / "palm_drawing.svg").getroot()
    texts = " ".join(t.text or "" for t in palm_svg.iter("{http://www.w3.org/2000/svg}text"))
    assert f"{2 * design['L0']:.1f} (2 L0)" in texts, texts
    ph3 = " ".join(
        t.text or "" for t in ET.parse(out / "phalanx3_drawing.svg").getroot().iter("{http://www.w3.org/2000/svg}text")
    )
    assert f"{2 * design['L6']:.1f} (2 L6)" in ph3 and f"{design['L5']:.1f} (L5)" in ph3, ph3


def test_spring_formula_known_answer():
    # d = 1 mm, D = 10 mm, n = 5, E = 207 GPa: k = 207e9 * 1e-12 / (64 * 0.01 * 5) = 0.0646875 N·m/rad
    assert math.isclose(g.torsion_rate(1e-3, 10e-3, 5.0, 207e9), 0.0646875, rel_tol=1e-6)
    # Wahl's inner factor at C = 10: 389 / 360; stress at 0.1 N·m: 389/360 * 32 * 0.1 / (pi 1e-9)
    s = g.springs.bending_stress(0.1, 1e-3, 10e-3)
    assert math.isclose(s, 389 / 360 * 3.2 / (math.pi * 1e-9), rel_tol=1e-9)
    sp, flags, _ = g.choose_spring(0.05, math.radians(60), 4.0, 2.3, 10.0)
    assert sp is not None and not flags, flags
    assert abs(sp.rate_error) <= g.springs.RATE_TOLERANCE and sp.outer_mm <= 8.0 and sp.stress_mpa <= sp.limit_mpa
    assert g.choose_spring(1e-7, 0.5, 4.0, 2.3, 10.0)[1] == ("too-soft",)
    assert g.choose_spring(10.0, 0.5, 4.0, 2.3, 10.0)[1] == ("too-stiff",)
    assert g.choose_spring(0.0, 0.5, 4.0, 2.3, 10.0)[0] is None


def run_cli(*args):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)


def test_errors_are_one_line_and_write_nothing(tmp_path):
    colliding = g.preset("paper-fixed-best").with_values(L0=10.0, H1=4.5, theta=0.0)
    g.save_design(colliding, tmp_path / "colliding.json")
    (tmp_path / "bad.toml").write_text("[fabrication]\nmin_wall = 1.0\n")
    cases = [
        (["fabricate", str(tmp_path / "colliding.json")], ["phalanx1", "collides", "x = -2.0 mm"]),
        (
            ["fabricate", "--design-name", "paper-fixed-best", "--min-wall", "1.5"],
            ["phalanx1", "inner face", "min_wall_mm"],
        ),
    ]
    for k, (args, words) in enumerate(cases):
        out = tmp_path / f"out{k}"
        r = run_cli(*args, "-o", str(out))
        assert r.returncode == 2, (args, r.returncode, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        for w in words:
            assert w in lines[0], (w, lines[0])
        assert not out.exists(), f"{args}: wrote {out} anyway"
    # settings: one line naming the field, the value and what is allowed
    with pytest.raises(
        g.FabricationError, match=r"pin_diameter_mm = 9 is not allowed; it must be a number in \[0.5, 6\]"
    ):
        g.fab_settings_from_dict({"pin_diameter_mm": 9})
    with pytest.raises(g.FabricationError, match=r"min_wall is not a setting; allowed: buildable, pin_diameter_mm"):
        g.load_fab_settings(tmp_path / "bad.toml")
    with pytest.raises(g.FabricationError, match="phalanx3: joint 3's wrap disc"):
        g.build_parts(
            g.preset("paper-fixed-best"), g.fab_settings_from_dict({"min_wall_mm": 1.5, "tendon_clearance_mm": 0.0})
        )


def test_study_fabricate_writes_a_folder_or_says_why_per_run(tmp_path):
    r = run_cli(
        "study",
        "--out",
        str(tmp_path / "s"),
        "--pop",
        "8",
        "--gens",
        "2",
        "--no-render",
        "--workers",
        "1",
        "--quiet",
        "--fabricate",
    )
    assert r.returncode == 0, r.stderr
    for mode in ("fixed", "variable"):
        line = next((ln for ln in r.stdout.splitlines() if ln.startswith(str(tmp_path / "s" / mode) + ":")), None)
        assert line is not None, r.stdout
        if "best design fabricated in" in line:
            assert (tmp_path / "s" / "fabrication" / mode / "README.md").is_file(), line
        else:
            assert "no feasible member" in line or "best design not fabricated: " in line, line
