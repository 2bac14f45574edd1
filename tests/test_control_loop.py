"""The node behaviours driven directly, without middleware (as ros2_controllers tests drive
``update()``): :class:`rnn_controller.loop.ControlLoop` and
:class:`plant_sim.stepper.PlantStepper`."""

from __future__ import annotations

import numpy as np
import pytest

from plant_sim.plant import Plant, PlantError
from plant_sim.stepper import PlantStepper, Step
from rnn_controller.config import ControllerConfig
from rnn_controller.controller import Controller, Reference
from rnn_controller.inputs import hermite_reference
from rnn_controller.loop import Command, ControlLoop, Health, Timing
from rnn_controller.state_record import parse_state_record
from robot_model import RobotModel
from trajectory_publisher.paths import make_path

NAMES = [f"joint{i}" for i in range(1, 7)]


@pytest.fixture(scope="module")
def puma() -> RobotModel:
    return RobotModel.from_name("puma560")


def _no_time() -> int:
    """A monotonic clock that does not move: the loop's own compute time is nil, so the
    tests' node-clock times alone decide (the machine's load cannot change an outcome)."""
    return 0


def _loop(
    model: RobotModel, lockstep: bool, await_omega: bool = False, monotonic_ns=_no_time, **cfg
) -> ControlLoop:
    config = ControllerConfig.from_params(model, cfg)
    return ControlLoop(
        Controller(model, config),
        lockstep=lockstep,
        state_timeout_ns=50_000_000,
        reference_timeout_ns=50_000_000,
        await_omega=await_omega,
        diagnostics_window_ns=1_000_000_000,
        monotonic_ns=monotonic_ns,
    )


def test_lockstep_acts_once_per_state_when_its_reference_and_omega_are_in(puma: RobotModel) -> None:
    loop = _loop(puma, lockstep=True, await_omega=True)
    twin = Controller(puma, loop.config)
    rng = np.random.default_rng(0)
    got, want = [], []
    for k in range(30):
        t = k * 1_000_000
        q, v = rng.uniform(-1, 1, 6), rng.uniform(-0.3, 0.3, 6)
        r = puma.forward_kinematics(q) + rng.uniform(-1e-3, 1e-3, 3)
        rd, rdd, w = rng.uniform(-0.1, 0.1, (3, 3))
        # Any arrival order: the state first, then ω, then the reference.
        assert loop.on_state(t, NAMES, q, v, now_ns=t) == []
        assert loop.on_disturbance(t, w) == []
        out = loop.on_reference(t, r, rd, rdd)
        assert len(out) == 1 and not out[0].safe
        got.append(out[0].tau)
        want.append(twin.step(t * 1e-9, q, v, Reference(r, rd, rdd), w).tau)
        rec = parse_state_record(loop.packer.layout, out[0].record)
        assert rec["stamp_ns"][0] == t and np.array_equal(rec["tau"], out[0].tau)
    np.testing.assert_array_equal(np.array(got), np.array(want))  # bit for bit
    assert loop.counts["instants"] == 30


def test_a_state_that_cannot_be_used_gets_the_safe_command_and_an_error_level(
    puma: RobotModel,
) -> None:
    loop = _loop(puma, lockstep=True)
    q = np.full(6, 0.3)
    assert loop.on_state(0, NAMES, q, np.zeros(6), now_ns=0) == []  # queued: no reference yet
    out = loop.on_state(1, NAMES[:5], np.zeros(5), np.zeros(5), now_ns=1)
    assert len(out) == 1 and out[0].safe  # one command per state, the safe one: g at the last
    _M, g = puma.dynamics(q, np.zeros(6))  # good state, at rest
    np.testing.assert_allclose(out[0].tau, np.clip(g, -puma.limits.effort, puma.limits.effort))
    level, message, values = loop.diagnostics()
    assert level == 2 and "dropped joint state" in message and values["dropped_states"] == "1"


def _tick(loop: ControlLoop, now_ns: int) -> Command:
    cmd = loop.on_tick(now_ns=now_ns)
    assert cmd is not None, "the deadline sent nothing"
    return cmd


