"""The paper's best-design rule (Section III-A, ``best_row``) at its edges: the σ limit itself,
non-finite objectives, ties, nothing feasible; and the F_A sum it minimises.

Rows are (f1, f2, f3, f4) in N; the rule: among feasible rows with finite objectives and
f3 < 0.3 N and f4 < 0.3 N, the least f1 + f2 (ties: the first such row); with none, the
feasible row with the least f1 + f2, marked as not by the rule (``fallback``)."""

import math

import numpy as np
import pytest

from gripperopt import STD_LIMIT_N, best_row, record

NAN, INF = math.nan, math.inf


def rows(*r):
    return np.array(r, dtype=float)


def test_the_limit_is_strict_a_row_at_exactly_0_3_n_is_out():
    assert STD_LIMIT_N == 0.3
    F = rows(
        [1.0, 1.0, 0.3, 0.1],  # sum 2, f3 exactly at the limit: not below it
        [1.0, 1.0, 0.1, 0.3],  # sum 2, f4 exactly at the limit
        [4.0, 4.0, 0.299, 0.299],
    )  # sum 8, just below
    got = best_row(F, [True, True, True])
    assert got == (2, True), f"expected row 2 by the rule (rows 0, 1 sit at σ = 0.3 N, not < 0.3 N), got {got}"
    # with only the rows at the limit, none meets the rule: the marked fallback, the first least sum
    assert best_row(F[:2], [True, True]) == (0, False)
    assert best_row(F[:2], [True, True], fallback=False) is None


def test_the_limit_argument_is_the_threshold():
    F = rows([1.0, 1.0, 0.25, 0.1], [3.0, 3.0, 0.1, 0.1])
    assert best_row(F, [True, True]) == (0, True)
    assert best_row(F, [True, True], std_limit=0.25) == (1, True)


@pytest.mark.parametrize("bad", [NAN, INF, -INF])
@pytest.mark.parametrize("column", [0, 1, 2, 3])
def test_a_row_with_a_non_finite_objective_is_never_chosen(bad, column):
    F = rows([0.5, 0.5, 0.1, 0.1], [5.0, 5.0, 0.1, 0.1])
    F[0, column] = bad  # the otherwise best row (sum 1 N)
    got = best_row(F, [True, True])
    assert got == (1, True), f"f{column + 1} = {bad} in row 0: expected row 1, got {got}"
    # also not as the fallback: row 1 is the only usable one there too
    F[1, 2] = 0.5
    assert best_row(F, [True, True]) == (1, False)
    # and a row whose only problem is a non-finite objective leaves nothing to choose
    assert best_row(F[:1], [True]) is None


def test_minus_infinity_does_not_win_the_sum():
    F = rows([-INF, 1.0, 0.1, 0.1], [2.0, 2.0, 0.1, 0.1])
    assert best_row(F, [True, True]) == (1, True)


def test_a_tie_goes_to_the_first_row():
    F = rows([9.0, 9.0, 0.1, 0.1], [3.0, 4.0, 0.2, 0.1], [4.0, 3.0, 0.1, 0.2], [3.5, 3.5, 0.0, 0.0])
    assert best_row(F, [True] * 4) == (1, True), "rows 1-3 all have f1 + f2 = 7 N: the first one"
    F[:, 2] = 0.5  # no row meets the rule: the fallback breaks the tie alike
    assert best_row(F, [True] * 4) == (1, False)


def test_infeasible_rows_are_never_chosen_and_all_infeasible_is_none():
    F = rows([1.0, 1.0, 0.1, 0.1], [6.0, 6.0, 0.1, 0.1], [2.0, 2.0, 0.5, 0.5])
    assert best_row(F, [False, True, True]) == (1, True)
    assert best_row(F, [False, False, True]) == (2, False)  # fallback: the feasible one, marked
    assert best_row(F, [False, False, False]) is None
    assert best_row(F, [False, False, False], fallback=False) is None
    assert best_row(np.empty((0, 4)), np.empty(0, dtype=bool)) is None


def test_the_sum_is_f1_plus_f2():
    F = rows([3.0, 4.0, 0.1, 0.2], [10.0, -1.5, 0.0, 0.0])
    assert record.force_sum(F).tolist() == [7.0, 8.5]
    # a large f2 outweighs a small f1: the sum, not f1 alone, decides
    F = rows([1.0, 9.0, 0.1, 0.1], [2.0, 2.0, 0.1, 0.1])
    assert best_row(F, [True, True]) == (1, True)


def test_the_rules_words_name_the_limit_and_the_sum():
    from gripperopt import selection

    rule_text = selection.rule_text
    assert rule_text() == ("f3 < 0.3 N and f4 < 0.3 N", "f1 + f2"), rule_text()
    assert rule_text(std_limit=0.25)[0] == "f3 < 0.25 N and f4 < 0.25 N", rule_text(std_limit=0.25)
