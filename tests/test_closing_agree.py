"""Closing-speed robustness as a constraint (issue 33, part 4): ``[physics] closing_agree = true``
makes a grasp held by the run's close infeasible where the other closing speed does not hold it or
gives an F_A more than 2 % away. The answers compared are computed here apart, by running each
close on its own."""

from __future__ import annotations

import dataclasses
import re

import pytest

import gripperopt
from gripperopt import ConfigError, make_config

AGREE_MAX = 0.02  # relative F_A difference allowed between the two closes


def _alone(d, obj, closing):
    return gripperopt.grasp(d, obj, numerics=gripperopt.default_config(closing=closing), defer_unique=True)


def test_a_cylinder_that_depends_on_the_closing_speed_is_refused_and_says_both_answers():
    """Shipped feasible design 2: its cylinder is held by both closes, ~10.5 N fast and ~15.4 N slow
    (the fingertips meet the cylinder's flanks first in a slow close); its box agrees."""
    d = gripperopt.feasible_designs()[2]
    fast, slow = _alone(d, "cylinder", "fast"), _alone(d, "cylinder", "slow")
    assert fast.feasible and slow.feasible, (fast.reason, slow.reason)
    rel = abs(slow.F_A - fast.F_A) / fast.F_A
    assert rel > AGREE_MAX, f"expected the closes > 2 % apart, got {fast.F_A:.4g} N and {slow.F_A:.4g} N"
    num = gripperopt.default_config(closing_agree=True)
    ev = gripperopt.evaluate(d, numerics=num)
    cyl = ev.grasps["cylinder"]
    assert not cyl.feasible and not ev.feasible
    assert cyl.reason.startswith("more than one answer at the two closing speeds"), cyl.reason
    numbers = [float(x) for x in re.findall(r"F_A = ([0-9.]+) N fast, ([0-9.]+) N slow", cyl.reason)[0]]
    assert numbers == pytest.approx([fast.F_A, slow.F_A], rel=1e-3), cyl.reason
    assert cyl.violation == pytest.approx(num.force_tol), "a refused answer is as far as the tolerance"
    plain = gripperopt.evaluate(d)
    assert plain.grasps["cylinder"].feasible and plain.grasps["cylinder"].F_A == fast.F_A
    box = ev.grasps["box"]
    assert box.feasible and box.F_A == plain.grasps["box"].F_A, "the box agrees: its answer is the fast one"
    assert box.steps > plain.grasps["box"].steps, "the other close's steps are counted"


def test_the_check_put_off_gives_the_same_result_bit_for_bit():
    num = gripperopt.default_config(closing_agree=True)
    d = gripperopt.feasible_designs()[2]
    now = gripperopt.evaluate(d, numerics=num)
    later = gripperopt.finish_checks(gripperopt.evaluate(d, numerics=num, defer_unique=True), numerics=num)
    for k in now.grasps:
        assert gripperopt.grasp_to_dict(now.grasps[k]) == gripperopt.grasp_to_dict(later.grasps[k]), k
    assert now.constraints == later.constraints


def test_a_slow_run_is_checked_against_the_fast_close():
    """With closing = "slow" the other close is the fast one: the same refusal, the slow answer kept."""
    d = gripperopt.feasible_designs()[2]
    num = gripperopt.default_config(closing="slow", closing_agree=True)
    got = gripperopt.grasp(d, "cylinder", numerics=dataclasses.replace(num, check_unique=False))
    assert not got.feasible and "N slow, " in got.reason and got.reason.endswith("N fast"), got.reason


def test_a_run_file_sets_it_and_bad_values_are_one_line():
    cfg = make_config(mode="fixed", pop_size=8, n_gen=1, physics={"closing_agree": True})
    assert cfg.physics["closing_agree"] is True and cfg.numerics.closing_agree is True
    assert make_config(mode="fixed", pop_size=8, n_gen=1).numerics.closing_agree is False
    with pytest.raises(ConfigError) as e:
        make_config(mode="fixed", pop_size=8, n_gen=1, physics={"closing_agree": 1})
    assert str(e.value) == "closing_agree = 1 is not allowed; it must be true or false"
    with pytest.raises(ConfigError) as e:
        make_config(mode="fixed", pop_size=8, n_gen=1, physics={"closing_agree": True, "contact_friction": 0.5})
    assert "closing_agree = true needs frictionless contacts (contact_friction = 0, not 0.5)" in str(e.value)
    assert "\n" not in str(e.value)


def test_closing_check_closes_at_the_other_speed_and_not_with_contact_friction():
    """evaluate.closing_check for a slow run: its stored answers against a fast evaluate made here
    apart (paper-fixed-best: the same at both speeds); with contact friction there is one close: {}."""
    d = gripperopt.preset("paper-fixed-best")
    slow_num = gripperopt.default_config(closing="slow")
    slow = gripperopt.evaluate(d, numerics=slow_num).grasps
    fast = gripperopt.evaluate(d).grasps
    held = {o: {"F_A": g.F_A, "feasible": g.feasible} for o, g in slow.items()}
    got = gripperopt.closing_check(d, held, numerics=slow_num)
    assert sorted(got) == ["box", "cylinder"]
    for o, a in got.items():
        assert a["closing"] == "slow" and a["slow_F_A"] == slow[o].F_A and a["fast_F_A"] == fast[o].F_A, (o, a)
        rel = abs(slow[o].F_A - fast[o].F_A) / fast[o].F_A
        assert a["agree"] is (rel <= 0.02) and a["rel"] == pytest.approx(rel), (o, a, rel)
    assert gripperopt.closing_check(d, held, numerics=gripperopt.default_config(contact_friction=0.5)) == {}