def test_realtime_controls_on_fresh_states_and_is_safe_when_stale(puma: RobotModel) -> None:
    loop = _loop(puma, lockstep=False)
    q = np.full(6, 0.2)
    assert _tick(loop, 0).safe  # nothing yet
    loop.on_reference(0, puma.forward_kinematics(q), np.zeros(3), np.zeros(3))
    (cmd,) = loop.on_state(1_000_000, NAMES, q, np.zeros(6), now_ns=1_000_000)
    assert not cmd.safe and np.all(np.abs(cmd.tau) <= puma.limits.effort)  # ref advanced 1 ms
    assert _tick(loop, 1_000_000 + 60_000_000).safe  # 60 ms > state_timeout
    assert loop.counts["stale"] == 2
    # A state 200 ms after the last reference sample: beyond reference_timeout → safe.
    (cmd,) = loop.on_state(200_000_000, NAMES, q, np.zeros(6), now_ns=200_000_000)
    assert cmd.safe
    assert loop.diagnostics()[0] == 1


def _streaming_loop(puma: RobotModel) -> tuple[ControlLoop, Controller, np.ndarray]:
    loop = _loop(puma, lockstep=False)
    twin = Controller(puma, loop.config)
    return loop, twin, np.array([0.3, 0.5, -0.4, 0.2, 0.3, 0.1])


def test_realtime_answers_each_state_as_it_arrives_and_the_timer_adds_nothing(
    puma: RobotModel,
) -> None:
    """The command for a state is computed in its own callback, on the controller the
    lock-step path uses, and a deadline inside the period it opened sends nothing."""
    loop, twin, q = _streaming_loop(puma)
    rng = np.random.default_rng(3)
    for k in range(1, 40):
        t = k * 1_000_000 + int(rng.integers(-200_000, 200_000))  # jittered arrivals
        r = puma.forward_kinematics(q) + 0.01
        loop.on_reference(t, r, np.zeros(3), np.zeros(3))
        v = rng.uniform(-0.2, 0.2, 6)
        out = loop.on_state(t, NAMES, q, v, now_ns=t)
        assert len(out) == 1 and not out[0].safe
        want = twin.step(t * 1e-9, q, v, Reference(r, np.zeros(3), np.zeros(3)), None).tau
        np.testing.assert_array_equal(out[0].tau, want)
        assert loop.on_tick(now_ns=t + 400_000) is None  # the period has its command
    assert loop.counts["deadline_commands"] == 0 and loop.counts["instants"] == 39
    assert loop.timing.nt == 38  # one period between each two commands, one per state


def test_periods_are_counted_while_the_arm_is_talking_and_a_stall_counts(
    puma: RobotModel,
) -> None:
    """The timing's periods: the safe commands the deadline sends before the first state and
    once the states have stopped are no periods (nothing to be late for), and the first
    command after such a gap starts a new chain; a stall of the controller itself, answered
    from a fresh state, is one long period."""
    now = [0]
    loop = _loop(puma, lockstep=False, monotonic_ns=lambda: now[0])
    q = np.array([0.3, 0.5, -0.4, 0.2, 0.3, 0.1])
    r = puma.forward_kinematics(q)
    for k in range(1, 20):  # no state yet: safe commands, every deadline
        now[0] = k * loop.deadline_ns
        assert _tick(loop, now[0]).safe
    assert loop.timing.nt == 0 and loop.timing.summary().get("periods") is None

    def state(t: int) -> None:
        now[0] = t
        loop.on_reference(t, r, np.zeros(3), np.zeros(3))
        (cmd,) = loop.on_state(t, NAMES, q, np.zeros(6), now_ns=t)

    t0 = 100_000_000
    for k in range(10):  # 10 states 1 ms apart: 9 periods of 1 ms
        state(t0 + k * 1_000_000)
    assert loop.timing.summary()["periods"] == "9"
    state(t0 + 30_000_000)  # the controller stalled 21 ms (the state is fresh): one period
    s = loop.timing.summary()
    assert s["periods"] == "10" and s["missed_deadlines"] == "1"
    assert float(s["period_max_us"]) == 21_000.0
    t = t0 + 30_000_000
    while t < t0 + 200_000_000:  # the states stop: resent, then safe once stale
        t += loop.deadline_ns
        now[0] = t
        _tick(loop, t)
    n_gap = loop.timing.nt
    assert n_gap < 10 + 50_000_000 // loop.deadline_ns + 1  # none counted once stale
    state(t0 + 300_000_000)  # the arm is back: a new chain, no 100 ms period
    state(t0 + 301_000_000)
    s = loop.timing.summary()
    assert int(s["periods"]) == n_gap + 1 and float(s["period_max_us"]) == 21_000.0


