"""The paper's tasks as environments: one episode per `step`.

Each task has `reset(seed=None)` (with a seed: rebuild the task as run 0 of a study with
that seed builds it, and seed the state stream; with None: keep both, as gymnasium does),
`sample_state()` (draw the next state: a target distance and wind for the cannon, a point on
the dart board, an observed ball for table tennis, a target of the throwing game) and
`step(meta)` -> `(cost, info)` at the last sampled state (or `step(meta, state=s)`).
`step` clamps `meta` to `meta_limits` (the robot's) first, as the robot would:
`info["meta_used"]` is what ran, `info["meta_clamped"]` whether that differs from `meta`.
`info["accepted"]` is the task's acceptance rule (the cannon: the ball landed in the desired
range). `state_bounds`, `meta_limits` and `demonstrations` (`[(state, meta, cost)]`, the first
one the initial example) describe it.

`GymEnv` wraps a task as a one-step episodic `gymnasium.Env` (gymnasium is optional:
`pip install gymnasium`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple, TypeVar

import numpy as np

from ._native import _Task

if TYPE_CHECKING:
    import numpy.typing as npt

    Array = npt.NDArray[np.float64]

_Self = TypeVar("_Self", bound="_Env")


class _Env:
    """A task stepped from Python (see the module docs)."""

    _kind = ""

    def __init__(self, seed: int = 0, **kwargs: Any) -> None:
        self._t = _Task(self._kind, seed=seed, **kwargs)

    def reset(self: _Self, seed: Optional[int] = None) -> _Self:
        """With `seed`, rebuilds the task as run 0 of a study with `seed` and seeds the state
        stream; with None keeps them. Forgets the last sampled state. Returns the task, so
        `Cannon().reset(seed=1)` is a seeded task."""
        self._t.reset(seed)
        return self

    def sample_state(self) -> Array:
        """Draws the next state (shape `(state_dim,)`); `step` runs at it."""
        return self._t.sample_state()

    def step(self, meta: npt.ArrayLike, state: Optional[npt.ArrayLike] = None) -> Tuple[float, Dict[str, Any]]:
        """Runs one episode with meta-parameters `meta` (clamped to `meta_limits`) at the last
        sampled state or `state`; returns `(cost, info)`."""
        return self._t.step(meta, state)

    def optimum(self, state: npt.ArrayLike) -> Optional[Tuple[Array, float]]:
        """The per-state optimum `(meta, cost)` if the task knows one (the cannon), else None."""
        return self._t.optimum(state)

    @property
    def state(self) -> Optional[Array]:
        """The last sampled state, or None."""
        return self._t.state

    @property
    def name(self) -> str:
        """The task's name, as the command line spells it."""
        return self._t.name

    @property
    def state_dim(self) -> int:
        """State dimension."""
        return self._t.state_dim

    @property
    def meta_dim(self) -> int:
        """Meta-parameter dimension."""
        return self._t.meta_dim

    @property
    def state_bounds(self) -> Array:
        """Shape `(state_dim, 2)`: low, high of the learning states."""
        return self._t.state_bounds

    @property
    def meta_limits(self) -> Array:
        """Shape `(meta_dim, 2)`: the robot's limits of the meta-parameters."""
        return self._t.meta_limits

    @property
    def demonstrations(self) -> List[Tuple[Array, Array, float]]:
        """`[(state, meta, cost), ...]`; the first is the initial example."""
        return self._t.demonstrations

    def __repr__(self) -> str:
        return f"{type(self).__name__}(state_dim={self.state_dim}, meta_dim={self.meta_dim})"


class Cannon(_Env):
    """The toy cannon of paper sec. 3.1: state (desired distance m, wind m/s), meta-parameters
    the initial velocity (vx, vz) m/s, cost (b_x - s_x)² + 0.01 (ḃ_x² + ḃ_z²) at impact
    (closed-form flight)."""

    _kind = "cannon"


class Darts(_Env):
    """Robot dart throwing of paper sec. 3.2 (`robot` "wam", "cbi", "kuka" or "kuka-speed"):
    state the target on the board (m), meta-parameters (g, tau, psi), cost 10 ||d - s|| + tau."""

    _kind = "darts"

    def __init__(self, robot: str = "wam", seed: int = 0) -> None:
        super().__init__(seed=seed, robot=robot)


class TableTennis(_Env):
    """Robot table tennis of paper sec. 3.3: state the observed ball (6-D), 15 hitting
    meta-parameters, cost the paddle's distance to the ball (m); `sample_state` serves a
    ball and `step` plays it."""

    _kind = "table-tennis"


class ThrowGame(_Env):
    """The behaviour level of the ball-throwing game of paper sec. 3.4: state the target's
    position (m), meta-parameters the release velocity (vx, vz)."""

    _kind = "throw-game"


if TYPE_CHECKING:
    from gymnasium import Env as _GymBase

    _Base = _GymBase[Array, Array]
else:
    try:
        from gymnasium import Env as _Base
    except ImportError:  # gymnasium is optional: GymEnv then refuses to be made
        _Base = object


class GymEnv(_Base):
    """A task as a one-step episodic `gymnasium.Env`: `reset` draws a state (the
    observation), `step(action)` runs the episode with the meta-parameters `action` (clamped
    to the action space, the robot's limits) and ends it (reward = -cost,
    `terminated=True`). Needs `pip install gymnasium`."""

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, task: _Env) -> None:
        if _Base is object:
            raise ImportError("metaprim.tasks.GymEnv needs gymnasium: pip install gymnasium")
        import gymnasium

        self.task = task
        b, lim = task.state_bounds, task.meta_limits
        self.observation_space = gymnasium.spaces.Box(b[:, 0], b[:, 1], dtype=np.float64)
        self.action_space = gymnasium.spaces.Box(lim[:, 0], lim[:, 1], dtype=np.float64)

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None) -> Tuple[Array, Dict[str, Any]]:
        """Seeds the task (a seed: rebuilt as run 0 of a study with it) and draws the state."""
        super().reset(seed=seed)
        self.task.reset(seed)
        return self.task.sample_state(), {}

    def step(self, action: Array) -> Tuple[Array, float, bool, bool, Dict[str, Any]]:
        """Runs the episode; returns `(state, -cost, True, False, info)`."""
        cost, info = self.task.step(np.asarray(action, dtype=np.float64))
        state = self.task.state
        assert state is not None  # reset() drew it
        return state, -cost, True, False, info


__all__ = ["Cannon", "Darts", "TableTennis", "ThrowGame", "GymEnv"]
