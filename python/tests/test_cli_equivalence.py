"""The same seed gives the same numbers as the metaprim command line.

The cannon study of the CLI (`metaprim cannon --runs 2 --shots 300 --seed 5 --bandwidths
0.5,1.2`: its curve.csv as committed in tests/data/python/cannon_seed5_curve.csv, as the
command line run in process writes it now, and as the binary writes it when METAPRIM_BIN names
one, as CI does) is recomputed here step by step in Python, with
`metaprim.Crkr` as the learner and `metaprim.tasks.Cannon` as the task, seeded as the study
runner seeds them (`derive_seed`). Every test cost must agree to the last bit: this checks the
package's learner, task, seeding and acceptance plumbing against the CLI's."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import csv
import os
import pathlib
import subprocess

import pytest

import metaprim
from metaprim.tasks import Cannon

from conftest import DATA

SEED, RUNS, SHOTS = 5, 2, 300
ARGS = ["--runs", str(RUNS), "--shots", str(SHOTS), "--seed", str(SEED), "--bandwidths", "0.5,1.2"]


def log_points(episodes: int) -> Any:
    # host/study/src/lib.rs `log_points`: 0, then ~20 per decade, rounded, and `episodes`.
    v, i = [0], 0
    while True:
        n = int(round(10 ** (i / 20.0)))
        if n >= episodes:
            break
        if v[-1] != n:
            v.append(n)
        i += 1
    if v[-1] != episodes:
        v.append(episodes)
    return v


def python_study() -> Any:
    """The CLI's cannon study (run r = 0, 1) written with the package's pieces."""
    S = metaprim.STREAMS
    test = Cannon()
    test.reset(metaprim.derive_seed(SEED, S["TEST"], 0))
    test_states = [test.sample_state() for _ in range(25)]
    rows = []
    for r in range(RUNS):
        task = Cannon()
        task.reset(metaprim.derive_seed(SEED, S["STATES"], r))
        (s0, g0, c0), = task.demonstrations
        crkr = metaprim.Crkr(
            100, 2, 2, [0.5, 1.2], 0.5, eviction="cell:0.5", prior=g0,
            seed=metaprim.derive_seed(SEED, S["LEARNER"], r), exploration_scale=[3.0, 3.0],
        )
        crkr.insert(s0, g0, c0)
        points = set(log_points(SHOTS))
        for j in range(SHOTS + 1):
            if j in points:
                cost = 0.0
                for s in test_states:
                    cost += task.step(crkr.predict(s)[0], state=s)[0]
                rows.append(("crkr", r, j, cost / len(test_states)))
            if j < SHOTS:
                s = task.sample_state()
                g = crkr.sample(s)
                c, info = task.step(g)
                if info["accepted"]:  # the paper's rule: only shots that landed in range
                    crkr.insert(s, g, c)
                else:
                    crkr.tick()
    return rows


def read_curve(path: Path) -> Any:
    with open(path, newline="") as f:
        return [(r["algo"], int(r["run"]), int(r["shots"]), float(r["test_cost"])) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def computed() -> Any:
    return python_study()


def test_python_loop_equals_the_committed_cli_curve(computed: List[Tuple[str, int, int, float]]) -> None:
    want = read_curve(DATA / "python" / "cannon_seed5_curve.csv")
    assert len(want) == len(computed) > 20
    assert computed == want  # exact: same bits
    # And learning happened: the last test cost is well below the first.
    assert computed[-1][3] < 0.5 * computed[0][3]


def test_python_loop_equals_the_study_run_in_process(computed: List[Tuple[str, int, int, float]], tmp_path: Path) -> None:
    out = metaprim.study("cannon", tmp_path / "c", runs=RUNS, shots=SHOTS, seed=SEED, bandwidths=[0.5, 1.2])
    got = [(r["algo"], r["run"], r["shots"], float(r["test_cost"])) for r in out["curve"]]
    assert got == computed
    assert out["summary"]["seed"] == SEED


@pytest.mark.skipif(not os.environ.get("METAPRIM_BIN"), reason="METAPRIM_BIN (the CLI binary) not given")
def test_python_loop_equals_the_cli_binary_now(computed: List[Tuple[str, int, int, float]], tmp_path: Path) -> None:
    out = tmp_path / "bin"
    subprocess.run([os.environ["METAPRIM_BIN"], "cannon", *ARGS, "--out", str(out)], check=True, capture_output=True)
    assert read_curve(out / "curve.csv") == computed


def test_a_bad_option_is_an_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(metaprim.ConfigError, match="--shots"):
        metaprim.study("cannon", tmp_path / "x", shots="many")
    with pytest.raises(metaprim.MetaprimError, match="shots"):
        metaprim.study("cannon", tmp_path / "y", shots=0)
