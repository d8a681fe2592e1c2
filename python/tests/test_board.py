"""metaprim.Board: the firmware's learner over a link (loopback in process, TCP to a
BoardServer), snapshots, limits, and bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import math
import threading

import numpy as np
import pytest

import metaprim
from metaprim import errors


def configured(board: metaprim.Board, **kw: Any) -> Any:
    args: Dict[str, Any] = dict(capacity=32, state_dim=2, meta_dim=2, bandwidths=[0.5, 0.5], lam=0.5,
                eviction="local:4", prior=[1.0, 2.0], seed=9)
    args.update(kw)
    board.configure(**args)
    board.load_limits([-100.0] * args["meta_dim"], [100.0] * args["meta_dim"])
    return board


def drive(learner: Any, n: int = 40, seed: int = 0) -> Any:
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s = rng.uniform(-1, 1, 2)
        g = learner.sample(s)
        learner.insert(s, g, 0.1 + float((g - 1.5) @ (g - 1.5)))
    return learner.predict([0.2, -0.3])


def test_loopback_board_learns_like_the_in_process_learner_in_f32() -> None:
    board = configured(metaprim.Board("loopback"))
    assert board.capabilities["version"] >= 3 and board.capabilities["capacity"] >= 32
    local = metaprim.Crkr(32, 2, 2, [0.5, 0.5], 0.5, eviction="local:4", prior=[1.0, 2.0], seed=9)
    mb, vb = drive(board)
    ml, vl = drive(local)
    assert len(board) == len(local) == 32
    # The board computes in f32, this learner in f64: the same policy up to f32 rounding.
    assert np.allclose(mb, ml, rtol=1e-3, atol=1e-3) and abs(vb - vl) < 1e-3
    stats = board.stats()
    assert stats["board"]["reports"] == 40 and stats["link"]["requests"] > 80


def test_board_snapshot_restores_the_same_policy() -> None:
    board = configured(metaprim.Board("loopback"))
    drive(board, n=20)
    blob = board.snapshot()
    want = board.predict([0.1, 0.1])
    board.reset()
    with pytest.raises(errors.ConfigError):
        board.predict([0.1, 0.1])  # no learner after a reset
    configured(board)
    assert board.restore(blob) == 20
    got = board.predict([0.1, 0.1])
    assert np.array_equal(got[0], want[0]) and got[1] == want[1]
    with pytest.raises((errors.SnapshotError, errors.LinkError)):
        board.restore(blob[:-3] + b"xyz")


def test_the_board_clamps_to_the_loaded_limits() -> None:
    board = configured(metaprim.Board("loopback"), prior=[5.0, 5.0])
    board.load_limits([-1.0, -1.0], [1.0, 1.0])
    for _ in range(5):
        g = board.sample([0.0, 0.0])
        assert np.all(np.abs(g) <= 1.0)
    m, _ = board.predict([0.0, 0.0])
    assert np.array_equal(m, [1.0, 1.0])


def test_bad_input_raises() -> None:
    with pytest.raises(errors.ConfigError):
        metaprim.Board("carrier-pigeon")
    with pytest.raises(errors.ConfigError):
        metaprim.Board("tcp:nowhere")
    with pytest.raises(errors.ConfigError):
        metaprim.Board("loopback", token="x" * 1000)  # longer than the protocol's token
    board = metaprim.Board("loopback")
    with pytest.raises(errors.ConfigError):
        board.sample([0.0, 0.0])  # not configured
    board.configure(8, 2, 2, 0.5, 0.5)
    with pytest.raises(errors.ConfigError, match="load_limits"):
        board.sample([0.0, 0.0])  # no limits: the board hands out nothing
    with pytest.raises(errors.ConfigError):
        configured(board, capacity=100000)
    with pytest.raises(errors.ConfigError):
        configured(board, state_dim=9, bandwidths=0.5)
    with pytest.raises(errors.ConfigError):
        configured(board, eviction="none")
    configured(board)
    with pytest.raises(errors.ShapeError):
        board.insert([0.0], [1.0, 1.0], 1.0)
    with pytest.raises(errors.NotFiniteError):
        board.insert([0.0, math.nan], [1.0, 1.0], 1.0)
    with pytest.raises(errors.NonPositiveCostError):
        board.insert([0.0, 0.0], [1.0, 1.0], 0.0)
    with pytest.raises(errors.NonPositiveCostError):
        board.insert([0.0, 0.0], [1.0, 1.0], -2.0)
    assert len(board) == 0


def test_a_closed_port_is_a_link_error() -> None:
    server = metaprim.BoardServer()
    address = server.address
    del server  # nothing listens there any more
    with pytest.raises(errors.LinkError):
        metaprim.Board("tcp:" + address, timeout_ms=20)


def test_tcp_board_server_serves_a_board() -> None:
    server = metaprim.BoardServer()
    t = threading.Thread(target=server.serve, kwargs=dict(connections=1))
    t.start()
    try:
        board = configured(metaprim.Board("tcp:" + server.address))
        mb, vb = drive(board, n=10)
        loop = configured(metaprim.Board("loopback"))
        ml, vl = drive(loop, n=10)
        assert np.array_equal(mb, ml) and vb == vl  # the same firmware handler, bit for bit
        del board
    finally:
        server.stop()
        t.join(10)
    assert not t.is_alive()
