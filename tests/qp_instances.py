"""Seeded generators of QP (10) instances shaped like the PUMA's (n = 6, m = 3) and the planar
arm's."""

from __future__ import annotations

import numpy as np

from rnn_controller import QP10


def random_feasible(
    rng: np.random.Generator, n: int = 6, m: int = 3, *, tight: bool = True
) -> QP10:
    """A feasible instance built around a point x0 that satisfies every constraint.

    ``tight``: some constraints hold with equality at x0 (degenerate optima, non-unique
    multipliers: the hard cases); otherwise x0 is strictly inside every inequality.
    """
    J = rng.standard_normal((m, n)) * rng.uniform(0.1, 1.0)
    A = rng.standard_normal((n, n))
    M = A @ A.T + np.eye(n) * rng.uniform(0.05, 1.0)
    x0 = rng.uniform(-3, 3, n)
    tau = M @ x0
    # ``tight``: up to n − m − 1 inequalities hold with equality at x0 (degenerate optima, often
    # non-unique multipliers), so that the feasible set keeps a direction of freedom. With more,
    # x0 is generically a vertex: the set is a single point, the instance sits on the edge of
    # infeasibility and first-order methods (the network included) converge arbitrarily slowly
    # there; see test_solvers.py::test_vertex_instances_are_handled_by_the_documented_policy.
    n_tight = int(rng.integers(0, n - m)) if tight else 0
    kinds = rng.choice(4 * n, size=n_tight, replace=False)  # torque up/low, box up/low
    t_hi = np.zeros(n, bool)
    t_lo = np.zeros(n, bool)
    x_hi = np.zeros(n, bool)
    x_lo = np.zeros(n, bool)
    for k in kinds:
        (t_hi, t_lo, x_hi, x_lo)[k // n][k % n] = True
    t_lo &= ~t_hi
    x_lo &= ~x_hi
    b1 = tau + rng.uniform(0.1, 5, n) * ~t_hi
    b2 = -tau + rng.uniform(0.1, 5, n) * ~t_lo
    lo = x0 - rng.uniform(0.1, 2, n) * ~x_lo
    hi = x0 + rng.uniform(0.1, 2, n) * ~x_hi
    return QP10(J, J @ x0, M, b1, b2, lo, hi)


def random_any(rng: np.random.Generator, n: int = 6, m: int = 3) -> QP10:
    """An instance that may well be infeasible (random b0, random box and torque rows)."""
    J = rng.standard_normal((m, n))
    A = rng.standard_normal((n, n))
    M = A @ A.T + np.eye(n) * 0.1
    lo = rng.uniform(-4, 1, n)
    hi = lo + rng.uniform(0, 5, n)
    h = rng.uniform(-20, 20, n)
    return QP10(J, rng.uniform(-10, 10, m), M, 40 - h, 40 + h, lo, hi)


def random_vertex(rng: np.random.Generator, n: int = 6, m: int = 3) -> QP10:
    """A feasible instance whose feasible set is the single point x0 (n − m tight inequalities)."""
    J = rng.standard_normal((m, n))
    A = rng.standard_normal((n, n))
    M = A @ A.T + np.eye(n) * 0.5
    x0 = rng.uniform(-3, 3, n)
    tau = M @ x0
    rows = rng.choice(n, size=n - m, replace=False)
    b1 = tau + rng.uniform(0.5, 5, n)
    b1[rows] = tau[rows]
    return QP10(J, J @ x0, M, b1, -tau + rng.uniform(0.5, 5, n), x0 - 2.0, x0 + 2.0)
