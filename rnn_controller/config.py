"""Controller configuration: one frozen dataclass, validated once at the boundary.

Node parameters map one-to-one onto :meth:`ControllerConfig.from_params` keys (see
``PARAMETERS``). Per-joint values accept a scalar (applied to every joint) or a list of n
values in the model's joint order; joint limits default to the URDF's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError
from .joint_bounds import JointBounds
from .rnn import RNN_MODES, RNNSettings
from .scheme import Gains

__all__ = [
    "ControllerConfig",
    "SCHEMES",
    "PARAMETERS",
    "PER_JOINT",
    "per_joint",
    "controller_params",
    "run_meta",
]

FloatArray = NDArray[np.float64]

SCHEMES = ("scheme10", "scheme22", "scheme11")
OMEGA_PLACEMENTS = ("b0", "plant")

#: Parameter name → (default, description). ``None`` defaults come from the robot model.
PARAMETERS: dict[str, tuple[Any, str]] = {
    "scheme": (
        "scheme10",
        "scheme10 (paper's (10)), scheme22 (PD only), scheme11 (velocity level)",
    ),
    "solver": ("rnn", "rnn (the network (15)) or exact (a QP library)"),
    "exact_backend": ("daqp", "daqp | quadprog | proxsuite"),
    "rnn_mode": ("converge", "converge | realtime"),
    "rnn_tol": (1e-8, "KKT residual at which the network is taken as converged"),
    "rnn_max_iter": (20000, "iteration cap of converge mode"),
    "rnn_polish": (True, "solve the network's active set exactly when it is a KKT point"),
    "epsilon": (0.002, "time constant ε of (15) [s] (realtime mode)"),
    "control_rate_hz": (
        1000.0,
        "control rate [Hz]; the period is the step of the integral and of (11)",
    ),
    "alpha": (21.0, "α of (10) [1/s²]"),
    "beta": (7.0, "β of (10) [1/s]"),
    "gamma": (21.0, "γ of (10) [1/s³]"),
    "delta1": (21.0, "δ1 of (22) [1/s²]"),
    "delta2": (7.0, "δ2 of (22) [1/s]"),
    "k1": (10.0, "k1 of (11) [1/s]"),
    "k2": (20.0, "k2 of (11) [1/s]"),
    "kappa1": (20.0, "κ1 of (5) [1/s²]"),
    "kappa2": (20.0, "κ2 of (5) [1/s]"),
    "margin": (0.1, "ϑ of (5) [rad]"),
    "position_bound": (
        "paper",
        "paper: the κ1/κ2 terms of (5); viability: discrete-time viability bounds",
    ),
    "position_lower": (None, "θ⁻ [rad] (default: URDF)"),
    "position_upper": (None, "θ⁺ [rad] (URDF)"),
    "velocity_lower": (None, "θ̇⁻ [rad/s] (URDF −velocity)"),
    "velocity_upper": (None, "θ̇⁺ [rad/s] (URDF)"),
    "acceleration_lower": (-4.0, "θ̈⁻ [rad/s²] (URDF has none; default the paper's)"),
    "acceleration_upper": (4.0, "θ̈⁺ [rad/s²]"),
    "torque_lower": (None, "τ⁻ [Nm] (URDF −effort)"),
    "torque_upper": (None, "τ⁺ [Nm] (URDF effort)"),
    "omega_placement": (
        "b0",
        "b0: ω enters (10b) as the paper writes it; plant: ω acts on the robot",
    ),
    "clip_torque": (
        True,
        "clip the command into [τ⁻, τ⁺] (only the velocity baseline turns it off)",
    ),
    "fallback_to_exact": (
        True,
        "if the RNN does not converge, use the exact solver for that instant",
    ),
    "safe_damping": (1.0, "damping of the safe command τ = clip(g(θ) − D θ̇) [Nm·s/rad]"),
    "recovery": (
        True,
        "recovery command while (10) is infeasible or a joint is outside [θ⁻, θ⁺] "
        "(off: the solver's fallbacks alone, as the paper leaves it; scheme (10) only)",
    ),
    "recovery_rate": (
        2.0,
        "k_r of the recovery command [1/s]: return rate of a joint beyond its "
        "limit and joint damping while recovering",
    ),
    "recovery_brake": (
        "hard",
        "the braking the recovery's viability bounds assume: 'hard' (the θ̈ limits) or "
        "'torque' (no more than each joint's torque limits give it alone, (τ± − c − g)/M_ii: "
        "for arms whose torques, not θ̈ limits, decide how fast they stop)",
    ),
    "recovery_stall_time": (
        5.0,
        "recovery without progress for this long [s] homes the joints (to rest_posture), "
        "then resumes the task",
    ),
    "null_space_rate": (
        0.0,
        "k_n [1/s] of a posture term: (10) minimises ½‖θ̈ − a_n‖², a_n = −2k_n θ̇ − "
        "k_n²(θ − rest_posture), so that the redundant joints do not drift over a repeated "
        "path (the task and every bound as before); 0: (10) as the paper writes it",
    ),
    "rest_posture": (
        None,
        "posture [rad] the posture term pulls the redundant joints to, and the recovery's "
        "home (n values); empty: the middle of the angle range",
    ),
}


#: Parameters given per joint (a list of n numbers; the simulator also takes one number for all).
PER_JOINT = (
    "position_lower",
    "position_upper",
    "velocity_lower",
    "velocity_upper",
    "acceleration_lower",
    "acceleration_upper",
    "torque_lower",
    "torque_upper",
)


def controller_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """The subset of a node's (merged) parameters that configures the controller."""
    return {k: v for k, v in params.items() if k in PARAMETERS}