def test_realtime_deadline_resends_the_last_command_while_fresh_then_goes_safe(
    puma: RobotModel,
) -> None:
    loop, _twin, q = _streaming_loop(puma)
    loop.on_reference(0, puma.forward_kinematics(q) + 0.05, np.zeros(3), np.zeros(3))
    (first,) = loop.on_state(0, NAMES, q, np.zeros(6), now_ns=0)
    # The stream goes silent: the timer fires every deadline (1.5 periods) after a command.
    t, cmds = 0, []
    while t < 80_000_000:
        t += loop.deadline_ns
        cmds.append(_tick(loop, t))
    fresh = [c for c, k in zip(cmds, range(len(cmds))) if (k + 1) * loop.deadline_ns <= 50_000_000]
    assert all(c is first for c in fresh)  # the same command, its state still fresh
    assert loop.counts["instants"] == 1 and loop.counts["deadline_commands"] == len(cmds)
    assert cmds[-1].safe and loop.counts["safe_episodes"] == 1
    for c in cmds:
        assert np.all(np.abs(c.tau) <= puma.limits.effort)


def test_realtime_a_batch_of_states_gets_one_command_on_the_newest(puma: RobotModel) -> None:
    """States that waited together (a stall, bunched delivery) cost one computation: the node
    passes each with answer=False, then asks for the newest's command; no state is answered
    twice, and the deadline adds nothing within the period of that command."""
    loop, twin, q = _streaming_loop(puma)
    r = puma.forward_kinematics(q) + 0.02
    for t in range(0, 8_000_000, 1_000_000):
        loop.on_reference(t, r, np.zeros(3), np.zeros(3))
    now = 20_000_000
    for k in range(1, 6):  # stamped 1..5 ms, all waiting when the process wakes at 20 ms
        v = np.full(6, 0.01 * k)
        assert loop.on_state(k * 1_000_000, NAMES, q, v, now_ns=now, answer=False) == []
    (cmd,) = loop.answer_newest(now)
    assert loop.counts["instants"] == 1 and loop.counts["superseded_states"] == 4
    rec = parse_state_record(loop.packer.layout, cmd.record)
    assert rec["stamp_ns"][0] == 5_000_000 and np.array_equal(rec["qd"], v)
    want = twin.step(5e-3, q, v, Reference(r, np.zeros(3), np.zeros(3)), None).tau
    np.testing.assert_array_equal(cmd.tau, want)
    assert loop.answer_newest(now + 100_000) == []  # answered already
    assert loop.on_tick(now_ns=now + 900_000) is None  # within the period of that command
    assert _tick(loop, now + loop.deadline_ns) is cmd  # then: the last command, still fresh


def test_realtime_states_before_the_node_runs_are_kept_not_answered(puma: RobotModel) -> None:
    loop, _twin, q = _streaming_loop(puma)
    loop.armed = False
    loop.on_reference(0, puma.forward_kinematics(q), np.zeros(3), np.zeros(3))
    assert loop.on_state(0, NAMES, q, np.zeros(6), now_ns=0) == []
    loop.armed = True
    cmd = _tick(loop, 1_000_000)  # the first deadline acts on it
    assert not cmd.safe and loop.counts["instants"] == 1


def test_nothing_raised_inside_an_instant_escapes(puma: RobotModel) -> None:
    loop = _loop(puma, lockstep=False)

    def boom(*_a, **_k):
        raise RuntimeError("injected")

    loop.controller.step = boom  # type: ignore[method-assign]
    q = np.zeros(6)
    loop.on_reference(0, puma.forward_kinematics(q), np.zeros(3), np.zeros(3))
    (cmd,) = loop.on_state(0, NAMES, q, np.zeros(6), now_ns=0)
    assert cmd.safe and loop.counts["callback_errors"] == 1 and np.all(np.isfinite(cmd.tau))
    cmd = _tick(loop, 1_500_000)  # the deadline: no command to repeat, computes: fails again
    assert cmd.safe and loop.counts["callback_errors"] == 2 and np.all(np.isfinite(cmd.tau))


def test_the_controller_torque_is_inside_the_limits_before_the_final_clip(puma: RobotModel) -> None:
    """Scheme (10) keeps τ = Mθ̈ + c + g inside [τ⁻, τ⁺] itself (its torque rows); the clip at
    the door is a guard, not what makes the bound hold."""
    ctrl = Controller(puma, ControllerConfig.from_params(puma, {}))
    rng = np.random.default_rng(5)
    lim = puma.limits.effort
    checked = 0
    for k in range(300):
        q, v = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)
        ref = Reference(
            puma.forward_kinematics(q) + rng.uniform(-0.01, 0.01, 3),
            rng.uniform(-0.1, 0.1, 3),
            rng.uniform(-0.5, 0.5, 3),
        )
        out = ctrl.step(k * 1e-3, q, v, ref, None)
        pre = getattr(out, "tau_preclip", None)
        if pre is None:
            continue
        checked += 1
        assert np.all(pre <= lim + 1e-6) and np.all(pre >= -lim - 1e-6), (k, pre)
    assert checked > 100


