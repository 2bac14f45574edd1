"""The plant node's behaviour as a plain object: commands and disturbances in, steps out.

:class:`PlantStepper` holds the lock-step and stale-command state machine around one
:class:`~plant_sim.plant.Plant`; the ``plant_sim`` node shell publishes the state after every
step it reports and owns the clocks. Tests call it directly.

- **Lock-step**: after a state is published (:meth:`published`), the next valid command
  advances exactly one step — once ω for that instant is there too, when ω acts on the robot.
- **Real-time**: :meth:`on_tick` (the node's timer at the step) integrates under the newest
  valid command. Once it is older than ``stale_ns``: ``brake`` (default) holds the posture as
  a real arm's brakes do (θ̇ = 0, θ kept, actuators off), ``zero`` applies zero torque (the arm
  falls or coasts), ``hold`` keeps applying the last command.

The torque actually applied over the last step is :attr:`applied` (what the next state
reports as JointState.effort), never the last command when that one was not applied.
"""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import NDArray

from .plant import Plant, PlantError

__all__ = ["PlantStepper", "Step", "STALE_COMMANDS"]

#: What the plant does once the command in force is stale (real-time mode).
STALE_COMMANDS: tuple[str, ...] = ("brake", "zero", "hold")

FloatArray = NDArray[np.float64]


class Step(enum.Enum):
    """What an input did: nothing to publish, a new state to publish, or the run's end."""

    NONE = "none"  # stored (or ignored); no step taken
    STEPPED = "stepped"  # one step integrated: publish the new state
    BLOCKED = "blocked"  # lock-step: the command is there, ω for this instant is not yet
    FINISHED = "finished"  # the last step was integrated: the run is over
    FAILED = "failed"  # the simulation failed (``error`` says why)


class PlantStepper:
    """See the module doc. ``step_ns``: the plant step [ns]; ``steps``: the run's length."""

    def __init__(
        self,
        plant: Plant,
        *,
        step_ns: int,
        steps: int,
        lockstep: bool,
        stale_ns: int,
        omega_on_plant: bool,
        stale_command: str = "brake",
    ) -> None:
        if stale_command not in STALE_COMMANDS:
            raise PlantError(
                f"stale_command: expected one of {', '.join(STALE_COMMANDS)}, got {stale_command!r}"
            )
        self.plant = plant
        self.n = plant.model.n
        self.m = plant.model.m
        self.step_ns = int(step_ns)
        self.dt = self.step_ns / 1e9
        self.steps = int(steps)
        self.lockstep = lockstep
        self.stale_ns = int(stale_ns)
        self.stale_command = stale_command
        self.braked = 0  # real-time steps spent on the brakes
        self.omega_on_plant = omega_on_plant
        self.k = 0
        self.tau = np.zeros(self.n)  # last valid command
        self.tau_k: int | None = None  # step at which it arrived
        self.applied = np.zeros(self.n)  # torque applied over the last step
        self.waiting = False  # lock-step: a state is out, its command is not in
        self.blocked_on_omega = False
        self.omegas: dict[int, FloatArray] = {}
        self.omega_latest: FloatArray | None = None
        self.ignored = 0
        self.error = ""

    @property
    def t_ns(self) -> int:
        """The plant's time [ns] (k·step)."""
        return self.k * self.step_ns

    @property
    def done(self) -> bool:
        return self.k >= self.steps or bool(self.error)

    # -- inputs ------------------------------------------------------------------------------
    def on_command(self, values: object) -> Step:
        """A command (any sequence of numbers); an unusable one raises :class:`PlantError`
        after counting it in :attr:`ignored` — nothing is applied."""
        try:
            tau = self.plant.check_command(values)
        except PlantError:
            self.ignored += 1
            raise
        self.tau = tau
        self.tau_k = self.k
        if self.lockstep and self.waiting:
            self.waiting = False
            return self._advance()
        return Step.NONE

    def on_disturbance(self, stamp_ns: int, omega: FloatArray) -> Step:
        """ω(stamp) [m/s²] acting on the robot (ignored unless ``omega_on_plant``)."""
        w = np.asarray(omega, dtype=np.float64)[: self.m]
        if not np.all(np.isfinite(w)):
            return Step.NONE
        self.omegas[int(stamp_ns)] = w
        self.omega_latest = w
        if len(self.omegas) > 4000:
            for key in sorted(self.omegas)[:2000]:
                del self.omegas[key]
        if self.lockstep and self.blocked_on_omega:
            return self._advance()
        return Step.NONE

    def published(self) -> None:
        """The shell has published the state of step k (lock-step: now wait for its command)."""
        if self.lockstep:
            self.waiting = True

    def on_tick(self) -> Step:
        """Real-time: one step under the newest command (or zero / held once it is stale)."""
        if self.done:
            return Step.NONE
        tau = self.tau
        if self.stale():
            if self.stale_command == "brake":
                return self._brake()
            if self.stale_command == "zero":
                tau = np.zeros(self.n)
        return self._integrate(tau, self._omega_now())

    def stale(self) -> bool:
        """Real-time: the command in force is older than ``stale_ns`` (or there is none)."""
        return self.tau_k is None or (self.k - self.tau_k) * self.step_ns > self.stale_ns

    def waiting_for(self) -> str:
        """Lock-step: what the plant waits for before it can step ('' if nothing)."""
        if self.blocked_on_omega:
            return "ω on /disturbance"
        return "an effort command" if self.waiting else ""

    # -- stepping ----------------------------------------------------------------------------
    def _omega_now(self) -> FloatArray | None:
        if not self.omega_on_plant:
            return None
        if self.lockstep:
            return self.omegas.get(self.t_ns)
        return self.omega_latest

    def _advance(self) -> Step:
        w = self._omega_now()
        if self.omega_on_plant and self.lockstep and w is None:
            was = self.blocked_on_omega
            self.blocked_on_omega = True
            return Step.NONE if was else Step.BLOCKED  # BLOCKED once: the wait starts then
        self.blocked_on_omega = False
        return self._integrate(self.tau, w)

    def _brake(self) -> Step:
        """One step on the brakes: the posture is held, the actuators apply nothing."""
        self.plant.v = np.zeros(self.n)
        self.plant.t += self.dt
        self.applied = np.zeros(self.n)
        self.braked += 1
        self.k += 1
        return Step.FINISHED if self.k >= self.steps else Step.STEPPED

    def _integrate(self, tau: FloatArray, w: FloatArray | None) -> Step:
        try:
            self.plant.step(tau, self.dt, w)
        except Exception as exc:  # a diverged simulation ends the run, with why
            self.error = f"simulation failed at t = {self.t_ns * 1e-9:.3f} s: {exc}"
            return Step.FAILED
        self.applied = np.array(tau, dtype=np.float64)
        self.k += 1
        return Step.FINISHED if self.k >= self.steps else Step.STEPPED
