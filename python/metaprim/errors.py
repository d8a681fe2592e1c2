"""The exceptions of metaprim: every error of the Rust core, host and link is one of these.

Each also derives from the built-in exception a Python user would catch for it (``ValueError``
for bad input, ``OSError`` for a link, ...), so ``except ValueError`` keeps working.
"""


class MetaprimError(Exception):
    """Base class of every metaprim error."""


class ShapeError(MetaprimError, ValueError):
    """An array has the wrong number of dimensions or the wrong length for the learner or task."""


class NotFiniteError(MetaprimError, ValueError):
    """A state, meta-parameter, cost or setting is NaN or infinite."""


class NonPositiveCostError(MetaprimError, ValueError):
    """A cost is <= 0 (CrKR needs c = 1/R with a reward R > 0)."""


class BufferFullError(MetaprimError):
    """``insert`` on a full buffer whose eviction policy is ``"none"``."""


class SampleIndexError(MetaprimError, IndexError):
    """A sample index >= ``len(learner)``."""


class NumericalError(MetaprimError, ArithmeticError):
    """K + lambda C lost positive definiteness, or a simulation or DMP step diverged."""


class ConfigError(MetaprimError, ValueError):
    """Bad hyper-parameters, dimensions, sizes or options (the message names the option)."""


class FitError(MetaprimError, ValueError):
    """A demonstration a DMP cannot be fitted to (too short, not increasing in time, ...)."""


class SnapshotError(MetaprimError, ValueError):
    """Snapshot bytes that are corrupt, truncated or of another format."""


class LinkError(MetaprimError, OSError):
    """The link to a board failed (cannot open, no reply, the board refused a request)."""


__all__ = [
    "MetaprimError",
    "ShapeError",
    "NotFiniteError",
    "NonPositiveCostError",
    "BufferFullError",
    "SampleIndexError",
    "NumericalError",
    "ConfigError",
    "FitError",
    "SnapshotError",
    "LinkError",
]
