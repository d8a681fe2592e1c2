"""metaprim: learn the meta-parameters of movement primitives with Cost-regularized Kernel
Regression (CrKR; Kober, Wilhelm, Oztop and Peters, *Reinforcement Learning to Adjust
Parametrized Motor Primitives to New Situations*, Autonomous Robots 2012), at Rust speed.

- `Crkr` - the learner (paper sec. 2.3, Algorithm 1): bounded buffer, incremental
  Cholesky updates, eviction policies, forgetting window; snapshots and pickling.
- `Dmp` - a dynamical movement primitive fitted from a demonstration (eq. 1-4).
- `metaprim.tasks` - the paper's tasks as environments (`Cannon`, `Darts`,
  `TableTennis`, `ThrowGame`) and `GymEnv`, one of them as a `gymnasium.Env`.
- `Board` - the learner on a controller board behind a link (`"loopback"`,
  `"tcp:HOST:PORT"`, `"serial:PATH@BAUD"`); `BoardServer` a simulated one on TCP.
- `study` - a whole study of the `metaprim` command line, run in process.
- `tune` - a learner tuned on a task (`metaprim tune`), in process or on a Ray cluster.

Every error is an exception of `metaprim.errors`. Long calls release the GIL, and Ctrl-C
stops them within 0.1 s (`KeyboardInterrupt`).

## The learner's equations

A state `s` (what the robot observes of the situation: a target's distance, the wind) has the
meta-parameters `γ` of a movement primitive (a goal, a duration, a release velocity) as its
policy. CrKR keeps `n` samples `(s_i, γ_i, c_i)`: states `S`, meta-parameters `Γ` (one row per
sample), costs `c_i`, and predicts with

- the **kernel**, a Gaussian with one bandwidth `h_d` per state dimension:
  `k(s, s') = exp(-Σ_d (s_d - s'_d)² / (2 h_d²))`, so `k(s, s) = 1`; `K` is the `n × n` matrix of
  `k(s_i, s_j)` and `k(s)` the vector of `k(s, s_i)`;
- the **mean** (sec. 2.3, CrKR's mean after eq. 6, with a prior mean `γ⁰`, `prior=`; `None` is
  the paper's `γ⁰ = 0`):
  `mean(s) = γ⁰ + k(s)ᵀ (K + λC)⁻¹ (Γ - γ⁰)`, with `C = diag(c_1 ... c_n)` and `λ` = `lam`;
- the **variance**, in one of two forms (`variance=`):
  - `"text"` (the default; the equation in the text of sec. 2.3):
    `σ²(s) = k(s, s) + λ - k(s)ᵀ (K + λC)⁻¹ k(s)`, at most `1 + λ` (far from every sample);
  - `"box"` (as printed in Algorithm 1): `σ²(s) = k(s, s) - k(s)ᵀ (K + λC)⁻¹ k(s)`, without
    `+ λ`, at most 1;

  both clamped at 0 against rounding;
- the **exploration**: `Crkr.sample` draws `γ ~ N(mean(s), σ²(s) diag(exploration_scale²))`.

## Cost conventions

A cost `c > 0` is what a rollout's outcome costs, lower is better; CrKR reads it as `c = 1/R`
for a reward `R > 0`, so a sample of low cost gets a small entry of `λC` and the mean follows
it closely, one of high cost is regularised towards the prior (`Crkr.insert` refuses `c <= 0`
with `NonPositiveCostError`). Each task says what its cost is (`metaprim.tasks`): the cannon's
`(b_x - s_x)² + 0.01 (ḃ_x² + ḃ_z²)` at impact (squared miss in m² plus the squared impact
speed), the
darts' `10 ||d - s|| + τ`, the table tennis' paddle-to-ball distance in m. A task's
`step(meta)` clamps `meta` to the robot's `meta_limits` and returns `(cost, info)`;
`info["meta_used"]` is what ran, `info["meta_clamped"]` whether it was clamped, `info["accepted"]` is the task's rule for offering the
episode to the learner (the paper's cannon keeps only shots that landed in range), and
gymnasium's reward is `-cost`.
"""

import csv
import json
import os
import sys
import tempfile
from typing import Any, Dict, List, Optional, Tuple, Union

from . import errors
from .errors import *  # noqa: F401,F403
from ._native import Board as Board
from ._native import BoardServer as BoardServer
from ._native import Crkr as Crkr
from ._native import Dmp as Dmp
from ._native import MAX_CAPACITY as MAX_CAPACITY
from ._native import STREAMS as STREAMS
from ._native import __version__ as __version__
from ._native import cli as cli
from ._native import derive_seed as derive_seed
from ._native import Tuner as Tuner
from ._native import tune_study as tune_study
from . import tasks as tasks

#: Python names of `study` options that are not the flag's name with dashes.
_RENAMED = {"lam": "lambda"}


def _flag_args(options: Dict[str, Any]) -> List[str]:
    args: List[str] = []
    for key, value in options.items():
        flag = "--" + _RENAMED.get(key, key).replace("_", "-")
        if value is True:
            args.append(flag)
        elif value is False or value is None:
            continue
        elif isinstance(value, (list, tuple)):
            args += [flag, ",".join(repr(float(v)) if isinstance(v, float) else str(v) for v in value)]
        else:
            args += [flag, repr(value) if isinstance(value, float) else os.fspath(value) if isinstance(value, os.PathLike) else str(value)]
    return args


