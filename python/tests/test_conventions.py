"""Issue 25: what a numpy / scikit-learn / gymnasium user expects. Shapes and errors (item 2),
DMPs fitted from positions (3), the board as a resource (5), Python conventions (6)."""

from __future__ import annotations

import copy
import json
import pickle
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict

import numpy as np
import pytest

import metaprim
from metaprim import errors
from metaprim.tasks import Cannon, Darts, GymEnv


# -- item 2: shapes and errors ------------------------------------------------------------


def test_an_empty_batch_keeps_its_trailing_dimension() -> None:
    c = metaprim.Crkr(8, 2, 3, 0.5, 0.5)
    mean, var = c.predict(np.zeros((0, 2)))
    assert isinstance(mean, np.ndarray) and isinstance(var, np.ndarray)
    assert mean.shape == (0, 3) and var.shape == (0,)
    states, metas, costs = c.samples()
    assert states.shape == (0, 2) and metas.shape == (0, 3) and costs.shape == (0,)


NEGATIVE: Dict[str, Callable[[], Any]] = {
    "capacity": lambda: metaprim.Crkr(-1, 2, 2, 0.5, 0.5),
    "state_dim": lambda: metaprim.Crkr(4, -2, 2, 0.5, 0.5),
    "seed": lambda: metaprim.Crkr(4, 2, 2, 0.5, 0.5, seed=-1),
    "max_age": lambda: metaprim.Crkr(4, 2, 2, 0.5, 0.5, max_age=-1),
    "huge seed": lambda: metaprim.Crkr(4, 2, 2, 0.5, 0.5, seed=2**64),
    "task seed": lambda: Cannon().reset(-1),
    "task constructor seed": lambda: Cannon(seed=-5),
    "steps": lambda: metaprim.Dmp(*demo()).rollout(0.01, steps=-1),
    "bases": lambda: metaprim.Dmp(*demo(), bases=-3),
    "board capacity": lambda: metaprim.Board("loopback", capacity=-1),
    "board seed": lambda: metaprim.Board("loopback", seed=-1),
    "server seed": lambda: metaprim.BoardServer(seed=-1),
    "derive_seed": lambda: metaprim.derive_seed(-1, 1, 0),
}


@pytest.mark.parametrize("what", sorted(NEGATIVE))
def test_a_negative_or_huge_integer_is_a_config_error_naming_it(what: str) -> None:
    with pytest.raises(errors.ConfigError) as e:
        NEGATIVE[what]()
    assert what.split()[-1] in str(e.value) or "seed" in str(e.value)


def test_remove_of_a_negative_index_is_a_sample_index_error() -> None:
    c = metaprim.Crkr(4, 1, 1, 0.5, 0.5)
    c.insert([0.0], [0.0], 1.0)
    with pytest.raises(errors.SampleIndexError, match="-1"):
        c.remove(-1)
    assert len(c) == 1


@pytest.mark.parametrize("bad", [None, [1.0 + 2.0j, 0.0], np.array([1.0, 2.0], dtype=complex), ["a", "b"], 3j])
def test_none_complex_and_strings_are_type_errors(bad: Any) -> None:
    c = metaprim.Crkr(4, 2, 2, 0.5, 0.5)
    with pytest.raises(TypeError):
        c.predict(bad)
    with pytest.raises(TypeError):
        c.insert([0.0, 0.0], bad, 1.0)
    task = Cannon()
    with pytest.raises(TypeError):
        task.step(bad, state=[2.0, 0.5])


def test_restore_names_what_differs() -> None:
    a = metaprim.Crkr(10, 2, 2, [0.5, 0.5], 0.5)
    b = metaprim.Crkr(10, 2, 2, [0.5, 0.7], 0.5)
    with pytest.raises(errors.ConfigError) as e:
        b.restore(a.snapshot())
    message = str(e.value)
    assert "bandwidths" in message and "capacity" not in message, message


def test_a_rollout_shorter_than_one_step_is_refused() -> None:
    d = metaprim.Dmp(*demo())
    with pytest.raises(errors.ConfigError, match="less than one step"):
        d.rollout(10.0)
    with pytest.raises(errors.ConfigError):
        d.rollout(0.01, steps=0)


def test_step_clamps_to_the_limits_and_says_so() -> None:
    task = Cannon()
    lim = task.meta_limits
    too_fast = lim[:, 1] * 10.0
    cost, info = task.step(too_fast, state=[2.0, 0.5])
    assert info["meta_clamped"] is True and np.array_equal(info["meta_used"], lim[:, 1])
    same_cost, _ = task.step(lim[:, 1], state=[2.0, 0.5])
    assert cost == same_cost  # what ran is the clamped command
    _, inside = task.step(lim.mean(axis=1), state=[2.0, 0.5])
    assert inside["meta_clamped"] is False


