"""Benchmark: a Python loop of CrKR episodes through metaprim against a straightforward numpy
implementation of the same algorithm with scipy's Cholesky (cho_factor / cho_solve), and a
DMP rollout against movement_primitives (if installed). Prints a Markdown table.

    python python/bench/bench_crkr.py [--capacity 1024] [--episodes 2000] [--numpy-episodes 100]

Both learners hold the same bounded buffer (capacity n, oldest sample evicted), the same
Gaussian kernel, lambda, prior-free mean k(s)'(K + lambda C)^-1 Gamma and variance
k(s,s) + lambda - k(s)'(K + lambda C)^-1 k(s). The numpy learner refactors K + lambda C
(cho_factor) after every insert, as the numpy implementations in use do; metaprim updates its
factor incrementally (one forward solve to append, a rank-one update to remove). One episode is
sample(s) -> meta, a toy cost, insert(s, meta, cost). The buffers are filled first, so every
timed episode runs at n samples. The script checks that both give the same predictions.
"""

import argparse
import time

import numpy as np
from scipy.linalg import cho_factor, cho_solve

import metaprim


class NumpyCrkr:
    """CrKR (Kober et al. 2012, sec. 2.3) in numpy: a bounded buffer, refactor on every update."""

    def __init__(self, capacity, bandwidths, lam, seed):
        self.cap, self.h, self.lam = capacity, np.asarray(bandwidths, float), lam
        self.S, self.G, self.C = [], [], []
        self.rng = np.random.default_rng(seed)
        self.factor = None

    def _kernel(self, A, B):
        d = (A[:, None, :] - B[None, :, :]) / self.h
        return np.exp(-0.5 * np.sum(d * d, axis=-1))

    def _refactor(self):
        S = np.array(self.S)
        K = self._kernel(S, S) + self.lam * np.diag(self.C)
        self.factor = cho_factor(K, lower=True)
        self.alpha = cho_solve(self.factor, np.array(self.G))
        self.Sarr = S

    def predict(self, s):
        k = self._kernel(self.Sarr, np.asarray(s, float)[None, :])[:, 0]
        mean = k @ self.alpha
        var = 1.0 + self.lam - k @ cho_solve(self.factor, k)
        return mean, max(var, 0.0)

    def sample(self, s):
        mean, var = self.predict(s)
        return mean + np.sqrt(var) * self.rng.standard_normal(mean.shape)

    def insert(self, s, g, c):
        if len(self.S) == self.cap:
            self.S.pop(0), self.G.pop(0), self.C.pop(0)
        self.S.append(np.asarray(s, float))
        self.G.append(np.asarray(g, float))
        self.C.append(float(c))
        self._refactor()


def cost(g):
    return 0.1 + float(np.sum((g - 1.0) ** 2))


def episodes(learner, states, n):
    t0 = time.perf_counter()
    for i in range(n):
        s = states[i % len(states)]
        g = learner.sample(s)
        learner.insert(s, g, cost(g))
    return (time.perf_counter() - t0) / n


def fill(learner, rng, n):
    for _ in range(n):
        s = rng.uniform(-1, 1, 2)
        learner.insert(s, rng.uniform(-1, 1, 2), rng.uniform(0.1, 1.0))


def per_call(f, n=20000):
    t0 = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t0) / n


def dmp_bench(rows, repeats):
    t = np.linspace(0, 1, 1001)
    dof = 7
    mj = 10 * t**3 - 15 * t**4 + 6 * t**5  # minimum jerk plus a bump, as bench dmp's demo
    bump = 64 * (t**3 - 3 * t**4 + 3 * t**5 - t**6)
    q = np.stack([(0.5 + 0.1 * d) * mj + (0.2 - 0.05 * d) * bump for d in range(dof)], axis=1)
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    d = metaprim.Dmp(t, q, qd, qdd, bases=25)
    best = min(timed(lambda: d.rollout(0.001)) for _ in range(repeats))
    rows.append(("DMP rollout, 7 DoF x 25 bases, 1000 RK4 steps (metaprim)", best * 1e3, "ms"))
    best_e = min(timed(lambda: d.rollout(0.001, integrator="euler")) for _ in range(repeats))
    rows.append(("DMP rollout, 7 DoF x 25 bases, 1000 Euler steps (metaprim)", best_e * 1e3, "ms"))
    try:
        from movement_primitives.dmp import DMP
    except ImportError:
        rows.append(("movement_primitives", float("nan"), "not installed"))
        return best, None
    mp = DMP(n_dims=dof, execution_time=1.0, dt=0.001, n_weights_per_dim=25)
    mp.imitate(t, q)
    mp.configure(start_y=q[0], goal_y=q[-1])
    best_mp = min(timed(lambda: mp.open_loop()) for _ in range(repeats))
    rows.append(("DMP rollout, 7 DoF x 25 bases, 1000 steps (movement_primitives open_loop)", best_mp * 1e3, "ms"))
    return best, best_mp


def timed(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--capacity", type=int, default=1024)
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--numpy-episodes", type=int, default=100)
    a = p.parse_args()
    n = a.capacity
    rng = np.random.default_rng(1)
    states = rng.uniform(-1, 1, (997, 2))
    ours = metaprim.Crkr(n, 2, 2, [0.3, 0.3], 0.5, eviction="oldest", seed=1)
    ref = NumpyCrkr(n, [0.3, 0.3], 0.5, seed=1)
    fill_rng = np.random.default_rng(2)
    # Both learners get the same n samples; then they must predict the same.
    samples = [(fill_rng.uniform(-1, 1, 2), fill_rng.uniform(-1, 1, 2), fill_rng.uniform(0.1, 1.0)) for _ in range(n)]
    for s, g, c in samples:
        ours.insert(s, g, c)
        ref.S.append(s), ref.G.append(g), ref.C.append(c)
    ref._refactor()
    worst = 0.0
    for s in states[:50]:
        m1, v1 = ours.predict(s)
        m2, v2 = ref.predict(s)
        worst = max(worst, float(np.max(np.abs(m1 - m2))), abs(v1 - v2))
    t_ours = episodes(ours, states, a.episodes)
    t_ref = episodes(ref, states, a.numpy_episodes)
    tiny = metaprim.Crkr(4, 2, 2, 0.3, 0.5, eviction="oldest")
    tiny.insert([0.0, 0.0], [0.0, 0.0], 1.0)
    s0 = np.array([0.1, 0.2])
    rows = [
        (f"CrKR episode at n = {n}, metaprim (Python loop)", t_ours * 1e3, "ms"),
        (f"CrKR episode at n = {n}, numpy + scipy cho_factor/cho_solve", t_ref * 1e3, "ms"),
        ("speed-up", t_ref / t_ours, "x"),
        ("largest |difference| of mean or variance, 50 states", worst, ""),
        ("per-call overhead: Crkr.predict at n = 1", per_call(lambda: tiny.predict(s0)) * 1e6, "us"),
        ("per-call overhead: Crkr.sample at n = 1", per_call(lambda: tiny.sample(s0)) * 1e6, "us"),
        ("per-call overhead: len(Crkr)", per_call(lambda: len(tiny)) * 1e6, "us"),
    ]
    dmp_bench(rows, 20)
    print("| what | value | unit |")
    print("|---|---:|---|")
    for what, v, unit in rows:
        print(f"| {what} | {v:.4g} | {unit} |")


if __name__ == "__main__":
    main()