def _number(text: str) -> Union[int, float, str]:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def study(task: str, out: "Union[str, os.PathLike[str]]", *, resume: bool = False, **options: Any) -> Dict[str, Any]:
    """Runs the `metaprim TASK` study in process (the GIL released) and returns
    `{"summary": summary.json as a dict, "curve": [row dicts of curve.csv], "out": OUT,
    "log": what the command printed}`; nothing is printed.

    Options are the command's with Python names: underscores for dashes, `lam` for `--lambda`
    (`lambda` is a Python keyword); `True` is a bare flag (`force=True`), `False` and `None`
    leave the option out, a list is comma-separated: `study("cannon", "out/c", runs=2,
    shots=2000, seed=1, lam=0.5, bandwidths=[0.5, 1.2])`. The same seed writes the same files
    as the `metaprim` binary.

    Ctrl-C (`KeyboardInterrupt`) stops a resumable study (`cannon`, `darts`, `table-tennis`,
    `throw-game`) after it wrote its checkpoint into `out`, as the binary does on SIGINT; the same call
    with `resume=True` finishes it, to the same files as an uninterrupted run.

    The command's own output (a summary table, "wrote ...", its timing line) is captured from
    the process's standard output and error (file descriptors 1 and 2) while it runs and
    returned as `"log"`; anything another thread prints at the OS level meanwhile lands there
    too. Errors are exceptions.
    """
    out = os.fspath(out)
    args = [task] + _flag_args(options) + ["--resume" if resume else "--out", out]
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            cli(args)
        finally:
            for fd, old in zip((1, 2), saved):
                os.dup2(old, fd)
                os.close(old)
        log.seek(0)
        text = log.read().decode("utf-8", "replace")
    with open(os.path.join(out, "curve.csv"), newline="") as f:
        rows = [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return {"summary": summary, "curve": rows, "out": out, "log": text}


def _ray_study(task: str, argv: List[str]) -> float:
    """One study of a tune in a Ray worker (module level, so Ray pickles it by reference)."""
    from ._native import tune_study as run

    return run(task, argv)


def tune(
    task: str,
    algo: str,
    *,
    tune_seeds: Tuple[int, int],
    out: "Union[str, os.PathLike[str]]",
    trials: Optional[int] = None,
    backend: str = "local",
    seed: int = 1,
    space: "Union[str, os.PathLike[str], None]" = None,
    grid: Optional[int] = None,
    force: bool = False,
    workers: Optional[int] = None,
    **study_options: Any,
) -> Dict[str, Any]:
    """Tunes `algo` on `task` as `metaprim tune` does and returns `tuned.json` as a dict:
    `trials` seeded random draws (`seed=`) from the learner's search space (or `space=` a
    space file; `grid=P` a grid of P points per option instead), each trial the task's study
    (`study_options` with Python names, as `study` takes them: `shots=3000`) once on every
    tuning seed of `tune_seeds=(first, last)`, inclusive, with `runs=1`. Writes `trials.csv`,
    `tuned.json` and `trials/K/T/` into `out`, as the binary does, byte for byte.

    The plan, the objectives and the choice are Rust's (`_native.Tuner`); Python only maps the
    studies: `backend="local"` runs them in this process on `workers` threads (default: the
    cores; each study runs without the GIL), `backend="ray"` as Ray tasks, one per (trial,
    seed) study, on the cluster `ray.init()` connects to (called with no address if Ray is not
    initialised yet: a local cluster, or the one `RAY_ADDRESS` names). Every Ray node needs the
    same metaprim wheel installed, and `out` must be a path every node can write to (a shared
    filesystem) for the trial studies to be kept; the objectives come back to this process,
    which writes `trials.csv` and `tuned.json`. A tune that was stopped is finished by the same
    call (finished studies are read, not run again); `force=True` replaces a finished one.
    """
    first, last = tune_seeds
    args = ["tune", task, "--algo", algo, "--tune-seeds", f"{first}..{last}"]
    args += ["--out", os.path.abspath(os.fspath(out)), "--seed", str(seed)]
    if trials is not None:
        args += ["--trials", str(trials)]
    if grid is not None:
        args += ["--grid", str(grid)]
    if space is not None:
        args += ["--space", os.fspath(space)]
    if force:
        args.append("--force")
    if backend not in ("local", "ray"):
        raise errors.ConfigError(f'backend must be "local" or "ray", got {backend!r}')
    study_args = _flag_args(study_options)
    if study_args:
        args += ["--"] + study_args
    tuner = Tuner(args)
    studies = tuner.studies()
    objectives: List[float]
    if backend == "local":
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
            objectives = list(pool.map(lambda s: tune_study(s[2], s[3]), studies))
    else:
        import ray  # type: ignore[import-not-found,unused-ignore]

        if not ray.is_initialized():
            ray.init()
        remote = ray.remote(_ray_study)
        objectives = list(ray.get([remote.remote(t, argv) for _, _, t, argv in studies]))
    result: Dict[str, Any] = json.loads(tuner.finish(objectives))
    return result


__all__ = [
    "Board",
    "BoardServer",
    "Crkr",
    "Dmp",
    "MAX_CAPACITY",
    "STREAMS",
    "cli",
    "derive_seed",
    "errors",
    "study",
    "tasks",
    "tune",
] + errors.__all__
