"""PSO's edges that mutation testing found untested (tools/results/mutation.md): the inertia
weight falls linearly from w_start at the first update to w_end at the last, for any number
of updates, one included; and a particle's own best moves only to a strictly better point
(Kennedy & Eberhart's "better than pbest"), so a point that only ties it leaves it where it
was."""

from __future__ import annotations

import numpy as np
import pytest

from suav_sitl.optim import minimize
from suav_sitl.optim.pso import inertia

BOX = [(-10.0, 10.0)] * 3


@pytest.mark.parametrize("max_iter", [2, 3, 7, 100])
def test_the_inertia_falls_linearly_from_its_start_to_its_end(max_iter):
    w = [inertia(t, max_iter, 0.9, 0.4) for t in range(max_iter)]
    assert w[0] == pytest.approx(0.9, abs=1e-15)
    assert w[-1] == pytest.approx(0.4, abs=1e-15)
    assert np.allclose(np.diff(w), -0.5 / (max_iter - 1), rtol=0.0, atol=1e-15)


def test_a_single_update_uses_the_starting_inertia():
    assert inertia(0, 1, 0.9, 0.4) == 0.9


class Recorder:
    """An objective that records every population it is given and returns ``first`` for the
    initial one and ``later`` for every one after it."""

    def __init__(self, first: float, later: float):
        self.first, self.later = first, later
        self.populations: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.populations.append(X.copy())
        value = self.first if len(self.populations) == 1 else self.later
        return np.full(len(X), value)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_point_that_only_ties_a_particles_best_does_not_replace_it(seed):
    """On a flat objective every later point only ties the particles' starts; the swarm must
    then fly exactly as it does when every later point is worse, with its own bests held at
    the starts (the generator's draws do not depend on the fitness)."""
    flat, worse = Recorder(0.0, 0.0), Recorder(0.0, 1.0)
    for objective in (flat, worse):
        minimize(objective, BOX, method="pso", pop_size=6, max_iter=5, seed=seed)
    assert len(flat.populations) == len(worse.populations) == 6
    for a, b in zip(flat.populations, worse.populations, strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(flat.populations[-1], flat.populations[0])  # the swarm moved
