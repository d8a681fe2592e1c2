"""metaprim: learn the meta-parameters of movement primitives with Cost-regularized Kernel
Regression (CrKR; Kober, Wilhelm, Oztop and Peters, Autonomous Robots 2012), at Rust speed.

- :class:`Crkr` - the learner (paper sec. 2.3, Algorithm 1): bounded buffer, incremental
  Cholesky updates, eviction policies, forgetting window; snapshots and pickling.
- :class:`Dmp` - a dynamical movement primitive fitted from a demonstration (eq. 1-4).
- :mod:`metaprim.tasks` - the paper's tasks as environments (``Cannon``, ``Darts``,
  ``TableTennis``, ``ThrowGame``).
- :class:`Board` - the learner on a controller board behind a link (``"loopback"``,
  ``"tcp:HOST:PORT"``, ``"serial:PATH@BAUD"``); :class:`BoardServer` a simulated one on TCP.
- :func:`study` - a whole study of the ``metaprim`` command line, run in process.

Every error is an exception of :mod:`metaprim.errors`. Long calls release the GIL.
"""

import csv
import json
import os

from . import errors
from .errors import *  # noqa: F401,F403
from ._native import (  # noqa: F401
    Board,
    BoardServer,
    Crkr,
    Dmp,
    MAX_CAPACITY,
    STREAMS,
    __version__,
    cli,
    derive_seed,
)
from . import tasks  # noqa: E402


def _flag_args(options):
    args = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is True:
            args.append(flag)
        elif value is False or value is None:
            continue
        elif isinstance(value, (list, tuple)):
            args += [flag, ",".join(repr(float(v)) if isinstance(v, float) else str(v) for v in value)]
        else:
            args += [flag, repr(value) if isinstance(value, float) else str(value)]
    return args


def _number(text):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def study(task, out, **options):
    """Runs ``metaprim TASK --out OUT --OPTION VALUE ...`` in process (the GIL released) and
    returns ``{"curve": [row dicts of curve.csv], "summary": summary.json, "out": OUT}``.

    Options are the command's, with underscores for dashes: ``study("cannon", "out/c",
    runs=2, shots=2000, seed=1, bandwidths=[0.5, 1.2])``; ``True`` is a bare flag (``force``).
    The same seed writes the same files as the ``metaprim`` binary.
    """
    out = os.fspath(out)
    cli([task] + _flag_args(options) + ["--out", out])
    with open(os.path.join(out, "curve.csv"), newline="") as f:
        rows = [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return {"curve": rows, "summary": summary, "out": out}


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
] + errors.__all__