def test_health_level_says_what_is_true_now() -> None:
    now = [0]
    h = Health(window_ns=100, clock_ns=lambda: now[0])
    assert h.problem(2, "bad state")  # a rise
    now[0] = 50
    h.update()
    assert h.level == 2
    now[0] = 151
    h.update()
    assert (h.level, h.message, h.last_problem) == (0, "running", "bad state")


# -- plant ----------------------------------------------------------------------------------


def _stepper(lockstep: bool, **kw) -> PlantStepper:
    model = RobotModel.from_name("planar4")
    plant = Plant(model, np.zeros(4))
    args = dict(
        step_ns=1_000_000,
        steps=5,
        lockstep=lockstep,
        stale_ns=2_000_000,
        stale_command="zero",
        omega_on_plant=False,
    )
    args.update(kw)
    return PlantStepper(plant, **args)


def test_lockstep_stepper_steps_once_per_command_after_a_published_state() -> None:
    st = _stepper(True)
    assert st.on_command([0.1, 0, 0, 0]) is Step.NONE  # before the first state is out
    for k in range(4):
        st.published()
        assert st.waiting_for() == "an effort command"
        assert st.on_command([0.1, 0, 0, 0]) is Step.STEPPED
        assert st.k == k + 1
    st.published()
    assert st.on_command([0.1, 0, 0, 0]) is Step.FINISHED and st.done
    np.testing.assert_array_equal(st.applied, [0.1, 0, 0, 0])


def test_lockstep_stepper_waits_for_omega_when_it_acts_on_the_robot() -> None:
    st = _stepper(True, omega_on_plant=True)
    st.published()
    assert st.on_command([0, 0, 0, 0]) is Step.BLOCKED
    assert st.waiting_for() == "ω on /disturbance"
    assert st.on_disturbance(5, [1.0, 0.0]) is Step.NONE  # another stamp
    assert st.on_disturbance(0, [1.0, 0.0]) is Step.STEPPED


def test_bad_commands_are_counted_and_change_nothing() -> None:
    st = _stepper(True)
    st.published()
    for bad in ([np.nan, 0, 0, 0], [1.0, 2.0]):
        with pytest.raises(PlantError):
            st.on_command(bad)
    assert st.ignored == 2 and st.k == 0 and st.waiting


def test_realtime_stepper_applies_zero_or_holds_once_the_command_is_stale() -> None:
    for mode, expect in (("zero", [0.0, 0, 0, 0]), ("hold", [0.3, 0, 0, 0])):
        st = _stepper(False, steps=100, stale_command=mode)
        st.on_command([0.3, 0, 0, 0])
        for _ in range(3):  # the steps starting 0, 1, 2 ms after the command (≤ stale_ns)
            assert st.on_tick() is Step.STEPPED
            np.testing.assert_array_equal(st.applied, [0.3, 0, 0, 0])
        st.on_tick()  # starting 3 ms after the command > stale_ns = 2 ms
        assert st.stale()
        np.testing.assert_array_equal(st.applied, expect)


# -- inputs ---------------------------------------------------------------------------------


def test_joint_map_picks_by_name_in_the_controllers_order() -> None:
    from rnn_controller.inputs import JointMap

    jm = JointMap(["a", "b", "c"])
    q, v = jm.extract(["c", "x", "a", "b"], [3.0, 9.0, 1.0, 2.0], [30.0, 90.0, 10.0, 20.0])
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(v, [10.0, 20.0, 30.0])


@pytest.mark.parametrize(
    "names,pos,vel,match",
    [
        (["a", "b"], [0.0, 0.0], [0.0, 0.0], r"lacks joint\(s\) \['c'\]"),
        (["a", "b", "c"], [0.0, np.nan, 0.0], [0.0, 0.0, 0.0], r"non-finite values for \['b'\]"),
        (["a", "b", "c"], [0.0, 0.0, 0.0], [0.0, 0.0, np.inf], r"non-finite values for \['c'\]"),
        (["a", "b", "c"], [0.0, 0.0], [0.0, 0.0, 0.0], "3 names, 2 positions and 3 velocities"),
        (["a", "b", "c", "b"], [0.0, 1.0, 0.0, 2.0], [0.0] * 4, r"\['b'\] more than once"),
    ],
)
def test_joint_map_refuses_what_it_cannot_use(names, pos, vel, match) -> None:
    from rnn_controller.inputs import InputError, JointMap

    with pytest.raises(InputError, match=match):
        JointMap(["a", "b", "c"]).extract(names, pos, vel)


