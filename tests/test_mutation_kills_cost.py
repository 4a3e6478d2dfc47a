"""The cost's edges that mutation testing found untested (tools/results/mutation.md).

The energy constraint is E_total(t) >= 0 all along: a path that touches zero is feasible and
one that dips below by any amount is not. The time objective ranks a path that runs out of
energy by its time alone, as it ranks every other arrived path.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_planner import batch_of

from suav_sitl import rifds
from suav_sitl.cost import Constraints, constraint_penalty, path_cost


def test_the_energy_constraint_holds_at_zero_and_fails_just_below():
    lowest = [0.0, -1e-9, 0.5, -0.5]
    batch = batch_of([rifds.ARRIVED] * 4, [500] * 4, [100.0] * 4, lowest)
    cost = path_cost(batch, weight_energy=0.5, weight_time=2.0)
    assert list(cost.energy_depleted) == [False, True, False, True]
    assert list(cost.feasible) == [True, False, True, False]
    assert list(np.isinf(cost.J)) == [False, True, False, True]


def test_the_time_objective_ranks_a_depleted_path_by_its_time():
    batch = batch_of([rifds.ARRIVED, rifds.ARRIVED], [400, 500], [-50.0, 100.0], [-80.0, 5.0])
    cost = path_cost(batch, weight_energy=0.0, weight_time=2.0)
    assert cost.penalty.tolist() == pytest.approx([2.0 * 40.0, 2.0 * 50.0])
    assert cost.penalty[0] < cost.penalty[1]  # the shorter flight wins, energy or not
    assert list(cost.feasible) == [False, True]  # though it is still reported


def test_a_cost_cannot_be_changed_once_computed():
    cost = path_cost(batch_of([rifds.ARRIVED], [500], [100.0], [5.0]), 0.5, 2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cost.J = np.zeros(1)


# The constraint-based plans (Constraints, constraint_penalty, the graded penalties).


def test_a_minimum_energy_is_met_at_its_bound_and_missed_just_below():
    # 50 s flights arriving with 100 J (at the bound), 0.5 J short, and 50 J to spare
    batch = batch_of([rifds.ARRIVED] * 3, [500] * 3, [100.0, 99.5, 150.0], [5.0] * 3)
    cost = path_cost(batch, 0.0, 1.0, Constraints(min_final_energy=100.0))
    assert cost.violation.tolist() == [0.0, 0.5, 0.0]  # no credit for energy to spare
    assert list(cost.feasible) == [True, False, True]
    assert [cost.reason(i) for i in range(3)] == ["", "the constraint is not met", ""]
    assert cost.J[0] == 50.0 and math.isinf(cost.J[1]) and cost.J[2] == 50.0
    # 5e5 + (1e6 - 5e5) * 0.5 / (1 + 0.5) = 5e5 + 5e5 / 3 = 666666.67
    assert cost.penalty[1] == pytest.approx(5e5 + 5e5 / 3, rel=0, abs=1e-6)
    assert cost.penalty[0] == cost.penalty[2] == 50.0  # met: ranks by time alone


def test_a_maximum_time_is_met_at_its_bound_and_missed_just_past_it():
    # dt = 0.5 s: 120, 121 and 80 steps are 60, 60.5 and 40 s exactly
    batch = batch_of([rifds.ARRIVED] * 3, [120, 121, 80], [100.0, 120.0, 90.0], [5.0] * 3, dt=0.5)
    cost = path_cost(batch, 1.0, 0.0, Constraints(max_time=60.0))
    assert cost.violation.tolist() == [0.0, 0.5, 0.0]  # no credit for time to spare
    assert list(cost.feasible) == [True, False, True]
    assert [cost.reason(i) for i in range(3)] == ["", "the constraint is not met", ""]
    # met: J = -E_final; missed by 0.5 s: 5e5 + 5e5 * 0.5 / 1.5, as for joules short
    assert cost.penalty.tolist() == pytest.approx([-100.0, 5e5 + 5e5 / 3, -90.0], rel=0, abs=1e-6)


def test_the_graded_penalty_is_halfway_between_its_floors_at_a_miss_of_one():
    # 5e5 + 5e5 * m / (1 + m): 5e5 at m = 0, 7.5e5 at m = 1, 5e5 + 5e5 * 19/20 = 9.75e5 at m = 19
    graded = constraint_penalty(np.array([0.0, 1.0, 19.0]))
    assert graded.tolist() == pytest.approx([5e5, 7.5e5, 9.75e5], rel=0, abs=1e-6)


def test_a_path_ranked_collided_or_depleted_is_not_also_counted_as_a_miss():
    # all three arrive (or end) 80 J short of the 100 J asked; only the third one arrives
    batch = batch_of(
        [rifds.COLLIDED, rifds.STEP_CAP, rifds.ARRIVED], [300] * 3, [20.0] * 3, [5.0, 5.0, -4.0],
        distance=30.0,
    )  # fmt: skip
    cost = path_cost(batch, 0.0, 1.0, Constraints(min_final_energy=100.0))
    assert cost.violation.tolist() == [0.0, 0.0, 0.0]
    # collided and step-cap: 1e7 + 30 m from the goal; depleted: 1e6 - (-4 J)
    assert cost.penalty.tolist() == [1e7 + 30.0, 1e7 + 30.0, 1e6 + 4.0]
    assert cost.reason(0) == "the path enters a building"
    assert cost.reason(1) == "the path does not reach the goal within the step cap"
    assert cost.reason(2) == "the stored energy drops below zero"


@pytest.mark.parametrize("limit", [1e-9, 0.5, 1.0])
def test_any_positive_maximum_time_is_accepted(limit):
    assert Constraints(max_time=limit).max_time == limit


@pytest.mark.parametrize("limit", [0.0, -0.5, -1.0, float("nan")])
def test_a_maximum_time_that_is_not_positive_is_refused(limit):
    with pytest.raises(ValueError, match="the maximum time must be positive"):
        Constraints(max_time=limit)


def test_constraints_cannot_be_changed_once_made():
    constraints = Constraints(max_time=60.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        constraints.max_time = 1.0
