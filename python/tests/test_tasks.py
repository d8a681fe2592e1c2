"""metaprim.tasks: the paper's tasks as environments."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import math

import numpy as np
import pytest

import metaprim
from metaprim import errors
from metaprim.tasks import Cannon, Darts, TableTennis, ThrowGame


@pytest.mark.parametrize("make", [Cannon, lambda: Darts(robot="wam"), ThrowGame, TableTennis])
def test_every_task_steps_and_repeats_with_a_seed(make: Callable[[], Any]) -> None:
    def episodes(seed: int) -> Any:
        task = make()
        task.reset(seed)
        (s0, g0, c0) = task.demonstrations[0]
        assert s0.shape == (task.state_dim,) and g0.shape == (task.meta_dim,) and c0 > 0
        assert task.state_bounds.shape == (task.state_dim, 2)
        assert task.meta_limits.shape == (task.meta_dim, 2)
        out = []
        for _ in range(3):
            s = task.sample_state()
            assert np.array_equal(task.state, s)
            cost, info = task.step(g0)
            assert cost > 0 and math.isfinite(cost) and isinstance(info["accepted"], bool)
            out.append((s, cost))
        return out

    a, b = episodes(11), episodes(11)
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(a, b))
    c = episodes(12)
    assert not all(np.array_equal(x[0], y[0]) for x, y in zip(a, c))


def test_the_cannon_knows_its_optimum_and_its_demonstration_hits() -> None:
    task = Cannon()
    (s0, g0, c0), = task.demonstrations
    cost, info = task.step(g0, state=s0)
    assert cost == pytest.approx(c0, rel=1e-12) and info["accepted"] and abs(info["bx_m"] - s0[0]) < 1e-9
    optimum = task.optimum([2.0, 0.5])
    assert optimum is not None
    meta, best = optimum
    assert best <= task.step(g0, state=[2.0, 0.5])[0]
    assert Darts().optimum([0.0, 0.0]) is None


def test_crkr_learns_the_cannon_from_python() -> None:
    """A reduced study: after 600 shots the mean policy's cost on fixed states is far below
    the initial policy's (the paper's Fig. 4 in miniature)."""
    task = Cannon()
    task.reset(3)
    (s0, g0, c0), = task.demonstrations
    crkr = metaprim.Crkr(100, 2, 2, [0.5, 1.2], 0.5, eviction="cell:0.5", prior=g0, seed=4,
                         exploration_scale=3.0)
    crkr.insert(s0, g0, c0)
    states = np.array([[d, w] for d in (1.2, 1.8, 2.4, 2.9) for w in (0.1, 0.5, 0.9)])

    def test_cost() -> Any:
        return np.mean([task.step(crkr.predict(s)[0], state=s)[0] for s in states])

    before = test_cost()
    for _ in range(600):
        s = task.sample_state()
        g = crkr.sample(s)
        c, info = task.step(g)
        if info["accepted"]:
            crkr.insert(s, g, c)
        else:
            crkr.tick()
    assert test_cost() < 0.3 * before


def test_bad_input_raises() -> None:
    task = Cannon()
    with pytest.raises(errors.ConfigError):
        task.step([1.0, 10.0])  # no state sampled yet
    task.sample_state()
    with pytest.raises(errors.ShapeError):
        task.step([1.0, 10.0, 3.0])
    with pytest.raises(errors.ShapeError):
        task.step([1.0, 10.0], state=[1.0])
    with pytest.raises(errors.NotFiniteError):
        task.step([math.nan, 10.0])
    with pytest.raises(errors.NotFiniteError):
        task.step([1.0, 10.0], state=[math.inf, 0.0])
    with pytest.raises(errors.ConfigError):
        Darts(robot="ur5")


def test_darts_clamps_to_the_robots_limits() -> None:
    task = Darts(robot="wam")
    task.reset(1)
    task.sample_state()
    lim = task.meta_limits
    cost, info = task.step(lim[:, 1] + 10.0)
    assert np.all(np.array(info["meta"]) <= lim[:, 1])


def test_gym_adapter_if_gymnasium_is_installed() -> None:
    gymnasium = pytest.importorskip("gymnasium")
    env = metaprim.tasks.GymEnv(Cannon())
    obs, _ = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    obs2, reward, terminated, truncated, info = env.step(np.array([1.0, 10.0]))
    assert terminated and not truncated and reward < 0 and "accepted" in info
    assert isinstance(env, gymnasium.Env)
