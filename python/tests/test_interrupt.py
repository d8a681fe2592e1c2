"""Ctrl-C stops long calls (item 4): a helper thread sends SIGINT to the main thread while a
long call runs in it; the call must raise KeyboardInterrupt long before it would have
finished. Not a timing test: the latencies are printed (pytest -s) and recorded in
BENCHMARKS.md by python/bench/bench_interrupt.py; a call that ignored the signal would run
for tens of seconds, which the assertion on `finished` catches without a clock."""

from __future__ import annotations

import filecmp
import signal
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict

import numpy as np
import pytest

import metaprim

pytestmark = pytest.mark.skipif(not hasattr(signal, "pthread_kill"), reason="needs POSIX signals")


def interrupt(call: Callable[[], Any], after_s: float = 0.3) -> Dict[str, Any]:
    """Runs `call` in this (the main) thread and sends it SIGINT after `after_s`; returns
    the KeyboardInterrupt and the latency from the signal to the exception."""
    assert threading.current_thread() is threading.main_thread()
    sent: Dict[str, float] = {}
    main = threading.main_thread().ident
    assert main is not None

    def fire() -> None:
        time.sleep(after_s)
        sent["t"] = time.perf_counter()
        signal.pthread_kill(main, signal.SIGINT)

    helper = threading.Thread(target=fire, daemon=True)
    helper.start()
    result: Dict[str, Any] = {"finished": False}
    try:
        call()
        result["finished"] = True
    except KeyboardInterrupt as e:
        result["latency_s"] = time.perf_counter() - sent["t"]
        result["error"] = e
    helper.join()
    return result


def full_learner(capacity: int) -> metaprim.Crkr:
    c = metaprim.Crkr(capacity, 2, 2, 0.3, 0.5, eviction="oldest", seed=1)
    rng = np.random.default_rng(0)
    for s in rng.uniform(-1, 1, (capacity, 2)):
        c.insert(s, s * 2.0, 1.0)
    return c


def test_ctrl_c_stops_a_long_batch_predict() -> None:
    c = full_learner(1024)
    states = np.random.default_rng(1).uniform(-1, 1, (200_000, 2))  # minutes of work
    r = interrupt(lambda: c.predict(states))
    assert not r["finished"], "the batch ran to its end: Ctrl-C was not seen"
    print(f"batch predict (capacity 1024): KeyboardInterrupt {1000 * r['latency_s']:.1f} ms after SIGINT")
    assert len(c) == 1024  # the learner is unharmed
    c.predict(states[:3])


def test_ctrl_c_stops_a_server_waiting_for_clients() -> None:
    server = metaprim.BoardServer()
    r = interrupt(lambda: server.serve(connections=1))
    assert not r["finished"]
    print(f"BoardServer.serve: KeyboardInterrupt {1000 * r['latency_s']:.1f} ms after SIGINT")


def test_ctrl_c_stops_a_study_which_leaves_a_checkpoint_and_resumes_to_the_same_files(tmp_path: Path) -> None:
    # The oracle's bandwidths (no re-selection steps of seconds each in the wheel's build):
    # a few seconds of work here, stopped after 1 s.
    args: Dict[str, Any] = dict(runs=2, shots=20_000, seed=4, threads=1, checkpoint_secs=0,
                                bandwidths_from="optimum")
    out = tmp_path / "stopped"
    r = interrupt(lambda: metaprim.study("cannon", out, **args), after_s=1.0)
    assert not r["finished"]
    print(f"study: KeyboardInterrupt {1000 * r['latency_s']:.1f} ms after SIGINT")
    assert "resume" in str(r["error"])
    assert (out / "checkpoint.bin").exists()
    assert '"complete": false' in (out / "summary.json").read_text()
    # A later Ctrl-C is Python's again, and the next study is not stopped by the last signal.
    done = metaprim.study("cannon", out, resume=True, **args)
    assert done["summary"]["complete"] is True and not (out / "checkpoint.bin").exists()
    whole = metaprim.study("cannon", tmp_path / "whole", **args)
    assert whole["curve"] == done["curve"]
    for name in ("curve.csv", "summary.json"):
        assert filecmp.cmp(out / name, tmp_path / "whole" / name, shallow=False), name
