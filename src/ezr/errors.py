"""Exceptions raised by ezr.

Every failure the library reports derives from :class:`EzrError`. Errors caused by bad
input also derive from :class:`ValueError`, so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "ConvergenceError",
    "EzrError",
    "KinematicsError",
    "PatternError",
    "SimulationError",
]


class EzrError(Exception):
    """Root of every error raised by ezr."""


class ConfigError(EzrError, ValueError):
    """A parameter is missing, of the wrong type or outside its valid range."""


class ConvergenceError(EzrError):
    """A numerical solver (shooting, Newton-Raphson) did not converge."""


class KinematicsError(EzrError, ValueError):
    """A kinematic target is unreachable or the configuration is singular."""


class SimulationError(EzrError):
    """The MuJoCo simulation could not be set up or run."""


class PatternError(EzrError, ValueError):
    """A pattern (file or object) lacks an array or has one of the wrong kind or values."""
