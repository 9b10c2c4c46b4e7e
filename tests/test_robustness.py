"""Robustness of a design under seeded perturbations: reproducible, and the perturbations are what they say."""

import json
import subprocess
import sys

import numpy as np

from gripperopt import Perturbation, evaluate, get_object, perturbed_samples, preset, robustness
from gripperopt import feasible_designs

CLI = [sys.executable, "-m", "gripperopt"]
SAME_REL_TOL = 1e-6  # a fresh compile against the cached scene (they agree to ~1e-9)


def test_no_perturbation_gives_the_nominal_design_every_time():
    d = preset("paper-fixed-best")
    r = robustness(d, samples=3, seed=4, perturbation=Perturbation(0.0, 0.0, 0.0))
    for g in ("box", "cylinder"):
        nominal = r.nominal.grasps[g].F_A
        assert np.all(np.abs(r.F_A[g] / nominal - 1) < SAME_REL_TOL), (g, r.F_A[g], nominal)
    assert np.all(r.feasible == r.nominal.feasible)


def test_the_perturbations_have_the_asked_sizes():
    d = preset("paper-variable-best")
    p = Perturbation(stiffness_rel=0.2, size_mm=2.0, force_n=0.3)
    samples = perturbed_samples(d, samples=200, seed=1, perturbation=p)
    cyl, box = get_object("cylinder"), get_object("box")
    ratios = np.array([[s[0][k] / d[k] for k in ("SE1", "SP2", "SP3")] for s in samples])
    assert np.all(np.abs(ratios - 1) <= 0.2) and np.ptp(ratios) > 0.3  # spread over most of +-20 %
    radii = np.array([s[1].grasp("cylinder").object.radius - cyl.radius for s in samples]) * 1e3
    widths = np.array([2 * (s[1].grasp("box").object.half_x - box.half_x) for s in samples]) * 1e3
    heights = np.array([2 * (s[1].grasp("box").object.half_z - box.half_z) for s in samples]) * 1e3
    forces = np.array([s[1].grasp("box").force_target - 2.0 for s in samples])
    assert all(s[1].grasp("cylinder").force_target == s[1].grasp("box").force_target for s in samples)
    for name, v, lim in (
        ("radius", radii, 2.0),
        ("width", widths, 2.0),
        ("height", heights, 2.0),
        ("F_C", forces, 0.3),
    ):
        assert np.all(np.abs(v) <= lim) and np.ptp(v) > lim, f"{name}: range {v.min():.3g}..{v.max():.3g}"
    # each size is its own draw: independent (uniform draws of 200 samples: |r| < 0.3 by far)
    for (na, a), (nb, b) in [
        (("radius", radii), ("width", widths)),
        (("width", widths), ("height", heights)),
        (("radius", radii), ("F_C", forces)),
    ]:
        r = np.corrcoef(a, b)[0, 1]
        assert abs(r) < 0.3, f"{na} and {nb} changes should be independent draws, correlation {r:.2f}"
    assert samples[0][0]["SE2"] == 0.0  # a zero stiffness stays zero


def test_a_seed_run_twice_gives_the_same_samples_and_a_converged_design_spreads():
    d = feasible_designs()[0]
    a = robustness(d, samples=12, seed=7)
    b = robustness(d, samples=12, seed=7)
    for g in ("box", "cylinder"):
        assert np.array_equal(a.F_A[g], b.F_A[g], equal_nan=True)
    assert np.array_equal(a.feasible, b.feasible)
    assert a.nominal.feasible, a.nominal.reason
    spread = np.nanmax(a.F_A["cylinder"]) - np.nanmin(a.F_A["cylinder"])
    assert spread > 0.01 * a.nominal.grasps["cylinder"].F_A, "perturbations should move F_A"
    s = a.summary()
    assert s["samples"] == 12 and a.feasible.shape == (12,)
    assert s["feasible_share"] == a.feasible_share == np.count_nonzero(a.feasible) / 12, (
        f"expected the share {np.count_nonzero(a.feasible)} / 12 of feasible samples, got {s['feasible_share']}"
    )
    # a sample is feasible when every grasp reaches F_C and every contact and length constraint holds
    for k in (0, 1):
        sample, task = perturbed_samples(d, samples=12, seed=7, perturbation=Perturbation())[k]
        ev = evaluate(sample, task=task)
        want = all(g.feasible for g in ev.grasps.values()) and all(
            v <= 0 for n, v in ev.constraints.items() if n != "bounds"
        )
        assert bool(a.feasible[k]) == want, (k, ev.reason)


def test_cli_robustness_json_and_bad_input(tmp_path):
    r = subprocess.run(
        CLI + ["robustness", "--design-name", "paper-fixed-best", "--samples", "4", "--json"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["samples"] == 4 and set(s["grasps"]) == {"box", "cylinder"}
    png = tmp_path / "rob.png"
    r = subprocess.run(
        CLI + ["robustness", "--design-name", "paper-fixed-best", "--samples", "3", "-o", str(png)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and png.read_bytes()[:4] == b"\x89PNG", r.stderr
    for args, msg in (
        (["--samples", "0"], "--samples = 0 is not allowed"),
        (["--stiffness-rel", "1.5"], "--stiffness-rel = 1.5 is not allowed; it must be in [0, 0.9]"),
        (["--size-mm", "-1"], "--size-mm = -1 is not allowed"),
    ):
        r = subprocess.run(
            CLI + ["robustness", "--design-name", "paper-fixed-best", *args], capture_output=True, text=True
        )
        assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