def per_joint(name: str, value: Any, n: int) -> FloatArray:
    """A per-joint parameter as an (n,) array: scalar broadcast or list of n finite numbers."""
    arr = np.asarray(value, dtype=np.float64) if not isinstance(value, str) else None
    if arr is None or arr.ndim > 1 or (arr.ndim == 1 and arr.size not in (1, n)):
        got = f"{len(value)} values" if isinstance(value, (list, tuple)) else repr(value)
        raise ConfigError(
            f"parameter {name!r}: expected a number or a list of {n} numbers, got {got}"
        )
    arr = np.broadcast_to(arr.reshape(-1) if arr.ndim else arr, (n,)).astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"parameter {name!r}: every value must be finite, got {arr.tolist()}")
    return arr.copy()


def _positive(name: str, v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"parameter {name!r}: expected a positive number, got {v!r}") from None
    if not (np.isfinite(f) and f > 0):
        raise ConfigError(f"parameter {name!r}: expected a positive finite number, got {v!r}")
    return f


def _choice(name: str, v: Any, options: tuple[str, ...]) -> str:
    if v not in options:
        raise ConfigError(f"parameter {name!r}: expected one of {', '.join(options)}, got {v!r}")
    return str(v)


def _bool(name: str, v: Any) -> bool:
    if isinstance(v, bool):
        return v
    raise ConfigError(f"parameter {name!r}: expected true or false, got {v!r}")


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the controller needs besides the robot model. Arrays in model joint order."""

    bounds: JointBounds
    tau_lower: FloatArray
    tau_upper: FloatArray
    scheme: str = "scheme10"
    solver: str = "rnn"
    exact_backend: str = "daqp"
    rnn: RNNSettings = field(default_factory=RNNSettings)
    gains: Gains = field(default_factory=Gains)
    k1: float = 10.0
    k2: float = 20.0
    dt: float = 0.001
    omega_placement: str = "b0"
    clip_torque: bool = True
    fallback_to_exact: bool = True
    safe_damping: float = 1.0
    recovery: bool = True
    recovery_rate: float = 2.0
    recovery_stall_time: float = 5.0
    recovery_brake: str = "hard"
    null_space_rate: float = 0.0
    rest_posture: FloatArray | None = None  # (n,) [rad]; None: the middle of the angle range

    @property
    def n(self) -> int:
        return int(self.tau_lower.size)

    @classmethod
    def from_params(cls, model, params: Mapping[str, Any] | None = None) -> "ControllerConfig":
        """Validate ``params`` (names of :data:`PARAMETERS`) against ``model``; unknown keys
        are errors."""
        p = dict(params or {})
        unknown = sorted(set(p) - set(PARAMETERS))
        if unknown:
            raise ConfigError(
                f"unknown controller parameter(s) {unknown}; known: {sorted(PARAMETERS)}"
            )
        get = lambda k: p.get(k, PARAMETERS[k][0])  # noqa: E731
        n = model.n
        lim = model.limits

        def joint(name: str, urdf_default: FloatArray) -> FloatArray:
            v = p.get(name)
            return per_joint(name, urdf_default if v is None else v, n)

        bounds = JointBounds(
            position_lower=joint("position_lower", lim.position_lower),
            position_upper=joint("position_upper", lim.position_upper),
            velocity_lower=joint("velocity_lower", -lim.velocity),
            velocity_upper=joint("velocity_upper", lim.velocity),
            acceleration_lower=per_joint("acceleration_lower", get("acceleration_lower"), n),
            acceleration_upper=per_joint("acceleration_upper", get("acceleration_upper"), n),
            kappa1=_positive("kappa1", get("kappa1")),
            kappa2=_positive("kappa2", get("kappa2")),
            margin=float(per_joint("margin", get("margin"), 1)[0]),
            mode=_choice("position_bound", get("position_bound"), ("paper", "viability")),
            dt=1.0 / _positive("control_rate_hz", get("control_rate_hz")),
        )
        for lo_name, hi_name in (
            ("position_lower", "position_upper"),
            ("velocity_lower", "velocity_upper"),
            ("acceleration_lower", "acceleration_upper"),
        ):
            lo, hi = getattr(bounds, lo_name), getattr(bounds, hi_name)
            if np.any(lo > hi):
                j = int(np.argmax(lo > hi))
                raise ConfigError(
                    f"parameters {lo_name}/{hi_name}: joint {model.joint_names[j]!r} has "
                    f"lower {lo[j]} > upper {hi[j]}"
                )
        tau_lo = joint("torque_lower", -lim.effort)
        tau_hi = joint("torque_upper", lim.effort)
        if np.any(tau_lo > tau_hi):
            j = int(np.argmax(tau_lo > tau_hi))
            raise ConfigError(
                f"parameters torque_lower/torque_upper: joint {model.joint_names[j]!r} has "
                f"lower {tau_lo[j]} > upper {tau_hi[j]}"
            )
        if bounds.margin < 0:
            raise ConfigError(f"parameter 'margin': expected ≥ 0, got {bounds.margin}")
        rate = _positive("control_rate_hz", get("control_rate_hz"))
        rnn = RNNSettings(
            mode=_choice("rnn_mode", get("rnn_mode"), RNN_MODES),
            tol=_positive("rnn_tol", get("rnn_tol")),
            max_iter=int(_positive("rnn_max_iter", get("rnn_max_iter"))),
            polish=_bool("rnn_polish", get("rnn_polish")),
            epsilon=_positive("epsilon", get("epsilon")),
            dt=1.0 / rate,
        )
        gains = Gains(
            **{k: _positive(k, get(k)) for k in ("alpha", "beta", "gamma", "delta1", "delta2")}
        )
        return cls(
            bounds=bounds,
            tau_lower=tau_lo,
            tau_upper=tau_hi,
            scheme=_choice("scheme", get("scheme"), SCHEMES),
            solver=_choice("solver", get("solver"), ("rnn", "exact")),
            exact_backend=_choice(
                "exact_backend", get("exact_backend"), ("daqp", "quadprog", "proxsuite")
            ),
            rnn=rnn,
            gains=gains,
            k1=_positive("k1", get("k1")),
            k2=_positive("k2", get("k2")),
            dt=1.0 / rate,
            omega_placement=_choice("omega_placement", get("omega_placement"), OMEGA_PLACEMENTS),
            clip_torque=_bool("clip_torque", get("clip_torque")),
            fallback_to_exact=_bool("fallback_to_exact", get("fallback_to_exact")),
            safe_damping=float(per_joint("safe_damping", get("safe_damping"), 1)[0]),
            # The recovery command completes scheme (10); the baselines (11) and (22) run as the
            # paper has them (with it, (22) under ω on the robot spun the PUMA's joints away).
            recovery=_bool("recovery", get("recovery")) and get("scheme") == "scheme10",
            recovery_rate=_positive("recovery_rate", get("recovery_rate")),
            recovery_stall_time=_positive("recovery_stall_time", get("recovery_stall_time")),
            recovery_brake=_choice("recovery_brake", get("recovery_brake"), ("hard", "torque")),
            null_space_rate=_non_negative("null_space_rate", get("null_space_rate")),
            rest_posture=_rest_posture(get("rest_posture"), n),
        )


def _non_negative(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"parameter {name!r}: expected a number ≥ 0, got {value!r}") from None
    if not (np.isfinite(x) and x >= 0):
        raise ConfigError(f"parameter {name!r}: expected a finite number ≥ 0, got {value!r}")
    return x


def _rest_posture(value: Any, n: int) -> FloatArray | None:
    if value is None or (isinstance(value, (list, tuple)) and len(value) == 0):
        return None
    arr = per_joint("rest_posture", value, n)
    if np.size(value) != n:
        raise ConfigError(f"parameter 'rest_posture': expected {n} angles, got {np.size(value)}")
    return arr


def run_meta(config: ControllerConfig, model, **extra: Any) -> dict[str, Any]:
    """The metadata of a run (the time series' ``meta``, the ``/rnn_controller/config`` JSON):
    scheme, robot, joints, step, solver and the limits the metrics are measured against, plus
    ``extra`` (scenario, transient_s, path, disturbance, ...)."""
    b = config.bounds
    baseline = config.scheme == "scheme11"
    return {
        "scheme": config.scheme,
        "robot": model.urdf_path.stem,
        "joint_names": list(model.joint_names),
        "tip_frame": model.tip_frame,
        "dt": config.dt,
        "omega_placement": config.omega_placement,
        "solver": {
            "name": "daqp (velocity QP)"
            if baseline
            else ("rnn" if config.solver == "rnn" else config.exact_backend),
            "mode": config.rnn.mode if config.solver == "rnn" and not baseline else "exact",
        },
        "limits": {
            "position_lower": b.position_lower.tolist(),
            "position_upper": b.position_upper.tolist(),
            "velocity_lower": b.velocity_lower.tolist(),
            "velocity_upper": b.velocity_upper.tolist(),
            "acceleration_lower": b.acceleration_lower.tolist(),
            "acceleration_upper": b.acceleration_upper.tolist(),
            "torque_lower": config.tau_lower.tolist(),
            "torque_upper": config.tau_upper.tolist(),
        },
        **extra,
    }
