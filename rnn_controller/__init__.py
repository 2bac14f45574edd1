"""Acceleration-level control of redundant manipulators: scheme (10) solved by the RNN (15).

Public entry points: :func:`solve_qp10` (one QP instance, any solver), :class:`QP10`,
:class:`QPResult`, :class:`Status`, and the controller objects of :mod:`.controller`.
"""

from .errors import ConfigError, ControllerError, QPShapeError, SolverUnavailableError
from .qp import QP10, QPResult, Status, kkt_residual
from .rnn import RNNSettings
from .solve import SOLVERS, solve, solve_qp10

__all__ = [
    "QP10",
    "QPResult",
    "Status",
    "kkt_residual",
    "RNNSettings",
    "SOLVERS",
    "solve",
    "solve_qp10",
    "ControllerError",
    "ConfigError",
    "QPShapeError",
    "SolverUnavailableError",
]
