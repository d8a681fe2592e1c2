"""metaprim.Dmp: imitation, new meta-parameters, both integrators, bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import math

import numpy as np
import pytest

import metaprim
from metaprim import errors


def demo(n: int = 1001, T: Any = 1.0, dof: Any = 3) -> Any:
    t = np.linspace(0.0, T, n)
    s = t / T
    delta = np.array([0.5 + 0.1 * d for d in range(dof)])
    bump = np.array([0.2 - 0.05 * d for d in range(dof)])
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    mjd = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    mjdd = (60 * s - 180 * s**2 + 120 * s**3) / T**2
    b = 64 * (s**3 - 3 * s**4 + 3 * s**5 - s**6)
    bd = 64 * (3 * s**2 - 12 * s**3 + 15 * s**4 - 6 * s**5) / T
    bdd = 64 * (6 * s - 36 * s**2 + 60 * s**3 - 30 * s**4) / T**2
    q = np.outer(mj, delta) + np.outer(b, bump)
    qd = np.outer(mjd, delta) + np.outer(bd, bump)
    qdd = np.outer(mjdd, delta) + np.outer(bdd, bump)
    return t, q, qd, qdd


def test_fit_reproduces_the_demonstration_and_reaches_a_new_goal() -> None:
    t, q, qd, qdd = demo()
    d = metaprim.Dmp(t, q, qd, qdd, bases=25)
    assert d.dof == 3 and d.weights.shape == (25, 3)
    assert np.allclose(d.meta["goal"], q[-1]) and d.meta["duration"] == pytest.approx(1.0)
    tt, qq, vv, aa = d.rollout(0.001)
    assert tt.shape == (1001,) and qq.shape == vv.shape == aa.shape == (1001, 3)
    assert np.max(np.abs(qq - q)) < 0.01
    goal = q[-1] + 0.3
    _, q2, _, _ = d.rollout(0.001, goal=goal, duration=1.5, steps=2000)
    assert np.max(np.abs(q2[-1] - goal)) < 5e-3  # settled on the new goal
    _, qe, _, _ = d.rollout(0.001, integrator="euler")
    assert np.max(np.abs(qe - qq)) < 0.01 and not np.array_equal(qe, qq)


def test_one_dof_and_the_goal_velocity_variant() -> None:
    t, q, qd, qdd = demo(dof=1)
    d = metaprim.Dmp(t, q[:, 0], qd[:, 0], qdd[:, 0], bases=10, goal_velocity=True)
    _, qq, vv, _ = d.rollout(0.001, goal_velocity=[0.5])
    assert qq.shape == (1001, 1)
    assert abs(vv[-1, 0] - 0.5) < 0.05


def test_bad_input_raises() -> None:
    t, q, qd, qdd = demo(n=201)
    with pytest.raises(errors.ShapeError):
        metaprim.Dmp(t, q[:-1], qd, qdd)
    with pytest.raises(errors.ShapeError):
        metaprim.Dmp(t, q, qd[:, :2], qdd)
    with pytest.raises(errors.ConfigError):
        metaprim.Dmp(t, q, qd, qdd, bases=1)
    with pytest.raises(errors.ConfigError):
        metaprim.Dmp(t, np.zeros((201, 8)), np.zeros((201, 8)), np.zeros((201, 8)))
    bad = q.copy()
    bad[5, 1] = math.nan
    with pytest.raises(errors.NotFiniteError):
        metaprim.Dmp(t, bad, qd, qdd)
    with pytest.raises(errors.FitError):
        metaprim.Dmp(t[::-1], q, qd, qdd)
    with pytest.raises(errors.FitError):
        metaprim.Dmp(t[:1], q[:1], qd[:1], qdd[:1])
    d = metaprim.Dmp(t, q, qd, qdd)
    with pytest.raises(errors.ConfigError):
        d.rollout(0.0)
    with pytest.raises(errors.ConfigError):
        d.rollout(0.001, integrator="leapfrog")
    with pytest.raises(errors.ShapeError):
        d.rollout(0.001, goal=[1.0])
    with pytest.raises(errors.NotFiniteError):
        d.rollout(0.001, goal=[1.0, math.nan, 0.0])
    with pytest.raises(errors.ConfigError):
        d.rollout(0.001, duration=-1.0)
    with pytest.raises(errors.ConfigError):
        d.rollout(1e-9, duration=1e3)
    with pytest.raises(errors.ConfigError):
        d.rollout(0.001, goal_velocity=[1.0, 0.0, 0.0])
