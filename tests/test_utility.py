"""Eq. (5), the one utility of plans and policies, and each of its edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gatherzoo.mission import reward
from gatherzoo.planner import configurations
from gatherzoo.scenario.utility import eq5_utilities


def test_every_layer_uses_the_same_function() -> None:
    assert reward.eq5_utilities is eq5_utilities
    assert configurations.eq5_utilities is eq5_utilities


def test_normal_rows_follow_the_formula() -> None:
    t = [40.0, 20.0, 30.0]
    m = [50.0, 100.0, 25.0]
    u = eq5_utilities(t, m, 0.25, 0.75)
    expected = [0.25 * (1 - ti / 40.0) + 0.75 * mi / 100.0 for ti, mi in zip(t, m)]
    assert np.allclose(u, expected)
    assert int(np.argmax(u)) == 1


def test_empty_input_gives_an_empty_array() -> None:
    u = eq5_utilities([], [], 0.5, 0.5)
    assert u.shape == (0,) and u.dtype == np.float64


@pytest.mark.parametrize("missing", [None, math.nan, math.inf])
def test_none_nan_and_inf_rows_are_infeasible_and_left_out_of_the_maxima(missing) -> None:
    u = eq5_utilities([10.0, missing, 5.0], [4.0, 1000.0, 8.0], 0.5, 0.5)
    assert math.isnan(u[1])
    # the maxima are 10 s and 8 packages: the infeasible row's 1000 packages count for nothing
    assert u[0] == pytest.approx(0.5 * 0.0 + 0.5 * 0.5)
    assert u[2] == pytest.approx(0.5 * 0.5 + 0.5 * 1.0)
    u = eq5_utilities([10.0, 5.0], [missing, 8.0], 0.5, 0.5)
    assert math.isnan(u[0]) and u[1] == pytest.approx(0.5)


def test_only_infeasible_rows_give_only_nan() -> None:
    u = eq5_utilities([None, math.nan], [1.0, 2.0], 0.5, 0.5)
    assert u.shape == (2,) and np.isnan(u).all()


def test_a_zero_maximum_makes_its_term_zero_for_every_row() -> None:
    # nobody delivered: the deliveries term is 0, the refresh term still ranks
    u = eq5_utilities([10.0, 20.0], [0.0, 0.0], 0.5, 0.5)
    assert u.tolist() == pytest.approx([0.25, 0.0])
    # nothing waited: the refresh term is 0 for everyone, as for equal positive times
    u = eq5_utilities([0.0, 0.0], [3.0, 6.0], 0.5, 0.5)
    assert u.tolist() == pytest.approx([0.25, 0.5])
    assert eq5_utilities([7.0, 7.0], [3.0, 6.0], 0.5, 0.5).tolist() == pytest.approx(u.tolist())


def test_a_single_row_is_its_own_maximum() -> None:
    assert eq5_utilities([12.0], [30.0], 0.4, 0.6).tolist() == pytest.approx([0.6])
    assert eq5_utilities([12.0], [0.0], 0.4, 0.6).tolist() == [0.0]


def test_numpy_arrays_are_accepted_and_not_modified() -> None:
    t = np.array([1.0, np.nan, 2.0])
    m = np.array([1.0, 1.0, 2.0])
    u = eq5_utilities(t, m, 0.5, 0.5)
    assert math.isnan(u[1]) and math.isnan(t[1]) and u[2] == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("t", "m", "alpha", "match"),
    [
        ([1.0, 2.0], [1.0], 0.5, "t_refresh .2 entries. and deliveries .1."),
        ([1.0, -2.0], [1.0, 1.0], 0.5, r"t_refresh\[1\] = -2.0"),
        ([1.0], [-1.0], 0.5, r"deliveries\[0\] = -1.0"),
        ([[1.0]], [[1.0]], 0.5, "t_refresh must be one-dimensional"),
        ([1.0], [1.0], math.nan, "alpha = nan"),
    ],
)
def test_bad_input_names_the_argument(t, m, alpha, match) -> None:
    with pytest.raises(ValueError, match=match):
        eq5_utilities(t, m, alpha, 0.5)
