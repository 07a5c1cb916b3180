"""Errors and warnings raised by stabtools.

Every error subclasses :class:`StabtoolsError` *and* a built-in exception, so callers may catch either
(python-control's ``ControlDimension(ValueError)`` convention).  Solver trouble is a warning
(:class:`ConvergenceWarning`) that callers can filter.
"""

from __future__ import annotations

__all__ = [
    "StabtoolsError",
    "ParameterError",
    "ParseError",
    "ModelError",
    "EquilibriumError",
    "SpecError",
    "SimulationError",
    "ReportError",
    "PathError",
    "SpecWarning",
    "ConvergenceWarning",
    "StabilityWarning",
]


class StabtoolsError(Exception):
    """Base class of every error stabtools raises on purpose."""


class ParameterError(StabtoolsError, ValueError):
    """A model or attack parameter is unknown, non-finite or outside its domain."""


class ParseError(StabtoolsError, ValueError):
    """A model expression was rejected by the safe parser."""


class ModelError(StabtoolsError, ValueError):
    """A model law cannot be evaluated: a complex or undefined value (``zoo``, NaN) where a real one is needed."""


class EquilibriumError(StabtoolsError, ValueError):
    """No (unique) equilibrium exists for the requested speed, gap or ring."""


class SpecError(StabtoolsError, ValueError):
    """A scenario specification (TOML) is invalid; the message names the key path."""


class SimulationError(StabtoolsError, RuntimeError):
    """A simulation produced non-finite state; the message names scenario and step."""


class ReportError(StabtoolsError, ValueError):
    """A report cannot be built or written (bad block, duplicate name, unsafe output directory)."""


class PathError(StabtoolsError, OSError):
    """A file or directory named by the user cannot be read or written; the message names the path and the
    operating system's reason (missing, not a directory, permission denied, name too long)."""


class SpecWarning(UserWarning):
    """A spec value is legal but outside the admissible set (e.g. violates the RDC); the analyses that use it
    still run (the message names them)."""


class ConvergenceWarning(UserWarning):
    """A numerical solver did not converge to the requested tolerance."""


class StabilityWarning(UserWarning):
    """A numerical setting (e.g. the time step) is outside its stable range."""
