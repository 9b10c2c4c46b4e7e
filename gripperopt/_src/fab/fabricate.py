"""`gripperopt fabricate`: a design -> STEP and STL of the parts, an assembly, the spring sheet,
drawings and the BOM, written all at once (built and checked in memory first, then moved into
place, so a design that cannot be made leaves no file behind)."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
import shutil
import tempfile
import time
from typing import Any
from pathlib import Path

from ..sim.design_space import Design
from ..sim.task import Task, paper_task
from . import bom, buildable, drawing, springs
from .buildable import OBJECT_SHRINK, Problem
from .outline import PART_NAMES
from .parts import Parts, assembly, build_parts
from .settings import FabricationError, FabSettings

STEP_VOLUME_REL = 1e-3  # a STEP read back must have its part's volume within 0.1 %
STL_TOLERANCE = 0.01  # mm, linear deflection of the STL tessellation
STL_ANGULAR = 0.2  # rad


@dataclasses.dataclass
class FabResult:
    out: Path
    files: list[str]
    parts: Parts
    springs: list[springs.SpringRow]
    tendon_mm: dict[str, float]
    checks: dict[str, dict]
    seconds: float
    interference: dict[str, dict[str, float]] = dataclasses.field(default_factory=dict)  # grasp -> part -> mm deep
    problems: list[Problem] = dataclasses.field(default_factory=list)  # buildable.problems: why not as simulated

    def warnings(self) -> list[str]:
        """The reasons the printed hand would not grasp as simulated (buildable.py), one line each."""
        return [p.text for p in self.problems]


def _csv_text(fields, records) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    w.writeheader()
    for r in records:
        w.writerow(r)
    return buf.getvalue()


def _mesh_check(stl: Path, volume: float) -> dict:
    import trimesh

    mesh = trimesh.load_mesh(stl, file_type="stl")
    out: dict[str, Any] = {
        "watertight": bool(mesh.is_watertight),
        "winding_consistent": bool(mesh.is_winding_consistent),
        "volume_mm3": float(mesh.volume),
        "cad_volume_mm3": volume,
        "triangles": int(len(mesh.faces)),
    }
    try:
        import manifold3d

        man = manifold3d.Manifold(
            manifold3d.Mesh(vert_properties=mesh.vertices.astype("float32"), tri_verts=mesh.faces.astype("uint32"))
        )
        out["manifold"] = man.status() == manifold3d.Error.NoError
    except Exception as e:  # noqa: BLE001 - reported, not fatal: trimesh's checks stand
        out["manifold"] = f"not checked: {e}"
    return out


def _step_check(path: Path, volume: float) -> dict:
    import build123d as bd

    back = bd.import_step(str(path))
    v = float(back.volume)
    return {"volume_mm3": v, "rel_error": abs(v - volume) / volume, "solids": len(back.solids())}


def spring_sheet_md(design: Design, rows, settings: FabSettings) -> str:
    lines = [
        "# Spring sheet",
        "",
        f"Design mode: {design.mode}. Music wire (ASTM A228), E = 207 GPa; k = E d^4 / (64 D n) per radian; "
        "bending stress K_i 32 M / (pi d^3) at the largest angle the simulation reached (Wahl's inner factor), "
        "against 78 % of S_ut = 2211 MPa mm^0.145 / d^0.145.",
        "",
        f"Each spring sits on its joint's {settings.pin_diameter_mm:.1f} mm pin: outside diameter <= 2 R_i, inside "
        f"diameter under load >= the bore, body (n + 1) d <= {springs.SPRING_BODY_MAX:g} mm; legs reach "
        f"{springs.LEG_EXTRA:g} mm past the next part's near end.",
        "",
    ]
    if design.mode == "variable":
        lines += [
            "Variable mode: each joint has two spring seats, one on each side of the finger on its pin. The "
            "base spring (the softer set's stiffness) is engaged in every grasp; the lock spring (the stiffer "
            "set's S less the base's) sits in the other seat, and a lock (a pawl on the joint's parent part that "
            "holds the lock spring's free leg, engaged with the finger open) adds it for the stiffer set's grasps "
            "only. A set within 2 % of the base needs no lock spring. The pawl itself is not designed here (see "
            "the BOM); both springs are checked against the catalogue and at the largest angle of the grasps "
            "in which they are engaged.",
            "",
        ]
    lines += [
        "| joint | spring | S (N·m/rad) | engaged in | angle (deg) | torque (N·mm) | R (mm) | wire d (mm) | coil D (mm) | "
        "coils | leg (mm) | k (N·m/rad) | stress / limit (MPa) | flags |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        engaged = "every grasp" if r.stiffness_set in ("S", "base") else f"the {r.stiffness_set.split()[-1]} grasps"
        sp = r.spring
        cells = [
            str(r.joint),
            r.stiffness_set,
            f"{r.S:g}",
            engaged,
            f"{r.angle_deg:.1f} ({r.grasp})",
            f"{1e3 * r.torque:.2f}",
            f"{r.radius_mm:.1f}",
        ]
        if sp is None:
            cells += ["-"] * 6
        else:
            cells += [
                f"{sp.wire_mm:.2f}",
                f"{sp.coil_mm:.2f}",
                f"{sp.coils:g}",
                f"{sp.leg_mm:.1f}",
                f"{sp.rate:.4g}",
                f"{sp.stress_mpa:.0f} / {sp.limit_mpa:.0f}",
            ]
        cells.append(": ".join(t for t in (" ".join(r.flags), r.note) if t))
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Flags: `no-fit` no catalogue spring fits the joint radius; `too-soft` S is below the softest spring "
        "that fits; `too-stiff` above the stiffest; `stress` over the stress limit at the largest angle; `rate` "
        f"no spring within {100 * springs.RATE_TOLERANCE:g} % of S; `no-seat` more springs than the joint's "
        f"{springs.SEATS} seats.",
        "",
    ]
    return "\n".join(lines)


def _readme(design, parts: Parts, files, checks, lengths, seconds, pose_name, warnings=()) -> str:
    st = parts.settings
    lines = [
        "# Fabrication files",
        "",
        f"Written by `gripperopt fabricate` in {seconds:.1f} s. Units: mm. CAD kernel: build123d (OpenCASCADE).",
        "",
        "The palm and the right finger's three phalanges; the left finger is the mirror image, and since "
        "every phalanx is symmetric along its pins the left one is the same part turned over: print two of "
        "each phalanx. Each part is in its MuJoCo body's frame (X = -n toward the outer side, Y along the "
        "pins, Z along the finger from its joint), so the model's joint, site and geom positions apply "
        "unchanged.",
        "",
        "| file | what it is |",
        "|---|---|",
    ]
    desc = {"palm": "the palm", "phalanx1": "phalanx 1", "phalanx2": "phalanx 2", "phalanx3": "phalanx 3"}
    for f in files:
        stem = Path(f).stem
        if f.endswith(".step") and stem in desc:
            what = f"{desc[stem]}, STEP (B-rep, for CAD)"
        elif f.endswith(".stl"):
            what = f"{desc.get(stem, stem)}, STL (for a slicer)"
        elif f.endswith(".svg"):
            what = f"dimensioned drawing of {desc.get(stem.removesuffix('_drawing'), stem)}"
        else:
            what = {
                "assembly_rest.step": "assembly at rest (both fingers)",
                f"assembly_{pose_name}.step": f"assembly at the {pose_name} grasp's settled angles",
                "assembly.png": f"picture of the assembly at rest and at the {pose_name} grasp's settled angles",
                "springs.csv": "spring sheet (one row per joint and stiffness set)",
                "springs.md": "spring sheet, readable",
                "bom.csv": "bill of materials",
                "design.json": "the design",
                "README.md": "this file",
            }.get(f, "")
        lines.append(f"| `{f}` | {what} |")
    lines += [
        "",
        "Settings: " + ", ".join(f"{k} = {v:g}" for k, v in dataclasses.asdict(st).items()),
        "",
        "Checks (run on the written files):",
        "",
    ]
    for name, c in checks.items():
        lines.append(
            f"- {name}: STL watertight {c['stl']['watertight']}, manifold {c['stl']['manifold']}, "
            f"volume {c['stl']['volume_mm3']:.1f} mm³ (CAD {c['stl']['cad_volume_mm3']:.1f}); STEP read back "
            f"{c['step']['volume_mm3']:.1f} mm³ ({100 * c['step']['rel_error']:.3g} %)"
        )
    lines += [
        "",
        "Built as simulated? The parts against the grasped objects at the simulation's settled states "
        f"(deeper than {OBJECT_SHRINK:g} mm counts) and the springs against the catalogue "
        "(`gripperopt fabricate --check`, the rule the optimiser's --buildable uses): "
        + ("yes, no problem found." if not warnings else "no:"),
    ]
    lines += [f"- {w}" for w in warnings]
    lines += [
        "",
        "Tendon (model path, fingertip to palm exit): " + ", ".join(f"{k} {v:.1f} mm" for k, v in lengths.items()),
        "",
    ]
    return "\n".join(lines)


def fabricate(
    design: Design,
    out: str | Path,
    *,
    settings: FabSettings | None = None,
    task: Task | None = None,
    grasps: dict | None = None,
    check: bool = True,
    pose: str | None = None,
) -> FabResult:
    """Builds the parts of ``design`` and writes them with the spring sheet, drawings and BOM into
    ``out`` (created). ``grasps`` (name -> GraspResult) saves simulating the task's grasps again;
    ``pose``: the grasp whose settled angles pose the second assembly (default: a pinch grasp of the
    task, else its first). Raises FabricationError (one line) before writing anything."""
    t0 = time.perf_counter()
    import build123d as bd

    from ..sim.evaluate import grasp as run_grasp

    st = settings or FabSettings()
    task = task or paper_task()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FabricationError(f"-o/--out '{out}' is a file; allowed: a folder (created if missing)")
    parts = build_parts(design, st)
    if grasps is None:
        grasps = {g.name: run_grasp(design, g) for g in task.grasps}
    rows = buildable.spring_rows(design, task, grasps, st, dm=parts.dims)
    lengths = bom.tendon_lengths(design, grasps)
    if pose is None:
        posing = [g.name for g in task.grasps if g.grasp_type.poses_assembly]  # the pinch grasps
        pose = (posing or list(task.names))[0]
    interference = buildable.intrusions(design, task, grasps, st, dm=parts.dims)
    problems = buildable.problems(design, task, grasps, st)
    q_pose = tuple(float(v) for v in grasps[pose].q[1])
    if not all(math.isfinite(v) for v in q_pose):
        q_pose = (0.0, 0.0, 0.0)

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".fab-", dir=out.parent))
    files, checks = [], {}
    try:
        for name, shape in parts.by_name().items():
            step, stl = tmp / f"{name}.step", tmp / f"{name}.stl"
            bd.export_step(shape, str(step))
            bd.export_stl(shape, str(stl), tolerance=STL_TOLERANCE, angular_tolerance=STL_ANGULAR)
            files += [step.name, stl.name]
            if check:
                checks[name] = {
                    "stl": _mesh_check(stl, float(shape.volume)),
                    "step": _step_check(step, float(shape.volume)),
                }
                c = checks[name]
                if not (
                    c["stl"]["watertight"] and c["stl"]["volume_mm3"] > 0 and c["step"]["rel_error"] <= STEP_VOLUME_REL
                ):
                    raise FabricationError(f"{name}: the written files failed their checks ({c}); nothing was written")
        bd.export_step(assembly(parts), str(tmp / "assembly_rest.step"))
        bd.export_step(assembly(parts, q_pose), str(tmp / f"assembly_{pose}.step"))
        files += ["assembly_rest.step", f"assembly_{pose}.step"]
        from .picture import assembly_png

        from ..sim.shapes import shape_of

        ob = task.grasp(pose).object
        round_, hx, hz = shape_of(ob).section(ob)
        z_obj = float(grasps[pose].object_z) * 1e3
        (tmp / "assembly.png").write_bytes(assembly_png(parts, q_pose, pose, (round_, z_obj, (hx * 1e3, hz * 1e3))))
        files.append("assembly.png")
        (tmp / "palm_drawing.svg").write_text(drawing.palm_svg(parts))
        files.append("palm_drawing.svg")
        for i in (1, 2, 3):
            (tmp / f"phalanx{i}_drawing.svg").write_text(drawing.phalanx_svg(parts, i))
            files.append(f"phalanx{i}_drawing.svg")
        (tmp / "springs.csv").write_text(_csv_text(springs.SHEET_FIELDS, springs.sheet_records(rows)))
        (tmp / "springs.md").write_text(spring_sheet_md(design, rows, st))
        part_files = {n: f"{n}.step, {n}.stl" for n in PART_NAMES}
        (tmp / "bom.csv").write_text(_csv_text(bom.BOM_FIELDS, bom.bom_rows(parts, rows, lengths, part_files)))
        import json

        (tmp / "design.json").write_text(json.dumps(design.to_dict(), indent=2) + "\n")
        files += ["springs.csv", "springs.md", "bom.csv", "design.json", "README.md"]
        seconds = time.perf_counter() - t0
        result = FabResult(
            out=out,
            files=files,
            parts=parts,
            springs=rows,
            tendon_mm=lengths,
            checks=checks,
            seconds=seconds,
            interference=interference,
            problems=problems,
        )
        (tmp / "README.md").write_text(_readme(design, parts, files, checks, lengths, seconds, pose, result.warnings()))
        out.mkdir(parents=True, exist_ok=True)
        for f in files:
            os.replace(tmp / f, out / f)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result.seconds = time.perf_counter() - t0
    return result


def check(
    design: Design,
    *,
    settings: FabSettings | None = None,
    task: Task | None = None,
    grasps: dict | None = None,
    cad: bool = True,
) -> list[Problem]:
    """Why ``design`` cannot be built as simulated (empty: it can): buildable.problems at the task's
    grasps (simulated unless given) and, with ``cad``, the CAD parts themselves (a part that falls
    apart or collides at rest: build_parts' errors). Writes nothing."""
    st = settings or FabSettings()
    task = task or paper_task()
    if grasps is None:
        found = buildable.simulated_problems(design, task, settings=st)
    else:
        found = buildable.problems(design, task, grasps, st)
    if cad and not buildable.wall_problems(buildable.dims(design), st):  # else build_parts refuses with the first
        try:
            build_parts(design, st)
        except FabricationError as e:
            found.insert(0, Problem("build.parts", 1.0, str(e)))
    return found


__all__ = ["FabResult", "check", "fabricate"]