def test_state_packer_refuses_a_field_of_the_wrong_size() -> None:
    from rnn_controller.state_record import StatePacker, StateRecordError

    packer = StatePacker(6, 3)
    fields = {label: np.zeros(size) for label, size in packer.layout}
    assert packer.pack(fields).size == packer.size
    fields["q"] = 0.0  # a scalar where 6 values belong: no silent broadcast
    with pytest.raises(StateRecordError, match="'q': expected 6"):
        packer.pack(fields)
    fields["q"] = np.zeros(6)
    fields["residual"] = [1.0, 2.0]  # two values where one belongs
    with pytest.raises(StateRecordError, match="'residual': expected 1"):
        packer.pack(fields)
    fields["residual"], fields["iterations"], fields["status"] = 1e-7, 12, True  # Python scalars
    rec = packer.pack(fields)
    assert rec[packer.slices["residual"]] == 1e-7 and rec[packer.slices["iterations"]] == 12
    assert rec[packer.slices["status"]] == 1.0


# -- plausibility ---------------------------------------------------------------------------


def _tracking_loop(puma: RobotModel, lockstep: bool = False) -> tuple[ControlLoop, np.ndarray]:
    loop = _loop(puma, lockstep=lockstep)
    q = np.full(6, 0.2)
    loop.on_reference(0, puma.forward_kinematics(q), np.zeros(3), np.zeros(3))
    return loop, q


@pytest.mark.parametrize("bad", ["velocity", "angle"])
def test_finite_but_absurd_joint_states_are_dropped_not_acted_on(
    puma: RobotModel, bad: str
) -> None:
    loop, q = _tracking_loop(puma)
    (good,) = loop.on_state(1_000_000, NAMES, q, np.zeros(6), now_ns=1_000_000)
    qb, vb = q.copy(), np.zeros(6)
    if bad == "velocity":
        vb[1] = 1e308
    else:
        qb[2] = 27.8
    assert loop.on_state(2_000_000, NAMES, qb, vb, now_ns=2_000_000) == []
    assert loop.counts["implausible"] == 1 and loop.counts["dropped_states"] == 1
    assert loop.latest is not None and loop.latest[0] == 1_000_000  # still the good one
    cmd = _tick(loop, 2_500_000)
    assert not cmd.safe and np.all(np.abs(cmd.tau) <= 40.0)
    np.testing.assert_allclose(cmd.tau, good.tau, atol=5.0)  # acted on the last good state
    level, message, _ = loop.diagnostics()
    assert level == 2 and "plausible" in message


def test_a_safe_command_never_comes_from_an_absurd_velocity(puma: RobotModel) -> None:
    loop = _loop(puma, lockstep=True)
    out = loop.on_state(0, NAMES, np.zeros(6), np.full(6, 1e308), now_ns=0)
    assert len(out) == 1 and out[0].safe
    _M, g = puma.dynamics(np.zeros(6), np.zeros(6))  # no state accepted yet: at rest, θ = 0
    assert np.all(np.abs(out[0].tau) <= 40.0)


@pytest.mark.parametrize(
    "stamp_offset_ns,why",
    [(-1_000_000_000, "old on arrival"), (10**18, "ahead of the node's clock")],
)
def test_realtime_joint_states_with_implausible_stamps_are_dropped(
    puma: RobotModel, stamp_offset_ns: int, why: str
) -> None:
    loop, q = _tracking_loop(puma)
    now = 5_000_000_000
    loop.on_state(now + stamp_offset_ns, NAMES, q, np.zeros(6), now_ns=now)
    assert loop.latest is None and loop.counts["implausible"] == 1
    assert why in loop.diagnostics()[1]


def test_references_beyond_reach_or_far_ahead_are_dropped(puma: RobotModel) -> None:
    loop = _loop(puma, lockstep=False)
    loop.on_state(1_000_000, NAMES, np.full(6, 0.2), np.zeros(6), now_ns=1_000_000)
    loop.on_reference(1_000_000, np.full(3, 1e308), np.zeros(3), np.zeros(3))
    loop.on_reference(2**62, np.zeros(3) + 0.3, np.zeros(3), np.zeros(3))
    loop.on_disturbance(1_000_000, np.array([1e308, 0.0, 0.0]))
    assert loop.counts["implausible"] == 3 and len(loop.refs) == 0 and len(loop.omegas) == 0
    assert _tick(loop, 2_000_000).safe  # no usable reference: safe, not 1e308


