"""The controller node's behaviour as a plain object: inputs in, commands out, no middleware.

:class:`ControlLoop` is what the ``rnn_controller`` node runs; the node shell (``node.py``) only
converts messages to the values below and publishes what comes back. Tests drive it the way
ros2_controllers' tests drive ``update()``: call ``on_state`` / ``on_reference`` /
``on_disturbance`` / ``on_tick`` with plain numbers and look at the :class:`Command` values.

- **Lock-step** (``lockstep=True``): every valid joint state is queued and acted on as soon as
  the reference (and, if awaited, ω) with exactly its stamp is there; one command per state
  (the safe command for a state that cannot be used).
- **Real-time**: each valid joint state is acted on as it arrives (``on_state`` returns its
  command), with the reference at that state's stamp (exact; else the quintic Hermite between
  the knots around it when they are at most ``reference_timeout_ns`` apart; else the latest
  earlier sample advanced by at most ``reference_timeout_ns``). ``on_tick`` is the deadline
  (the node's timer, re-armed by every command): when no command has gone out for
  ``deadline_periods`` control periods it sends one — the control command for a state not
  answered yet, else the last command again while its state is still fresh, else the safe
  command. **One command per period**, by this rule: each state gets at most one command, and
  the deadline sends nothing when a command went out within the last period — so the state
  and the timer never both answer one period. The node answers the *newest* state of each
  batch of waiting messages (``on_state(..., answer=False)`` for each, then
  :meth:`answer_newest`): states that queued up while the process was stalled cost one
  computation, not one each (the older ones count as ``superseded_states``). If no state is
  newer than ``state_timeout_ns``, or there is no reference, the command
  is the safe one — blended in over ``blend_s`` and out again once control has held for
  ``resume_ticks`` commands in a row, so that a hiccup is no torque step.

Every command is finite and inside [τ⁻, τ⁺] (unless the configuration asks for an unclipped
baseline): :meth:`Controller.step` and :meth:`Controller.safe_torque` guarantee it for what
they return, and a blend of the two is clipped again (:meth:`ControlLoop._gate`). Nothing
raised while computing an instant escapes: that instant gets the safe command.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Protocol, Sequence, overload

import numpy as np
from numpy.typing import NDArray

from .config import ControllerConfig
from .controller import Controller, ControlOutput, Reference
from .inputs import (
    InputError,
    JointMap,
    StaleMonitor,
    StampedBuffer,
    advance_reference,
    hermite_reference,
)
from .qp import Status
from .state_record import StatePacker

__all__ = ["ControlLoop", "Command", "Health", "Timing", "Log"]

FloatArray = NDArray[np.float64]

OK, WARN, ERROR = 0, 1, 2


class Log(Protocol):
    """What the loop logs through (the node's logger; any object with these methods)."""

    def info(self, msg: str, **kw: Any) -> Any: ...
    def warning(self, msg: str, **kw: Any) -> Any: ...
    def error(self, msg: str, **kw: Any) -> Any: ...


@dataclass(frozen=True)
class Command:
    """One effort command [N·m] in the controller's joint order, and, when the controller
    acted, the packed per-instant record (``state_record`` layout) for ``~/state``."""

    tau: FloatArray
    record: FloatArray | None = None

    @property
    def safe(self) -> bool:
        return self.record is None


@dataclass
class Health:
    """The condition the loop reports: the worst problem seen within ``window_ns`` (so the
    level says what is true now), with the last problem kept as a value."""

    window_ns: int
    clock_ns: Callable[[], int] = time.monotonic_ns
    level: int = OK
    message: str = "starting"
    last_problem: str = ""
    problems: dict[str, tuple[int, int]] = field(default_factory=dict)

    def problem(self, level: int, message: str) -> bool:
        """Record a problem seen now; True if the level rose (worth publishing at once)."""
        self.problems[message] = (level, self.clock_ns())
        self.last_problem = message
        before = self.level
        self.update()
        return self.level > before

    def phase(self, message: str) -> None:
        """A change of phase with no problem in it (e.g. "control resumed")."""
        self.message = message
        self.update()

    def update(self) -> None:
        now = self.clock_ns()
        recent = {m: lv for m, (lv, t) in self.problems.items() if now - t <= self.window_ns}
        if len(recent) != len(self.problems):
            self.problems = {m: self.problems[m] for m in recent}
        if recent:
            self.level = max(recent.values())
            self.message = "; ".join(m for m, lv in recent.items() if lv == self.level)
        else:
            if self.level > OK:
                self.message = "running"
            self.level = OK


class Timing:
    """Wall-clock timing of the loop: command periods and state→command latency [µs].

    A period is the interval between two consecutive commands sent while the arm is talking
    (the newest joint state came within ``state_timeout``): ``tick(t, counted=False)`` — a
    command with no fresh state, e.g. the safe commands before the first state or after the
    last — is no period and breaks the chain, so the first counted command after it starts a
    new one. A stall of the controller itself is counted (its next command answers a fresh
    state from the backlog: one long period).

    Kept as 1 µs histograms up to ``span_us`` (longer values share the last bin; the maxima
    are exact), so that a summary costs the same after an hour as after a second — the
    diagnostics run inside the control loop's process, once a second. Percentiles are the
    value of rank ⌈q·n⌉ to 1 µs; one in the last bin is reported as the exact maximum."""

    def __init__(self, period_s: float, span_us: int = 20_000) -> None:
        self.period_ns = period_s * 1e9
        self.span = int(span_us)
        self.per_hist = np.zeros(self.span + 1, dtype=np.int64)
        self.lat_hist = np.zeros(self.span + 1, dtype=np.int64)
        self.nt = self.nl = 0
        self.missed = 0
        self.per_sum_ns = 0
        self.per_max_ns = self.lat_max_ns = 0
        self._late_ns = 1.5 * self.period_ns
        self._prev: int | None = None
        period_us = self.period_ns / 1e3
        #: the bins ordered by |value − period| (for the jitter percentile)
        self._dev = np.abs(np.arange(self.span + 1) + 0.5 - period_us)
        self._by_dev = np.argsort(self._dev, kind="stable")

    def tick(self, t_ns: int, counted: bool = True) -> None:
        if counted and self._prev is not None:
            d = t_ns - self._prev
            self.per_hist[min(d // 1000, self.span)] += 1
            self.nt += 1
            self.per_sum_ns += d
            if d > self.per_max_ns:
                self.per_max_ns = d
            if d > self._late_ns:
                self.missed += 1
        self._prev = t_ns if counted else None

    def latency(self, dt_ns: int) -> None:
        self.lat_hist[min(max(dt_ns, 0) // 1000, self.span)] += 1
        self.nl += 1
        if dt_ns > self.lat_max_ns:
            self.lat_max_ns = dt_ns

    def _pct(self, cum: np.ndarray, n: int, q: float, max_ns: int) -> float:
        """The value of rank ⌈q·n⌉ from a histogram's cumulative counts ``cum``."""
        i = int(np.searchsorted(cum, max(1, math.ceil(q * n))))
        return max_ns / 1e3 if i >= self.span else i + 0.5

    def summary(self) -> dict[str, str]:
        out: dict[str, str] = {}
        n = self.nt
        if n and self.per_sum_ns > 0:  # (a clock that did not move has no rate)
            h = self.per_hist
            cum = np.cumsum(h)
            jit = int(np.searchsorted(np.cumsum(h[self._by_dev]), max(1, math.ceil(0.99 * n))))
            jitter = self._dev[self._by_dev[min(jit, self.span)]]
            if self._by_dev[min(jit, self.span)] >= self.span:  # beyond the histogram
                jitter = self.per_max_ns / 1e3 - self.period_ns / 1e3
            out.update(
                {
                    "timer_rate_hz": f"{n / (self.per_sum_ns * 1e-9):.2f}",
                    "period_p50_us": f"{self._pct(cum, n, 0.5, self.per_max_ns):.1f}",
                    "period_p99_us": f"{self._pct(cum, n, 0.99, self.per_max_ns):.1f}",
                    "period_max_us": f"{self.per_max_ns / 1e3:.1f}",
                    "period_jitter_p99_us": f"{jitter:.1f}",
                    "missed_deadlines": str(self.missed),
                    "periods": str(n),
                }
            )
        m = self.nl
        if m:
            cum = np.cumsum(self.lat_hist)
            out.update(
                {
                    "latency_p50_us": f"{self._pct(cum, m, 0.5, self.lat_max_ns):.1f}",
                    "latency_p99_us": f"{self._pct(cum, m, 0.99, self.lat_max_ns):.1f}",
                    "latency_max_us": f"{self.lat_max_ns / 1e3:.1f}",
                }
            )
        return out


@dataclass(frozen=True)
class Envelope:
    """What a plausible input looks like; anything outside is dropped, never acted on.

    - joint angles within [θ⁻, θ⁺] (the wider of the robot file's and the controller's) widened
      by ``position_margin`` [rad] on each side — a state past that is a sensor fault, not an
      overshoot to recover from;
    - joint velocities within ``velocity_factor`` × the velocity limits;
    - references within ``reach`` [m] of the base (r_d) and ``max_rate`` for ṙ_d [m/s] and
      r̈_d [m/s²]; ω within ``max_rate`` [m/s²];
    - real-time only (stamps on the node's clock): a stamp not ahead of the node's clock by
      more than ``stamp_tolerance_ns``, and a joint state not older than its timeout on
      arrival nor older than the last accepted one.
    """

    q_lower: FloatArray
    q_upper: FloatArray
    v_max: FloatArray
    reach: float
    max_rate: float = 1e3
    stamp_tolerance_ns: int = 500_000_000

    @classmethod
    def for_controller(
        cls,
        controller: Controller,
        *,
        position_margin: float = 1.0,
        velocity_factor: float = 3.0,
        stamp_tolerance_s: float = 0.5,
    ) -> "Envelope":
        model, b = controller.model, controller.config.bounds
        lim = model.limits
        lo = np.minimum(lim.position_lower, b.position_lower) - position_margin
        hi = np.maximum(lim.position_upper, b.position_upper) + position_margin
        vmax = (
            np.maximum(np.maximum(np.abs(b.velocity_lower), np.abs(b.velocity_upper)), lim.velocity)
            * velocity_factor
        )
        # Reach: the farthest tip position over a spread of postures inside the limits (+50 %).
        rng = np.random.default_rng(0)
        qs = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (256, model.n))
        reach = 1.5 * max(float(np.linalg.norm(model.forward_kinematics(q))) for q in qs) + 0.1
        return cls(lo, hi, vmax, reach, stamp_tolerance_ns=int(stamp_tolerance_s * 1e9))

    def state(self, q: FloatArray, v: FloatArray) -> str:
        """Why (θ, θ̇) is implausible, or ''."""
        if not (((q < self.q_lower) | (q > self.q_upper)).any() or (np.abs(v) > self.v_max).any()):
            return ""  # the common case, without the search for the first bad joint
        bad = np.flatnonzero((q < self.q_lower) | (q > self.q_upper))
        if bad.size:
            i = int(bad[0])
            return (
                f"joint {i + 1} angle {q[i]:.4g} rad outside the plausible range "
                f"[{self.q_lower[i]:.4g}, {self.q_upper[i]:.4g}]"
            )
        bad = np.flatnonzero(np.abs(v) > self.v_max)
        if bad.size:
            i = int(bad[0])
            return (
                f"joint {i + 1} velocity {v[i]:.4g} rad/s beyond the plausible ±{self.v_max[i]:.4g}"
            )
        return ""

    def reference(self, r: FloatArray, rd: FloatArray, rdd: FloatArray) -> str:
        """Why a reference sample (m,) or a horizon of them (K, m) is implausible, or ''."""
        big = float(np.abs(r).max())
        # ‖r‖ ≤ √m·max|rᵢ|: the norms are needed only when that bound exceeds the reach
        if big > self.reach or (
            big * np.sqrt(np.shape(r)[-1]) > self.reach
            and float(np.max(np.linalg.norm(r, axis=-1))) > self.reach
        ):
            far = r if r.ndim == 1 else r[int(np.argmax(np.max(np.abs(r), axis=-1)))]
            where = ", ".join(f"{x:.4g}" for x in far)
            return f"r_d [{where}] m is beyond the robot's reach ({self.reach:.3g} m)"
        if max(float(np.abs(rd).max()), float(np.abs(rdd).max())) > self.max_rate:
            return f"ṙ_d or r̈_d beyond ±{self.max_rate:g}"
        return ""


class _Quiet:
    def info(self, msg: str, **kw: Any) -> None: ...
    def warning(self, msg: str, **kw: Any) -> None: ...
    def error(self, msg: str, **kw: Any) -> None: ...


class ControlLoop:
    """Scheme (10) on a stream of joint states, references and disturbances (see module doc).

    Args:
        controller: the :class:`~rnn_controller.controller.Controller` computing every instant.
        lockstep: act once per state at its exact stamp (True) or on ``on_tick`` (False).
        state_timeout_ns: real-time: no state newer than this → the safe command.
        reference_timeout_ns: real-time: how far a reference sample may be advanced [ns].
        await_omega: lock-step: wait for the ω sample of each stamp (when ω enters b0).
        diagnostics_window_ns: how long a problem keeps the reported level up.
        log: where to log (rate-limited where it can repeat at the control rate).
    """

    def __init__(
        self,
        controller: Controller,
        *,
        lockstep: bool,
        state_timeout_ns: int,
        reference_timeout_ns: int,
        await_omega: bool,
        diagnostics_window_ns: int,
        log: Log | None = None,
        monotonic_ns: Callable[[], int] = time.monotonic_ns,
        envelope: Envelope | None = None,
        blend_s: float = 0.05,
        resume_ticks: int = 10,
        deadline_periods: float = 1.25,
    ) -> None:
        self.controller = controller
        self.model = controller.model
        self.lockstep = lockstep
        self.use_omega = self.config.omega_placement == "b0"
        self.await_omega = self.use_omega and await_omega
        self.ref_timeout_ns = int(reference_timeout_ns)
        self.log: Log = log or _Quiet()
        self._mono = monotonic_ns
        self.joints = JointMap(self.model.joint_names)
        self.envelope = envelope or Envelope.for_controller(controller)
        self.refs = StampedBuffer()
        self.omegas = StampedBuffer()
        self.stale = StaleMonitor(int(state_timeout_ns))
        self.latest: tuple[int, FloatArray, FloatArray] | None = None
        self.last_good: tuple[FloatArray, FloatArray] | None = None
        self.pending: list[tuple[int, FloatArray, FloatArray]] = []
        self.counts = {
            "instants": 0,
            "infeasible": 0,
            "not_converged": 0,
            "stale": 0,
            "dropped_states": 0,
            "dropped_samples": 0,
            "safe": 0,
            "callback_errors": 0,
            "implausible": 0,
            "safe_episodes": 0,
            "deadline_commands": 0,
            "superseded_states": 0,
        }
        self.health = Health(int(diagnostics_window_ns), monotonic_ns)
        self.timing = Timing(self.config.dt)
        self.packer = StatePacker(self.model.n, self.model.m)
        self._state_rx_ns = 0
        self._last_now_ns = 0  # the node's clock as of the last joint state or tick [ns]
        self.blend_ns = int(blend_s * 1e9)
        self.resume_ticks = int(resume_ticks)
        self._in_safe = False  # the safe command is due (hysteresis: see _blend)
        self._fresh = 0
        self._ramp_from: FloatArray | None = None  # torque published when the last switch began
        self._ramp_w = 0.0  # its weight, 1 → 0 over blend_ns
        # real-time: the command rule (module doc)
        self.period_ns = int(round(self.config.dt * 1e9))
        if not deadline_periods > 1.0:
            raise ValueError(f"deadline_periods must be > 1, got {deadline_periods}")
        self.deadline_ns = int(round(deadline_periods * self.period_ns))
        self._last_cmd: Command | None = None
        self._last_cmd_ns: int | None = None
        self._unanswered = False  # the newest state has had no command yet
        #: real-time: answer states at all (the node arms the loop once it runs)
        self.armed = True
        #: called with True when the reported level rises (the shell publishes at once).
        self.on_level_rise: Callable[[], None] = lambda: None

    # -- inputs ------------------------------------------------------------------------------
    def on_state(
        self,
        stamp_ns: int,
        names: Sequence[str],
        position: Sequence[float],
        velocity: Sequence[float],
        now_ns: int,
        answer: bool = True,
    ) -> list[Command]:
        """A joint state stamped ``stamp_ns``, received at ``now_ns`` on the node's clock.
        Returns the commands to publish now (lock-step: for this and any queued state).
        Real-time with ``answer=False``: only kept as the newest state, for
        :meth:`answer_newest` once the whole batch of waiting messages is in."""
        try:
            try:
                q, v = self.joints.extract(list(names), position, velocity)
                why = self.envelope.state(q, v) or self._stamp_problem(int(stamp_ns), now_ns)
                if why:
                    self.counts["implausible"] += 1
                    raise InputError(why)
            except InputError as exc:
                self.counts["dropped_states"] += 1
                self._problem(ERROR, f"dropped joint state: {exc}")
                self.log.error(f"dropped joint state: {exc}", throttle_duration_sec=1.0)
                # lock-step: keep one command per state, the safe one
                return [self.safe_command()] if self.lockstep else []
            self.latest = (int(stamp_ns), q, v)
            self._state_rx_ns = self._mono()
            self.last_good = (q, v)
            self.stale.seen(now_ns)
            if self.lockstep:
                self.pending.append(self.latest)
                return self._drain()
            if self._unanswered:
                self.counts["superseded_states"] += 1  # a newer one came before its command
            self._unanswered = True
        except Exception as exc:  # nothing from a topic may stop control
            return self._failed("joint state", exc, self.lockstep)
        return self.answer_newest(now_ns) if answer else []

    def answer_newest(self, now_ns: int) -> list[Command]:
        """Real-time: the command for the newest state if it has none yet (and the loop is
        armed); nothing raised escapes."""
        if self.lockstep or not self.armed or not self._unanswered:
            return []
        entry = self._mono()
        return [self._send(self._period_command(now_ns), now_ns, entry)]

    def on_references(
        self,
        stamps_ns: Sequence[int],
        r: FloatArray,
        rd: FloatArray,
        rdd: FloatArray,
        now_ns: int | None = None,
    ) -> list[Command]:
        """A horizon of reference knots: (K,) stamps, (K, m) r_d, ṙ_d, r̈_d, received at
        ``now_ns`` (as on_reference). Checked as a whole: one implausible knot drops the
        message."""
        try:
            r, rd, rdd = (np.asarray(a, dtype=np.float64) for a in (r, rd, rdd))
            k = len(stamps_ns)
            if k == 0 or any(a.ndim != 2 or a.shape[0] != k for a in (r, rd, rdd)):
                raise InputError(
                    f"a horizon needs (K, m) r_d, ṙ_d, r̈_d for its {k} stamps, got "
                    f"{r.shape}, {rd.shape}, {rdd.shape}"
                )
            if not (np.isfinite(r).all() and np.isfinite(rd).all() and np.isfinite(rdd).all()):
                raise InputError("horizon has non-finite values")
            why = self.envelope.reference(r, rd, rdd)
            if not why and not self.lockstep:
                why = self._ahead(int(max(stamps_ns)), now_ns)
            if why:
                self.counts["implausible"] += 1
                raise InputError(why)
            self.refs.put_many(stamps_ns, r, rd, rdd)
        except InputError as exc:
            self.dropped_sample("/reference", exc)
            return []
        return self._drain() if self.lockstep else []

    def on_reference(
        self,
        stamp_ns: int,
        r: FloatArray,
        rd: FloatArray,
        rdd: FloatArray,
        now_ns: int | None = None,
    ) -> list[Command]:
        """A reference sample (r_d, ṙ_d, r̈_d at ``stamp_ns``), received at ``now_ns`` on the
        node's clock (default: the clock of the last state or tick)."""
        try:
            why = self.envelope.reference(r, rd, rdd) if np.isfinite(r).all() else ""
            if not why and not self.lockstep:
                why = self._ahead(int(stamp_ns), now_ns)
            if why:
                self.counts["implausible"] += 1
                raise InputError(why)
            self.refs.put(int(stamp_ns), r, rd, rdd)
        except InputError as exc:
            self.dropped_sample("/reference", exc)
            return []
        return self._drain() if self.lockstep else []

    def on_disturbance(
        self, stamp_ns: int, omega: FloatArray, now_ns: int | None = None
    ) -> list[Command]:
        """A disturbance sample ω(stamp) [m/s²], received at ``now_ns`` (as on_reference)."""
        try:
            w = np.asarray(omega, dtype=np.float64)
            why = (
                f"ω beyond ±{self.envelope.max_rate:g} m/s²"
                if (np.abs(w) > self.envelope.max_rate).any()
                else ""
            )
            if not why and not self.lockstep:
                why = self._ahead(int(stamp_ns), now_ns)
            if why:
                self.counts["implausible"] += 1
                raise InputError(why)
            self.omegas.put(int(stamp_ns), w)
        except InputError as exc:
            self.dropped_sample("/disturbance", exc)
            return []
        return self._drain() if self.lockstep else []

    def _ahead(self, stamp_ns: int, now_ns: int | None = None) -> str:
        """Real-time: a stamp ahead of the node's clock (at ``now_ns``, the sample's arrival,
        when the shell gives it: a starved loop's last state or tick can be seconds old, and
        judged against that every fresh sample would look ahead) by more than the tolerance."""
        now = self._clock_ns() if now_ns is None else now_ns
        if now and stamp_ns - now > self.envelope.stamp_tolerance_ns:
            return f"stamp {(stamp_ns - now) * 1e-9:.3g} s ahead of the node's clock"
        return ""

    def _stamp_problem(self, stamp_ns: int, now_ns: int) -> str:
        """Real-time: a state stamped ahead of ``now_ns``, older than the state timeout on
        arrival, or older than the last accepted state."""
        if self.lockstep:
            return ""
        self._last_now_ns = now_ns
        if stamp_ns - now_ns > self.envelope.stamp_tolerance_ns:
            return f"stamp {(stamp_ns - now_ns) * 1e-9:.3g} s ahead of the node's clock"
        if now_ns - stamp_ns > self.stale.timeout_ns:
            return (
                f"stamp {(now_ns - stamp_ns) * 1e-9:.3g} s old on arrival (state_timeout "
                f"{self.stale.timeout_ns * 1e-9:g} s)"
            )
        if self.latest is not None and stamp_ns < self.latest[0]:
            return "stamp older than the last accepted joint state"
        return ""

    def _clock_ns(self) -> int:
        return self._last_now_ns

    def dropped_sample(self, topic: str, reason: object) -> None:
        """A sample the shell could not even convert (malformed message): counted, logged."""
        self.counts["dropped_samples"] += 1
        self.log.error(f"dropped {topic} sample: {reason}", throttle_duration_sec=1.0)

    @overload
    def on_tick(self, now_ns: int, every: Literal[True]) -> Command: ...
    @overload
    def on_tick(self, now_ns: int, every: bool = False) -> Command | None: ...
    def on_tick(self, now_ns: int, every: bool = False) -> Command | None:
        """Real-time deadline at ``now_ns`` (node clock): None if a command went out within
        the last period (it is this period's); otherwise the deadline's command (module doc):
        for a state not answered yet its control command, else the last command again while
        its state is fresh, else the safe command — blended (:meth:`_blend`). ``every``: a
        fixed-rate tick (``command_trigger: timer``, states never answered on arrival) that
        always sends."""
        self._last_now_ns = now_ns
        entry = self._mono()
        last = self._last_cmd_ns
        if not every and last is not None and now_ns - last < self.period_ns:
            return None
        self.counts["deadline_commands"] += 1
        prev = self._last_cmd
        if (
            not self._unanswered
            and prev is not None
            and not prev.safe
            and self.latest is not None
            and not self.stale.stale(now_ns)
        ):
            return self._send(prev, now_ns, entry)  # its state is the newest and still fresh
        return self._send(self._period_command(now_ns), now_ns, entry)

    def _period_command(self, now_ns: int) -> Command:
        """The command on the newest state, blended; nothing raised escapes."""
        try:
            cmd = self._tick(now_ns)
        except Exception as exc:  # a failing period still gets the safe command
            cmd = self._failed("control period", exc, True)[0]
        self._unanswered = False
        try:
            return self._blend(cmd, now_ns)
        except Exception as exc:  # the blend's safe torque failed: the safe command's guard
            return self._failed("blending", exc, True)[0]

    def _send(self, cmd: Command, now_ns: int, entry_mono_ns: int) -> Command:
        """Book a real-time command (the period's) as sent now: on the node's clock, ``now_ns``
        (the callback's start) plus the time the callback took."""
        done = self._mono()
        self._last_cmd, self._last_cmd_ns = cmd, now_ns + max(done - entry_mono_ns, 0)
        self.timing.tick(done, self.latest is not None and not self.stale.stale(now_ns))
        return cmd

    def _blend(self, cmd: Command, now_ns: int | None = None) -> Command:
        """Switch between control and the safe command without a torque step. The safe command
        is entered as soon as it is due and left once control has held for ``resume_ticks``
        commands in a row (hysteresis: one late state does not toggle it; until then the target
        stays the safe torque at the newest good state). Each switch starts a ramp from the
        torque last published: τ = w·τ_from + (1 − w)·τ_target, w falling from 1 to 0 by the
        time since the previous command (at most ``deadline_periods`` periods) over
        ``blend_ns``. So two consecutive commands differ by at most the ramp's share of
        |τ_from − τ_target| plus the target's own change, whatever the control law did across
        a long gap of states (ramping from the last *control* torque instead stepped by the
        whole change of the control law at the first fresh state). A convex mix of two commands
        inside [τ⁻, τ⁺] stays inside. ``blend_ns = 0``: no blending."""
        if self.blend_ns <= 0:
            return cmd
        elapsed = self.period_ns
        if now_ns is not None and self._last_cmd_ns is not None:
            elapsed = min(max(now_ns - self._last_cmd_ns, 0), self.deadline_ns)
        published = self._last_cmd.tau if self._last_cmd is not None else None
        if cmd.safe:
            self._fresh = 0
            if not self._in_safe:
                self._in_safe = True
                self.counts["safe_episodes"] += 1
                self._ramp_from, self._ramp_w = published, 1.0
        else:
            self._fresh += 1
            if self._in_safe and self._fresh >= self.resume_ticks:
                self._in_safe = False
                self._ramp_from, self._ramp_w = published, 1.0
        target = cmd.tau
        if self._in_safe and not cmd.safe:
            target = self.controller.safe_torque(*self._last_safe_state())
        self._ramp_w = max(0.0, self._ramp_w - elapsed / self.blend_ns)
        if self._ramp_from is None or self._ramp_w <= 0.0:
            self._ramp_from = None
            tau = target
        else:
            tau = self._gate(self._ramp_w * self._ramp_from + (1.0 - self._ramp_w) * target)
        if tau is cmd.tau:
            return cmd
        record = cmd.record
        if record is not None:  # the record carries what was published
            record = record.copy()
            record[self.packer.slices["tau"]] = tau
        return Command(tau, record)

    def _last_safe_state(self) -> tuple[FloatArray | None, FloatArray | None]:
        return self.last_good if self.last_good is not None else (None, None)

    # -- acting ------------------------------------------------------------------------------
    def _tick(self, now_ns: int) -> Command:
        self._last_now_ns = now_ns
        if self.latest is None or self.stale.stale(now_ns):
            self.counts["stale"] += 1
            self._problem(
                WARN, "no fresh joint state: safe command (gravity compensation + damping)"
            )
            if not self.stale.reported:
                self.stale.reported = True
                self.log.warning(
                    "no joint state newer than state_timeout: sending the safe command"
                )
            return self.safe_command()
        if self.stale.reported:
            self.stale.reported = False
            self.health.phase("joint states back: control resumed")
            self.log.info("joint states back: control resumed")
        stamp, q, v = self.latest
        ref = self._reference_at(stamp)
        if ref is None:
            self._problem(WARN, "no reference for the state's stamp: safe command")
            self.log.warning(
                "no /reference sample within reference_timeout of the state",
                throttle_duration_sec=1.0,
            )
            return self.safe_command()
        return self.act(stamp, q, v, ref, self._latest_omega(stamp))

    def _drain(self) -> list[Command]:
        out: list[Command] = []
        while self.pending:
            stamp, q, v = self.pending[0]
            ref = self.refs.exact(stamp)
            w = self.omegas.exact(stamp) if self.await_omega else None
            if ref is None or (self.await_omega and w is None):
                break
            self.pending.pop(0)
            try:
                out.append(
                    self.act(
                        stamp,
                        q,
                        v,
                        Reference(*ref),
                        w[0] if w is not None else self._latest_omega(stamp),
                    )
                )
            except Exception as exc:  # one command per state: the safe one
                out.extend(self._failed("control instant", exc, True))
        return out

    def _latest_omega(self, stamp: int) -> FloatArray | None:
        if not self.use_omega:
            return None
        hit = self.omegas.latest_at_or_before(stamp)
        return None if hit is None else hit[1][0]

    def _reference_at(self, stamp: int) -> Reference | None:
        exact = self.refs.exact(stamp)
        if exact is not None:
            return Reference(*exact)
        hit = self.refs.latest_at_or_before(stamp)
        if hit is None or stamp - hit[0] > self.ref_timeout_ns:
            return None
        nxt = self.refs.earliest_after(stamp)
        if nxt is not None and nxt[0] - hit[0] <= self.ref_timeout_ns:  # between two knots
            return Reference(
                *hermite_reference(
                    (nxt[0] - hit[0]) * 1e-9, hit[1], nxt[1], (stamp - hit[0]) * 1e-9
                )
            )
        r, rd, rdd = hit[1]
        return Reference(*advance_reference(r, rd, rdd, (stamp - hit[0]) * 1e-9))

    def act(
        self, stamp: int, q: FloatArray, v: FloatArray, ref: Reference, omega: FloatArray | None
    ) -> Command:
        """One control instant at the state's stamp [ns]."""
        out = self.controller.step(stamp * 1e-9, q, v, ref, omega)
        self.counts["instants"] += 1
        if out.status == Status.INFEASIBLE:
            self.counts["infeasible"] += 1
        elif out.status == Status.NOT_CONVERGED:
            self.counts["not_converged"] += 1
        tau = out.tau  # finite and clipped by the controller itself
        cmd = Command(tau, self._record(stamp, q, v, ref, omega, out, tau))
        self.timing.latency(self._mono() - self._state_rx_ns)
        return cmd

    def safe_command(self) -> Command:
        """Gravity compensation with damping from the last good state (or at rest)."""
        self.counts["safe"] += 1
        q, v = self.last_good if self.last_good is not None else (None, None)
        return Command(self.controller.safe_torque(q, v))  # finite, inside the limits

    def _gate(self, tau: FloatArray) -> FloatArray:
        """A mixed command made finite and inside [τ⁻, τ⁺] again (when clipping): a convex mix
        of two commands inside the box can leave it by a rounding error."""
        cfg = self.config
        tau = np.where(np.isfinite(tau), tau, 0.0)
        return np.clip(tau, cfg.tau_lower, cfg.tau_upper) if cfg.clip_torque else tau

    def _failed(self, what: str, exc: Exception, safe: bool) -> list[Command]:
        self.counts["callback_errors"] += 1
        self._problem(ERROR, f"{what} failed: safe command")
        self.log.error(
            f"{what} failed ({type(exc).__name__}: {exc}): safe command", throttle_duration_sec=1.0
        )
        if not safe:
            return []
        try:
            return [self.safe_command()]
        except Exception as exc2:  # last resort: zero torque
            self.log.error(f"safe command failed too: {exc2}", throttle_duration_sec=1.0)
            return [Command(np.zeros(self.model.n))]

    def _problem(self, level: int, message: str) -> None:
        if self.health.problem(level, message):
            self.on_level_rise()

    def _record(
        self,
        stamp: int,
        q: FloatArray,
        v: FloatArray,
        ref: Reference,
        omega: FloatArray | None,
        out: ControlOutput,
        tau: FloatArray,
    ) -> FloatArray:
        """The per-instant record (``state_record`` layout), active-bound flags included:
        −1/+1 where θ̈ sits on ξ⁻/ξ⁺ or τ on τ⁻/τ⁺ (to 1e-9), 0 elsewhere."""
        cfg = self.config
        n, m = self.model.n, self.model.m
        l1, l2, l3 = out.lambdas
        res = out.result
        if out.xi_lower is not None and out.xi_upper is not None:
            box = np.where(
                out.qdd <= out.xi_lower + 1e-9,
                -1.0,
                np.where(out.qdd >= out.xi_upper - 1e-9, 1.0, 0.0),
            )
        else:
            box = np.zeros(n)
        tq = np.where(
            tau <= cfg.tau_lower + 1e-9, -1.0, np.where(tau >= cfg.tau_upper - 1e-9, 1.0, 0.0)
        )
        return self.packer.pack(
            {
                "stamp_ns": float(stamp),
                "q": q,
                "qd": v,
                "qdd": out.qdd,
                "tau": tau,
                "r": out.r,
                "r_d": ref.r,
                "e": out.e,
                "omega": omega if omega is not None else np.zeros(m),
                "lam1": l1,
                "lam2": l2,
                "lam3": l3,
                "residual": res.residual if res is not None else np.nan,
                "iterations": res.iterations if res is not None else 0,
                "solve_time_us": out.solve_time_us,
                "status": int(out.status),
                "box_adjusted": out.box_adjusted,
                "active_box": box,
                "active_torque": tq,
            }
        )

    @property
    def config(self) -> ControllerConfig:
        return self.controller.config

    def reconfigure(
        self,
        config: ControllerConfig,
        *,
        state_timeout_ns: int | None = None,
        reference_timeout_ns: int | None = None,
    ) -> None:
        """Apply a new configuration (validated by the caller) from the next instant on; the
        integral, the warm start and the buffers are kept, so control goes on smoothly."""
        self.controller.config = config
        if state_timeout_ns is not None:
            self.stale.timeout_ns = int(state_timeout_ns)
        if reference_timeout_ns is not None:
            self.ref_timeout_ns = int(reference_timeout_ns)

    # -- reporting ---------------------------------------------------------------------------
    def diagnostics(self) -> tuple[int, str, dict[str, str]]:
        """(level 0/1/2, message, values) for a DiagnosticStatus, as of now."""
        self.health.update()
        values = {k: str(v) for k, v in self.counts.items()}
        values.update(self.timing.summary())
        values["last_problem"] = self.health.last_problem
        return self.health.level, self.health.message, values

    def restart_timing(self) -> None:
        """Start-up is over: measure the loop's timing from here on."""
        self.timing = Timing(self.config.dt)
