"""The paper's tasks as environments: one episode per ``step``.

Each task has ``reset(seed)`` (rebuild the task as run 0 of a study with that seed builds it,
and seed the state stream), ``sample_state()`` (draw the next state: a target distance and
wind for the cannon, a point on the dart board, an observed ball for table tennis, a target
of the throwing game) and ``step(meta)`` -> ``(cost, info)`` at the last sampled state (or
``step(meta, state=s)``). ``info["accepted"]`` is the task's acceptance rule (the cannon: the
ball landed in the desired range). ``state_bounds``, ``meta_limits`` (the robot's) and
``demonstrations`` (``[(state, meta, cost)]``, the first one the initial example) describe it.

:class:`GymEnv` wraps a task as a one-step episodic ``gymnasium.Env`` (gymnasium is optional).
"""

from ._native import _Task


class _Env:
    """A task stepped from Python (see the module docs)."""

    _kind = None

    def __init__(self, seed=0, **kwargs):
        self._t = _Task(self._kind, seed=seed, **kwargs)

    def reset(self, seed=0):
        """Rebuilds the task as run 0 of a study with ``seed`` and seeds the state stream."""
        self._t.reset(seed)

    def sample_state(self):
        """Draws the next state (shape ``(state_dim,)``); ``step`` runs at it."""
        return self._t.sample_state()

    def step(self, meta, state=None):
        """Runs one episode with meta-parameters ``meta``; returns ``(cost, info)``."""
        return self._t.step(meta, state)

    def optimum(self, state):
        """The per-state optimum ``(meta, cost)`` if the task knows one (the cannon), else None."""
        return self._t.optimum(state)

    @property
    def state(self):
        """The last sampled state, or None."""
        return self._t.state

    @property
    def name(self):
        return self._t.name

    @property
    def state_dim(self):
        return self._t.state_dim

    @property
    def meta_dim(self):
        return self._t.meta_dim

    @property
    def state_bounds(self):
        """Shape ``(state_dim, 2)``: low, high of the learning states."""
        return self._t.state_bounds

    @property
    def meta_limits(self):
        """Shape ``(meta_dim, 2)``: the robot's limits of the meta-parameters."""
        return self._t.meta_limits

    @property
    def demonstrations(self):
        """``[(state, meta, cost), ...]``; the first is the initial example."""
        return self._t.demonstrations

    def __repr__(self):
        return f"{type(self).__name__}(state_dim={self.state_dim}, meta_dim={self.meta_dim})"


class Cannon(_Env):
    """The toy cannon of paper sec. 3.1: state (desired distance m, wind m/s), meta-parameters
    the initial velocity (vx, vz) m/s, cost |b_x - s_x| + 0.01 |v|^2 (closed-form flight)."""

    _kind = "cannon"


class Darts(_Env):
    """Robot dart throwing of paper sec. 3.2 (``robot`` "wam", "cbi" or "kuka"): state the
    target on the board (m), meta-parameters (g, tau, psi), cost 10 ||d - s|| + tau."""

    _kind = "darts"

    def __init__(self, robot="wam", seed=0):
        super().__init__(seed=seed, robot=robot)


class TableTennis(_Env):
    """Robot table tennis of paper sec. 3.3: state the observed ball (6-D), 15 hitting
    meta-parameters, cost the paddle's distance to the ball (m); ``sample_state`` serves a
    ball and ``step`` plays it."""

    _kind = "table-tennis"


class ThrowGame(_Env):
    """The behaviour level of the ball-throwing game of paper sec. 3.4: state the target's
    position (m), meta-parameters the release velocity (vx, vz)."""

    _kind = "throw-game"


class GymEnv:
    """A task as a one-step episodic ``gymnasium.Env``: ``reset`` draws a state (the
    observation), ``step(action)`` runs the episode with the meta-parameters ``action`` and
    ends it (reward = -cost, ``terminated=True``). Needs ``pip install gymnasium``."""

    def __new__(cls, task):
        import gymnasium
        import numpy as np

        class _Gym(gymnasium.Env):
            metadata = {"render_modes": []}

            def __init__(self, task):
                self.task = task
                b, lim = task.state_bounds, task.meta_limits
                self.observation_space = gymnasium.spaces.Box(b[:, 0], b[:, 1], dtype=np.float64)
                self.action_space = gymnasium.spaces.Box(lim[:, 0], lim[:, 1], dtype=np.float64)

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                if seed is not None:
                    self.task.reset(seed)
                return self.task.sample_state(), {}

            def step(self, action):
                cost, info = self.task.step(np.asarray(action, dtype=np.float64))
                return self.task.state, -cost, True, False, info

        return _Gym(task)


__all__ = ["Cannon", "Darts", "TableTennis", "ThrowGame", "GymEnv"]