def test_a_fixed_rate_tick_always_sends_on_the_newest_state(puma: RobotModel) -> None:
    """command_trigger 'timer': states are stored, never answered on arrival; every tick sends
    one command even when ticks come closer than a period (timer jitter), computed on the
    newest state; a tick with no new state repeats the last command while it is fresh."""
    loop = _loop(puma, lockstep=False)
    q = np.full(6, 0.2)
    assert loop.on_state(1_000_000, NAMES, q, np.zeros(6), now_ns=1_000_000, answer=False) == []
    loop.on_reference(1_000_000, np.zeros(3) + 0.3, np.zeros(3), np.zeros(3), now_ns=1_000_000)
    first = loop.on_tick(1_100_000, every=True)
    assert not first.safe and first.record is not None
    again = loop.on_tick(1_900_000, every=True)  # 0.8 periods later: still sent
    np.testing.assert_array_equal(again.tau, first.tau)
    assert loop.on_tick(1_950_000) is None  # the deadline rule itself still holds back
    loop.on_state(2_000_000, NAMES, q + 0.01, np.zeros(6), now_ns=2_000_000, answer=False)
    newer = loop.on_tick(2_050_000, every=True)
    assert not np.array_equal(newer.tau, first.tau)


def test_a_fresh_reference_is_judged_against_its_arrival_not_the_last_state(
    puma: RobotModel,
) -> None:
    """A starved loop whose last state arrived 1.8 s ago still takes a reference stamped now:
    "ahead" is measured from the sample's own arrival on the node's clock."""
    loop = _loop(puma, lockstep=False)
    loop.on_state(1_000_000, NAMES, np.full(6, 0.2), np.zeros(6), now_ns=1_000_000)
    now = 1_801_000_000
    r = np.zeros(3) + 0.3
    loop.on_reference(now, r, np.zeros(3), np.zeros(3), now_ns=now)
    loop.on_disturbance(now, np.zeros(3), now_ns=now)
    assert loop.counts["implausible"] == 0 and len(loop.refs) == 1 and len(loop.omegas) == 1
    # Without the arrival clock the same samples are judged against the state's: ahead.
    loop.on_reference(now + 1_000_000, r, np.zeros(3), np.zeros(3))
    assert loop.counts["implausible"] == 1


def test_realtime_stepper_brakes_by_default_once_the_command_is_stale() -> None:
    """The default, as real arms do on loss of command: the posture is held (θ̇ = 0), the
    actuators apply nothing — the arm neither falls nor coasts."""
    st = _stepper(False, steps=100, stale_command="brake")
    st.on_command([0.5, 0, 0, 0])
    for _ in range(3):
        st.on_tick()
    assert np.any(st.plant.v != 0)
    q_held = st.plant.q.copy()
    for _ in range(50):
        assert st.on_tick() is Step.STEPPED
        np.testing.assert_array_equal(st.plant.q, q_held)
        np.testing.assert_array_equal(st.plant.v, np.zeros(4))
        np.testing.assert_array_equal(st.applied, np.zeros(4))
    assert st.braked == 50
    st.on_command([0.1, 0, 0, 0])  # a fresh command releases the brakes
    st.on_tick()
    assert np.any(st.plant.v != 0) and st.braked == 50


def _blending_loop(puma: RobotModel) -> tuple[ControlLoop, np.ndarray]:
    """Real-time, stale after 5 ms, blended over 20 ms, back to control after 5 fresh states."""
    loop = ControlLoop(
        Controller(puma, ControllerConfig.from_params(puma, {})),
        lockstep=False,
        state_timeout_ns=5_000_000,
        reference_timeout_ns=50_000_000,
        await_omega=False,
        diagnostics_window_ns=10**9,
        blend_s=0.02,
        resume_ticks=5,
        monotonic_ns=_no_time,
    )
    return loop, np.array([0.3, 0.5, -0.4, 0.2, 0.3, 0.1])


