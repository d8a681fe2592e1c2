# %% [markdown]
# # Learning the cannon's meta-parameters with CrKR
#
# A notebook-style script (cells marked `# %%`; VS Code and Jupytext open it as a notebook):
# the toy cannon of Kober et al. 2012, sec. 3.1. The state is the desired landing distance and
# the wind, the meta-parameters the launch velocity (vx, vz); Cost-regularized Kernel
# Regression learns which velocity to fire at each state from the shots it fires, starting
# from one demonstration. We plot the mean policy's cost on a fixed test set against the
# number of shots, beside the physical optimum's.
#
#     python python/examples/cannon.py [OUT_DIR] [--shots N]
#
# writes `OUT_DIR/cannon.png` (and `cannon.csv`). The figure is drawn with matplotlib when it
# is installed (`pip install "./python[plot]"`); without it, the script draws the same curves
# into a PNG itself (a plain raster: axes, the two curves, no text).

# %%
from __future__ import annotations

import argparse
import csv
import math
import struct
import zlib
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np

import metaprim
from metaprim.tasks import Cannon

# %% [markdown]
# ## One learning run
#
# The learner is set up as the command line's cannon study sets it up (`metaprim cannon`):
# a 100-sample buffer with state-cell eviction, bandwidths (0.5, 1.2), λ = 0.5, the
# demonstration's velocity as the prior mean and an exploration scale of 3. Only shots that
# land in range are offered to the buffer (the paper's rule); the others advance its clock.


# %%
def learn(shots: int, seed: int = 1, test_states: int = 25) -> Dict[str, List[float]]:
    """Runs CrKR on the cannon for `shots` shots; returns the test cost of the mean policy
    (and the optimum's) at about 20 points per decade of shots."""
    task = Cannon().reset(seed=seed)
    test = Cannon().reset(seed=seed + 1000)
    states = [test.sample_state() for _ in range(test_states)]
    optimum = 0.0
    for s in states:
        best = test.optimum(s)
        assert best is not None  # the cannon knows its optimum
        optimum += best[1] / len(states)
    (s0, g0, c0), = task.demonstrations
    crkr = metaprim.Crkr(100, 2, 2, [0.5, 1.2], 0.5, eviction="cell:0.5", prior=g0, seed=seed,
                         exploration_scale=3.0)
    crkr.insert(s0, g0, c0)
    checkpoints = sorted({0, shots} | {int(round(10 ** (i / 20))) for i in range(200) if 10 ** (i / 20) < shots})
    curve: Dict[str, List[float]] = {"shots": [], "test_cost": [], "optimum": []}
    for shot in range(shots + 1):
        if shot in checkpoints:
            means, _ = crkr.predict(np.array(states))  # one batch of test states
            cost = sum(task.step(m, state=s)[0] for m, s in zip(means, states)) / len(states)
            curve["shots"].append(shot)
            curve["test_cost"].append(cost)
            curve["optimum"].append(optimum)
        if shot < shots:
            s = task.sample_state()
            g = crkr.sample(s)
            cost, info = task.step(g)
            if info["accepted"]:
                crkr.insert(s, info["meta_used"], cost)  # what ran (clamped to the limits)
            else:
                crkr.tick()
    return curve


# %% [markdown]
# ## The figure
#
# Cost against shots, both axes logarithmic, as the paper's Fig. 4.


# %%
def plot_matplotlib(curve: Dict[str, List[float]], path: Path) -> None:
    # (The [plot] extra: without it mypy finds no matplotlib, with it the ignore is unused.)
    import matplotlib  # type: ignore[import-not-found, unused-ignore]

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # type: ignore[import-not-found, unused-ignore]

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    x = [max(n, 1) for n in curve["shots"]]
    ax.loglog(x, curve["test_cost"], label="CrKR mean policy")
    ax.loglog(x, curve["optimum"], "--", label="physical optimum")
    ax.set_xlabel("shots")
    ax.set_ylabel("mean test cost")
    ax.set_title("Cannon (Kober et al. 2012, sec. 3.1)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_png(curve: Dict[str, List[float]], path: Path, size: Tuple[int, int] = (600, 400)) -> None:
    """The same two curves on log-log axes, rasterised here (no text): blue the CrKR mean
    policy, orange the optimum; black the axes."""
    w, h = size
    pixels = np.full((h, w, 3), 255, dtype=np.uint8)
    left, right, top, bottom = 50, w - 20, 20, h - 40
    x = np.log10(np.maximum(np.array(curve["shots"], dtype=float), 1.0))
    ys = [np.log10(np.array(curve[k], dtype=float)) for k in ("test_cost", "optimum")]
    lo, hi = min(float(y.min()) for y in ys), max(float(y.max()) for y in ys)
    lo, hi = lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)  # the curves clear of the axes
    span_x = max(float(x.max() - x.min()), 1e-9)
    span_y = max(hi - lo, 1e-9)

    def px(xv: float, yv: float) -> Tuple[int, int]:
        return (int(round(left + (xv - x.min()) / span_x * (right - left))),
                int(round(bottom - (yv - lo) / span_y * (bottom - top))))

    def line(a: Tuple[int, int], b: Tuple[int, int], colour: Sequence[int]) -> None:
        n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
        for i in range(n + 1):
            cx = int(round(a[0] + (b[0] - a[0]) * i / n))
            cy = int(round(a[1] + (b[1] - a[1]) * i / n))
            pixels[max(cy - 1, 0):cy + 2, max(cx - 1, 0):cx + 2] = colour

    line((left, bottom), (right, bottom), (0, 0, 0))
    line((left, bottom), (left, top), (0, 0, 0))
    for y, colour in zip(ys, ((31, 119, 180), (255, 127, 14))):
        points = [px(float(a), float(b)) for a, b in zip(x, y)]
        for a, b in zip(points, points[1:]):
            line(a, b, colour)
    raw = b"".join(b"\x00" + pixels[r].tobytes() for r in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    path.write_bytes(png)


def plot(curve: Dict[str, List[float]], path: Path) -> str:
    """Writes the figure; returns which way ("matplotlib" or "png")."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        plot_png(curve, path)
        return "png"
    plot_matplotlib(curve, path)
    return "matplotlib"


# %% [markdown]
# ## Run it


# %%
def main(out: Path, shots: int = 2000, seed: int = 1) -> Dict[str, List[float]]:
    out.mkdir(parents=True, exist_ok=True)
    curve = learn(shots, seed)
    with open(out / "cannon.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["shots", "test_cost", "optimum"])
        writer.writerows(zip(curve["shots"], curve["test_cost"], curve["optimum"]))
    how = plot(curve, out / "cannon.png")
    first, last = curve["test_cost"][0], curve["test_cost"][-1]
    print(f"test cost {first:.4g} -> {last:.4g} after {shots} shots "
          f"(optimum {curve['optimum'][0]:.4g}, {100 * (last / curve['optimum'][0] - 1):+.1f} %); "
          f"figure ({how}): {out / 'cannon.png'}")
    assert math.isfinite(last)
    return curve


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", nargs="?", default="cannon-example", type=Path)
    parser.add_argument("--shots", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1)
    a = parser.parse_args()
    main(a.out, a.shots, a.seed)