# -- item 3: DMPs from positions ---------------------------------------------------------


def demo(n: int = 501, dof: int = 2) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, n)
    s = t[:, None]
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    q = mj * np.array([0.5 + 0.1 * d for d in range(dof)]) + 0.1 * np.sin(np.pi * s)
    return t, q


def test_a_dmp_fits_from_positions_alone_by_finite_differences() -> None:
    t, q = demo()
    d = metaprim.Dmp(t, q)
    qd = np.gradient(q, t, axis=0)
    given = metaprim.Dmp(t, q, qd, np.gradient(qd, t, axis=0))
    assert np.allclose(d.weights, given.weights, rtol=1e-9, atol=1e-9)  # numpy's differences
    _, qq, _, _ = d.rollout(0.002)
    assert np.max(np.abs(qq - q)) < 0.01


def test_a_movement_that_ends_where_it_starts_needs_and_takes_an_amplitude() -> None:
    t = np.linspace(0.0, 1.0, 401)
    q = np.sin(2 * np.pi * t)[:, None] * 0.3  # back where it started
    with pytest.raises(errors.FitError, match="amplitude="):
        metaprim.Dmp(t, q)
    d = metaprim.Dmp(t, q, amplitude=[0.3])
    assert d.meta["amplitude"] is not None and d.meta["amplitude"][0] == 0.3
    _, qq, _, _ = d.rollout(0.0025)
    assert np.max(np.abs(qq[:, 0] - q[:, 0])) < 0.02
    _, big, _, _ = d.rollout(0.0025, amplitude=[0.6])
    assert np.max(big) > 1.8 * np.max(qq)  # the amplitude scales the shape


@pytest.mark.parametrize("bases", [2, 7, 33, 64])
def test_any_number_of_bases_within_the_bound(bases: int) -> None:
    t, q = demo(n=1001)
    d = metaprim.Dmp(t, q, bases=bases)
    assert d.weights.shape == (bases, 2)
    _, qq, _, _ = d.rollout(0.001)
    # More bases, a closer reproduction (measured: 0.073 m at 2, 0.018 at 7, 0.0010 at 33,
    # 0.00029 at 64).
    assert np.max(np.abs(qq - q)) < {2: 0.1, 7: 0.03, 33: 0.002, 64: 0.0005}[bases]


@pytest.mark.parametrize("bases", [0, 1, 65])
def test_bases_outside_the_bound_are_refused(bases: int) -> None:
    with pytest.raises(errors.ConfigError, match="bases"):
        metaprim.Dmp(*demo(), bases=bases)


def test_a_dmp_pickles_and_deep_copies_to_the_same_bits() -> None:
    t, q = demo()
    d = metaprim.Dmp(t, q, bases=12, goal_velocity=True, amplitude=[0.4, 0.5])
    for other in (pickle.loads(pickle.dumps(d)), copy.deepcopy(d), copy.copy(d)):
        assert repr(other) == repr(d) and np.array_equal(other.weights, d.weights)
        a, b = other.rollout(0.01, goal=[1.0, 1.0]), d.rollout(0.01, goal=[1.0, 1.0])
        assert all(np.array_equal(x, y) for x, y in zip(a, b))


# -- item 5: the board as a resource ---------------------------------------------------------


def configured(board: metaprim.Board) -> metaprim.Board:
    board.configure(32, 2, 2, [0.5, 0.5], 0.5, prior=[1.0, 2.0], seed=9)
    board.load_limits([-100.0, -100.0], [100.0, 100.0])
    return board


def test_a_board_is_a_context_manager_and_closes() -> None:
    with metaprim.Board("loopback") as board:
        configured(board)
        board.insert([0.1, 0.2], [1.0, 2.0], 0.5)
        assert not board.closed
    assert board.closed
    with pytest.raises(errors.LinkError, match="closed"):
        board.predict([0.0, 0.0])
    board.close()  # twice is harmless


def test_board_predict_takes_a_batch_like_crkr() -> None:
    with metaprim.Board("loopback") as board:
        configured(board)
        for i in range(5):
            board.insert([i / 5, 0.0], [1.0 + i, 2.0], 0.5)
        states = np.array([[0.1, 0.0], [0.5, 0.1], [0.9, -0.2]])
        means, variances = board.predict(states)
        assert isinstance(variances, np.ndarray)
        assert means.shape == (3, 2) and variances.shape == (3,)
        for s, m, v in zip(states, means, variances):
            m1, v1 = board.predict(s)
            assert np.array_equal(m1, m) and v1 == v
        empty, none = board.predict(np.zeros((0, 2)))
        assert np.shape(empty) == (0, 2) and np.shape(none) == (0,)