def test_entering_and_leaving_the_safe_command_is_blended_with_hysteresis(puma: RobotModel) -> None:
    """Real-time: a lost state stream ramps the torque to the safe command over blend_s (no
    step), one fresh state does not switch back, resume_ticks in a row ramp it back out."""
    loop, q = _blending_loop(puma)
    r = puma.forward_kinematics(q)
    t = 0
    taus = []

    def tick(fresh: bool) -> Command:
        """One period: a state answered at once, or the silent stream's deadline."""
        nonlocal t
        if fresh:
            t += 1_000_000
            loop.on_reference(t, r + 0.05, np.zeros(3), np.zeros(3))
            (cmd,) = loop.on_state(t, NAMES, q, np.zeros(6), now_ns=t)
        else:
            t += 1_000_000
            cmd = _tick(loop, t)
        taus.append(cmd.tau)
        return cmd

    for _ in range(20):
        assert not tick(True).safe
    tau_ctrl = taus[-1]
    safe = loop.controller.safe_torque(q, np.zeros(6))
    assert np.max(np.abs(tau_ctrl - safe)) > 1.0  # a real jump to smooth out
    for _ in range(40):  # the stream stops: stale after 5 ms, then 20 ms of blending
        tick(False)
    np.testing.assert_allclose(taus[-1], safe, atol=1e-12)
    jumps = np.max(np.abs(np.diff(np.array(taus), axis=0)), axis=1)
    assert jumps.max() <= np.max(np.abs(tau_ctrl - safe)) / 20 + 1e-9  # 20 steps of 1 ms
    assert loop.counts["safe_episodes"] == 1
    n = len(taus)
    tick(True)  # one fresh state: still (all but) the safe command
    np.testing.assert_allclose(taus[-1], safe, atol=1e-9)
    tick(False)
    for _ in range(60):
        tick(True)
    assert loop.counts["safe_episodes"] == 1
    later = np.max(np.abs(np.diff(np.array(taus[n:]), axis=0)), axis=1)
    assert later.max() <= np.max(np.abs(tau_ctrl - safe)) / 20 + 1.0
    assert not np.allclose(taus[-1], safe)  # back to control
    for tau in taus:
        assert np.all(np.abs(tau) <= 40.0)


def test_a_short_gap_with_a_changed_control_law_is_no_torque_step(puma: RobotModel) -> None:
    """A stale spell shorter than blend_s, after which the control torque is far from the
    one before the gap (here the reference moved): every command differs from the previous
    one by the ramp's share, not by the control law's whole change. (Ramping from the last
    control torque instead stepped by (1 − a)·|τ_after − τ_before| at the first fresh state.)"""
    loop, q = _blending_loop(puma)
    r = puma.forward_kinematics(q)
    t = 0
    taus = []

    def tick(ref: np.ndarray | None) -> Command:
        nonlocal t
        t += 1_000_000
        if ref is None:
            cmd = _tick(loop, t)
        else:
            loop.on_reference(t, ref, np.zeros(3), np.zeros(3))
            (cmd,) = loop.on_state(t, NAMES, q, np.zeros(6), now_ns=t)
        taus.append(cmd.tau)
        return cmd

    for _ in range(20):
        tick(r + 0.05)
    tau_before = taus[-1]
    for _ in range(7):  # stale after 5 ms: two commands into the blend
        tick(None)
    assert loop.counts["safe_episodes"] == 1
    for _ in range(60):
        tick(r - 0.05)
    tau_after = taus[-1]
    change = np.max(np.abs(tau_after - tau_before))
    assert change > 5.0  # the premise: a large change of the control law across the gap
    safe = loop.controller.safe_torque(q, np.zeros(6))
    spread = change + np.max(np.abs(safe - tau_after))
    jumps = np.max(np.abs(np.diff(np.array(taus[20:]), axis=0)), axis=1)
    assert jumps.max() <= spread / 20 + 0.5, jumps.max()
    assert not loop._in_safe and loop._ramp_from is None  # back to plain control


def test_the_plant_refuses_an_absurd_but_finite_torque_and_keeps_its_state() -> None:
    """A corrupted command (1e308 N·m, a bit flip in an exponent) would overflow the
    simulation: it is refused like a NaN, counted, and the state is untouched."""
    st = _stepper(True)
    st.published()
    with pytest.raises(PlantError, match="beyond 10000 × its effort limit"):
        st.on_command([1e308, 0, 0, 0])
    assert st.ignored == 1 and st.k == 0 and np.all(np.isfinite(st.plant.q))
    assert st.on_command([150.0, 0, 0, 0]) is Step.STEPPED  # 75× the limit: a baseline's command


# -- references as a horizon of knots (real-time) ----------------------------------------------


