"""Benchmark: how soon Ctrl-C stops a long call. A helper thread sends SIGINT to the main
thread while it runs a long call; the time from the signal to the KeyboardInterrupt is
measured, `--repeats` times per call. Prints a Markdown table (median, max).

    python python/bench/bench_interrupt.py [--repeats 10]

The calls: a batch `Crkr.predict` at capacity 8192 (the issue's 50 s call), a `Dmp.rollout`
of 5 million steps, a cannon study (`metaprim.study`, which then writes its checkpoint), and
`BoardServer.serve` waiting for a client.
"""

import argparse
import signal
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import metaprim


def latency(call, after_s):
    main = threading.main_thread().ident
    sent = {}

    def fire():
        time.sleep(after_s)
        sent["t"] = time.perf_counter()
        signal.pthread_kill(main, signal.SIGINT)

    helper = threading.Thread(target=fire, daemon=True)
    helper.start()
    try:
        call()
    except KeyboardInterrupt:
        caught = time.perf_counter()
        helper.join()
        return caught - sent["t"]
    helper.join()
    raise SystemExit("the call finished before the signal: make it longer")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=10)
    a = p.parse_args()
    big = metaprim.Crkr(8192, 2, 2, 0.3, 0.5, eviction="oldest")
    rng = np.random.default_rng(0)
    for s in rng.uniform(-1, 1, (8192, 2)):
        big.insert(s, s, 1.0)
    states = rng.uniform(-1, 1, (1000, 2))
    t = np.linspace(0, 1, 1001)
    dmp = metaprim.Dmp(t, np.outer(10 * t**3 - 15 * t**4 + 6 * t**5, [0.5]))
    tmp = Path(tempfile.mkdtemp())
    n = [0]

    def study():
        n[0] += 1
        metaprim.study("cannon", tmp / f"s{n[0]}", runs=1, shots=10_000_000, seed=1, threads=1)

    server = metaprim.BoardServer()
    calls = [
        ("Crkr.predict, capacity 8192, batch of 1000 states", lambda: big.predict(states), 0.5),
        ("Dmp.rollout, 1 DoF, 5 000 000 steps", lambda: dmp.rollout(1e-6, steps=5_000_000), 0.2),
        ("metaprim.study('cannon', shots=10 000 000), checkpoint written", study, 1.0),
        ("BoardServer.serve(), no client", lambda: server.serve(), 0.3),
    ]
    print("| call | median ms | max ms | repeats |")
    print("|---|---|---|---|")
    for name, call, after in calls:
        ms = [1000 * latency(call, after) for _ in range(a.repeats)]
        print(f"| {name} | {statistics.median(ms):.1f} | {max(ms):.1f} | {a.repeats} |")


if __name__ == "__main__":
    main()