def test_the_server_drops_an_idle_session_and_serves_the_next() -> None:
    server = metaprim.BoardServer(idle_ms=200)
    served: Dict[str, Any] = {}
    t = threading.Thread(target=lambda: served.update(bytes=server.serve(connections=2)))
    t.start()
    try:
        forgotten = metaprim.Board("tcp:" + server.address)  # never used again, never closed
        time.sleep(0.6)  # more than idle_ms: the server drops it
        with metaprim.Board("tcp:" + server.address) as board:
            configured(board)
            board.insert([0.0, 0.0], [1.0, 2.0], 0.5)
            assert len(board) == 1
        del forgotten
    finally:
        t.join(10)
        server.stop()
    assert not t.is_alive() and served["bytes"] > 0


def test_a_busy_server_refuses_a_second_client() -> None:
    server = metaprim.BoardServer()
    t = threading.Thread(target=server.serve, kwargs=dict(connections=1))
    t.start()
    try:
        with metaprim.Board("tcp:" + server.address) as first:
            with pytest.raises(errors.LinkError, match="busy"):
                metaprim.Board("tcp:" + server.address, timeout_ms=200)
            configured(first)
    finally:
        t.join(10)
        server.stop()


def test_a_server_with_a_token_refuses_a_client_without_it() -> None:
    server = metaprim.BoardServer(token="s3cret")
    t = threading.Thread(target=server.serve, kwargs=dict(connections=2))
    t.start()
    try:
        with pytest.raises(errors.MetaprimError):
            metaprim.Board("tcp:" + server.address, token="wrong", timeout_ms=200)
        with metaprim.Board("tcp:" + server.address, token="s3cret") as board:
            configured(board)
    finally:
        t.join(10)
        server.stop()
    with pytest.raises(errors.ConfigError):
        metaprim.BoardServer("0.0.0.0:0")  # not loopback: needs a token


# -- item 6: conventions -----------------------------------------------------------------


def test_study_takes_python_names_returns_the_summary_and_prints_nothing(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    out = metaprim.study("cannon", tmp_path / "c", runs=1, shots=100, seed=3, lam=0.7,
                         bandwidths=[0.5, 1.2])
    printed = capfd.readouterr()
    assert printed.out == "" and printed.err == "" and "wall" in out["log"]
    summary = out["summary"]
    assert isinstance(summary, dict) and summary["complete"] is True
    assert json.dumps(summary).count("0.7") >= 1  # the lambda it ran with
    with pytest.raises(errors.MetaprimError, match="force"):
        metaprim.study("cannon", tmp_path / "c", runs=1, shots=100, seed=3)
    again = metaprim.study("cannon", tmp_path / "c", runs=1, shots=100, seed=3, lam=0.7,
                           bandwidths=[0.5, 1.2], force=True)
    assert again["curve"] == out["curve"]


def test_reset_takes_none_like_gymnasium_and_returns_the_task() -> None:
    a = Cannon().reset(seed=4)
    assert isinstance(a, Cannon)
    first = [a.sample_state() for _ in range(3)]
    a.reset()  # None: the stream goes on
    assert a.state is None
    more = a.sample_state()
    b = Cannon().reset(seed=4)
    stream = [b.sample_state() for _ in range(4)]
    assert all(np.array_equal(x, y) for x, y in zip(first + [more], stream))
    assert np.array_equal(a.reset(seed=4).sample_state(), first[0])


def test_gym_env_is_an_instance_of_its_class() -> None:
    gymnasium = pytest.importorskip("gymnasium")
    env = GymEnv(Darts())
    assert isinstance(env, GymEnv) and isinstance(env, gymnasium.Env)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    _, reward, terminated, _, info = env.step(env.action_space.high + 1.0)
    assert terminated and reward < 0 and info["meta_clamped"] is True


def test_get_params_rebuilds_the_same_learner() -> None:
    c = metaprim.Crkr(16, 2, 2, [0.4, 0.6], 0.25, eviction="cell:0.5", prior=[1.0, 2.0], seed=7,
                      variance="box", exploration_scale=[1.0, 3.0], max_age=50)
    params = c.get_params()
    assert params == {
        "capacity": 16, "state_dim": 2, "meta_dim": 2, "bandwidths": [0.4, 0.6], "lam": 0.25,
        "eviction": "cell:0.5", "prior": [1.0, 2.0], "seed": 7, "variance": "box",
        "exploration_scale": [1.0, 3.0], "max_age": 50,
    }
    d = metaprim.Crkr(**params)
    assert np.array_equal(c.sample([0.1, 0.2]), d.sample([0.1, 0.2]))
    assert metaprim.Crkr.from_snapshot(c.snapshot()).get_params() == params


def test_the_wheel_metadata_carries_the_readme() -> None:
    from importlib import metadata

    meta = metadata.metadata("metaprim")
    assert meta["Description-Content-Type"].startswith("text/markdown")
    assert "Cost-regularized Kernel Regression" in str(meta)  # python/README.md, the body