@pytest.mark.parametrize("name", ["butterfly", "circle", "triangle"])
def test_a_horizon_of_1ms_knots_gives_the_papers_paths_to_1e_9_m_between_knots(name: str) -> None:
    """Quintic Hermite from r, ṙ, r̈ at 1 ms knots, over the whole path (20 s), at the
    middle of every interval and at random points: r_d within 1e-9 m of the path (and ṙ_d,
    r̈_d close); at a knot itself the knot's r_d exactly (the controller takes the
    knot's own sample there: next test)."""
    path = make_path(name)
    h = 1e-3
    ts = np.arange(20_001) * h
    r, rd, rdd = path.sample(ts)
    rng = np.random.default_rng(1)
    for frac in (np.full((ts.size - 1, 1), 0.5), rng.uniform(0, 1, (ts.size - 1, 1))):
        dt = frac * h
        got = hermite_reference(h, (r[:-1], rd[:-1], rdd[:-1]), (r[1:], rd[1:], rdd[1:]), dt)
        want = path.sample(ts[:-1] + dt[:, 0])
        assert np.max(np.linalg.norm(got[0] - want[0], axis=1)) <= 1e-9
        assert np.max(np.abs(got[1] - want[1])) <= 1e-9
        assert np.max(np.abs(got[2] - want[2])) <= 1e-8
    at = hermite_reference(h, (r[:-1], rd[:-1], rdd[:-1]), (r[1:], rd[1:], rdd[1:]), 0.0)
    np.testing.assert_array_equal(at[0], r[:-1])


def test_the_controller_evaluates_a_horizon_at_each_states_stamp(puma: RobotModel) -> None:
    """Knots 1 ms apart in one message: a state on a knot gets that knot exactly, a state
    between two knots the Hermite value (within 1e-9 m of the path)."""
    loop, _twin, q = _streaming_loop(puma)
    path = make_path("butterfly")
    stamps = np.arange(21) * 1_000_000
    r, rd, rdd = path.sample(stamps * 1e-9)
    assert loop.on_references(list(stamps), r, rd, rdd) == []
    assert len(loop.refs) == 21
    for t in (3_000_000, 3_600_000, 7_250_000):
        (cmd,) = loop.on_state(t, NAMES, q, np.zeros(6), now_ns=t)
        rec = parse_state_record(loop.packer.layout, cmd.record)
        k, off = divmod(t, 1_000_000)
        if off == 0:
            np.testing.assert_array_equal(rec["r_d"], r[k])
        else:
            assert np.linalg.norm(rec["r_d"] - path(t * 1e-9).r) <= 1e-9


def test_an_implausible_knot_drops_the_whole_horizon(puma: RobotModel) -> None:
    loop, _twin, _q = _streaming_loop(puma)
    r = np.full((5, 3), 0.3)
    r[3] = 1e308
    loop.on_references([0, 1, 2, 3, 4], r, np.zeros((5, 3)), np.zeros((5, 3)))
    loop.on_references([0, 1], np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)))
    assert len(loop.refs) == 0 and loop.counts["dropped_samples"] == 2


def test_timing_summary_matches_the_exact_statistics_to_a_microsecond() -> None:
    """The histogram summary (constant cost however long the run) against numpy on the raw
    periods: percentiles within 1 µs, counts and maxima exact, a value beyond the histogram
    reported as the exact maximum."""
    rng = np.random.default_rng(5)
    per = np.concatenate(
        [rng.normal(1e6, 8e4, 5000), rng.uniform(1.5e6, 9e6, 60), [35e6, 120e6]]
    ).astype(np.int64)
    rng.shuffle(per)
    timing = Timing(1e-3)
    t = np.concatenate([[0], np.cumsum(per)])
    for x in t:
        timing.tick(int(x))
    lat = rng.gamma(4.0, 40_000.0, 3000).astype(np.int64)
    for x in lat:
        timing.latency(int(x))
    s = timing.summary()
    us = per / 1e3
    assert s["periods"] == str(per.size)
    assert s["missed_deadlines"] == str(int(np.count_nonzero(per > 1.5e6)))
    assert float(s["period_max_us"]) == round(us.max(), 1)
    for key, q in (("period_p50_us", 50), ("period_p99_us", 99)):
        assert abs(float(s[key]) - np.percentile(us, q, method="inverted_cdf")) <= 1.0
    dev = np.abs(us - 1000.0)
    assert (
        abs(float(s["period_jitter_p99_us"]) - np.percentile(dev, 99, method="inverted_cdf")) <= 1.0
    )
    assert abs(float(s["timer_rate_hz"]) - per.size / (per.sum() * 1e-9)) < 1e-2
    for key, q in (("latency_p50_us", 50), ("latency_p99_us", 99)):
        assert abs(float(s[key]) - np.percentile(lat / 1e3, q, method="inverted_cdf")) <= 1.0
    big = Timing(1e-3)
    for x in (0, 50_000_000, 100_000_000):  # both periods beyond the 20 ms histogram
        big.tick(x)
    assert big.summary()["period_p50_us"] == "50000.0"
