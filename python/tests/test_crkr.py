"""metaprim.Crkr: the reference vectors (as core/tests/crkr_vectors.rs checks them), the
buffer and its policies, determinism, snapshots and pickling, and bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import math
import pickle

import numpy as np
import pytest

import metaprim
from metaprim import errors


def close_mean(got: Any, want: Any) -> Any:
    # The reference file's tolerance: |diff| <= 1e-9 (1 + |expected|).
    assert np.all(np.abs(got - want) <= 1e-9 * (1 + np.abs(want))), (got, want)


def close_var(got: Any, want: Any) -> Any:
    assert np.all(np.abs(got - want) <= 1e-9), (got, want)


@pytest.mark.parametrize("mode", ["text", "box"])
def test_reference_vectors_give_the_rust_tests_means_and_variances(crkr_vectors: Dict[str, Any], mode: str) -> None:
    cases = crkr_vectors["cases"]
    assert len(cases) >= 5
    for case in cases:
        n = case["n"]
        c = metaprim.Crkr(n, 2, 2, case["bandwidths"], case["lam"], variance=mode)
        for s, g, cost in zip(case["S"], case["Gamma"], case["costs"]):
            assert c.insert(s, g, cost) == "appended"
        assert len(c) == n
        mean, var = c.predict(np.array(case["queries"]))
        close_mean(mean, np.array(case["mean"]))
        close_var(var, np.array(case["variance_" + mode]))
        # One query at a time gives the same numbers as the batch.
        for q, m, v in zip(case["queries"], mean, var):
            m1, v1 = c.predict(q)
            assert np.array_equal(m1, m) and v1 == v


def test_reference_sequence_of_adds_and_removes(crkr_vectors: Dict[str, Any]) -> None:
    seq = crkr_vectors["sequence"]
    c = metaprim.Crkr(len(seq["ops"]), 2, 2, seq["bandwidths"], seq["lam"])
    queries = np.array(seq["queries"])
    checked = 0
    for op, after in zip(seq["ops"], seq["after_each_op"]):
        if op["op"] == "add":
            c.insert(op["s"], op["gamma"], op["cost"])
        else:
            c.remove(op["index"])
        mean, var = c.predict(queries)
        close_mean(mean, np.array(after["mean"]))
        close_var(var, np.array(after["variance_text"]))
        checked += 1
    assert checked == len(seq["ops"])


def test_defaults_are_the_cores() -> None:
    c = metaprim.Crkr(4, 1, 1, 0.5, 0.25)
    assert c.variance == "text" and c.eviction == "local:8" and c.prior is None
    # Without samples: mean 0 (no prior) and variance k(s,s) + lambda = 1 + lambda.
    m, v = c.predict([0.3])
    assert m[0] == 0.0 and v == pytest.approx(1.25, abs=0)
    b = metaprim.Crkr(4, 1, 1, 0.5, 0.25, variance="box", prior=[2.0])
    m, v = b.predict([0.3])
    assert m[0] == 2.0 and v == 1.0


def test_same_seed_same_samples_and_other_seed_other_samples() -> None:
    def run(seed: int) -> Any:
        c = metaprim.Crkr(16, 2, 2, [0.4, 0.4], 0.5, seed=seed, exploration_scale=[1.0, 2.0])
        rng = np.random.default_rng(0)
        out = []
        for _ in range(40):
            s = rng.uniform(-1, 1, 2)
            g = c.sample(s)
            c.insert(s, g, 0.1 + float(g @ g))
            out.append(g)
        return np.array(out)

    a, b = run(7), run(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, run(8))


def test_full_buffer_policies() -> None:
    rng = np.random.default_rng(1)
    c = metaprim.Crkr(5, 1, 1, 0.3, 0.5, eviction="local:2")
    outcomes = [c.insert([rng.uniform()], [rng.uniform()], rng.uniform(0.1, 2)) for _ in range(30)]
    assert len(c) == 5 and outcomes[:5] == ["appended"] * 5
    assert set(outcomes[5:]) <= {"replaced", "rejected"}
    assert c.evictions == outcomes.count("replaced") and c.rejections == outcomes.count("rejected")
    o = metaprim.Crkr(3, 1, 1, 0.3, 0.5, eviction="oldest")
    for i in range(5):
        o.insert([float(i)], [0.0], 1.0)
    assert list(o.samples()[0][:, 0]) == [2.0, 3.0, 4.0]


def test_forgetting_window_keeps_the_last_observations() -> None:
    c = metaprim.Crkr(50, 1, 1, 0.3, 0.5, max_age=10)
    for i in range(40):
        if i % 3 == 0:
            assert c.tick() >= 0
        else:
            c.insert([i / 40], [0.0], 1.0)
    assert c.clock == 40
    # Only samples stored within the last 11 observations remain.
    states = c.samples()[0][:, 0] * 40
    assert len(c) > 0 and states.min() >= 40 - 11


def test_snapshot_restores_bit_identical_predictions_and_random_stream() -> None:
    c = metaprim.Crkr(8, 2, 1, [0.5, 0.5], 0.5, eviction="cell:0.5", prior=[1.0], seed=3, max_age=30)
    rng = np.random.default_rng(2)
    for _ in range(20):
        s = rng.uniform(-1, 1, 2)
        c.insert(s, c.sample(s), rng.uniform(0.1, 1))
    blob = c.snapshot()
    d = metaprim.Crkr.from_snapshot(blob)
    e = pickle.loads(pickle.dumps(c))
    f = metaprim.Crkr(8, 2, 1, [0.5, 0.5], 0.5, eviction="cell:0.5", prior=[1.0], max_age=30)
    f.restore(blob)
    q = rng.uniform(-1, 1, (7, 2))
    for other in (d, e, f):
        assert len(other) == len(c) and other.clock == c.clock
        assert np.array_equal(other.predict(q)[0], c.predict(q)[0])
        assert np.array_equal(other.predict(q)[1], c.predict(q)[1])
    draws = [c.sample(q[0]) for _ in range(3)]
    for other in (d, e, f):
        assert all(np.array_equal(other.sample(q[0]), g) for g in draws)


def test_corrupt_or_foreign_snapshots_are_refused() -> None:
    c = metaprim.Crkr(4, 1, 1, 0.5, 0.5)
    c.insert([0.1], [0.2], 0.3)
    blob = bytearray(c.snapshot())
    for bad in (b"", b"nonsense", bytes(blob[:-1]), bytes(blob[:40]) + b"x" + bytes(blob[41:])):
        with pytest.raises(errors.SnapshotError):
            metaprim.Crkr.from_snapshot(bad)
    other = metaprim.Crkr(5, 1, 1, 0.5, 0.5)
    with pytest.raises(errors.ConfigError):
        other.restore(bytes(blob))
    assert len(other) == 0


def test_bad_input_raises_the_right_exception() -> None:
    c = metaprim.Crkr(2, 2, 1, [0.5, 0.5], 0.5, eviction="none")
    with pytest.raises(errors.ShapeError):
        c.predict([1.0, 2.0, 3.0])
    with pytest.raises(errors.ShapeError):
        c.insert([1.0], [1.0], 1.0)
    with pytest.raises(errors.ShapeError):
        c.insert([[1.0, 2.0]], [1.0], 1.0)
    with pytest.raises(errors.ShapeError):
        c.sample(np.zeros((2, 3)))
    with pytest.raises(errors.NotFiniteError):
        c.insert([math.nan, 0.0], [1.0], 1.0)
    with pytest.raises(errors.NotFiniteError):
        c.insert([0.0, 0.0], [math.inf], 1.0)
    with pytest.raises(errors.NotFiniteError):
        c.predict([0.0, math.nan])
    for cost in (0.0, -1.0):
        with pytest.raises(errors.NonPositiveCostError):
            c.insert([0.0, 0.0], [1.0], cost)
    with pytest.raises(errors.NotFiniteError):
        c.insert([0.0, 0.0], [1.0], math.nan)
    assert len(c) == 0
    c.insert([0.0, 0.0], [1.0], 1.0)
    c.insert([1.0, 0.0], [1.0], 1.0)
    with pytest.raises(errors.BufferFullError):
        c.insert([2.0, 0.0], [1.0], 1.0)
    with pytest.raises(errors.SampleIndexError):
        c.remove(2)
    assert len(c) == 2
    # The exceptions are also the built-ins a user catches.
    with pytest.raises(ValueError):
        c.predict([1.0])
    with pytest.raises(IndexError):
        c.remove(5)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(capacity=0),
        dict(capacity=metaprim.MAX_CAPACITY + 1),
        dict(state_dim=0),
        dict(state_dim=17),
        dict(lam=0.0),
        dict(lam=math.nan),
        dict(bandwidths=-1.0),
        dict(bandwidths=[0.5, 0.5, 0.5]),
        dict(eviction="local:0"),
        dict(eviction="cell:-1"),
        dict(eviction="whatever"),
        dict(variance="paper"),
        dict(exploration_scale=[-1.0, 1.0]),
    ],
)
def test_bad_configuration_raises(kwargs: Dict[str, Any]) -> None:
    args: Dict[str, Any] = dict(capacity=4, state_dim=2, meta_dim=2, bandwidths=0.5, lam=0.5)
    args.update(kwargs)
    with pytest.raises((errors.ConfigError, errors.ShapeError)) as e:
        metaprim.Crkr(**args)
    assert isinstance(e.value, ValueError)


def test_prior_with_nan_is_refused() -> None:
    with pytest.raises(errors.NotFiniteError):
        metaprim.Crkr(4, 1, 2, 0.5, 0.5, prior=[1.0, math.nan])
    with pytest.raises(errors.ShapeError):
        metaprim.Crkr(4, 1, 2, 0.5, 0.5, prior=[1.0])
