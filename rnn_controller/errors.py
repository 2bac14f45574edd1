"""Exceptions of the controller package.

Solvers never raise on a bad *instance* (they return a status); these are raised for
programming and configuration errors found at the boundary (wrong shapes, bad settings).
"""

from __future__ import annotations

__all__ = ["ControllerError", "ConfigError", "QPShapeError", "SolverUnavailableError"]


class ControllerError(Exception):
    """Base class of every error raised by :mod:`rnn_controller`."""


class ConfigError(ControllerError, ValueError):
    """A controller or solver setting is invalid (names the setting and the expected value)."""


class QPShapeError(ControllerError, ValueError):
    """The arrays of a QP instance do not have consistent shapes."""


class SolverUnavailableError(ControllerError, RuntimeError):
    """A solver was requested whose library is not installed or not known."""
