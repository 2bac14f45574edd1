"""README's "On a real arm" recipe, run exactly as written, against an arm stand-in that shares
no code with this project (tests/arm_standin.py: plain cyclonedds, its own IDL types).

The command lines are parsed out of README.md's code block and run by bash in the project's
root with a fresh shell's environment; only the placeholders are substituted (the params file,
the URDF, the tip frame, the joint list, the command topic). The
stand-in publishes ``/joint_states`` as joint_state_broadcaster does (hardware order, an extra
joint with NaN velocity and effort, wall-clock stamps) and reads the commands as
JointGroupEffortController does. What is checked against the stand-in's own knowledge and an
independent model of the URDF (parsed here with xml.etree; rigid-body terms from the URDF's
inertials, rotor inertia from the sidecar):

- commands arrive, roughly one per control period, each of length n, finite, inside the
  URDF's effort limits, with the documented layout;
- ``data[i]`` is the torque of ``joints[i]`` (the controller's ``joints`` parameter, given in an
  order that is neither the URDF's nor the hardware's): every command is either the τ of a
  state record whose q is the held posture in that order and whose τ = M(q) θ̈ + g(q) holds in
  that order, or the safe command g(q) (or zero, before any state);
- the records act on states the stand-in sent (their wall-clock stamps) and on the tip frame
  the recipe names.
"""

import math
import os
import re
import shlex
import signal
import subprocess
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml
from arm_standin import ArmStandin, Float64MultiArray

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "robot_model" / "urdf" / "puma560.urdf"
SIDECAR = URDF.with_suffix(".yaml")
SCENARIO = ROOT / "scenarios" / "puma_butterfly.yaml"
TIP = "tool"
#: The controller's joint order: neither the URDF's (joint1..joint6) nor the hardware's.
CONTROLLER_JOINTS = ["joint4", "joint2", "joint6", "joint1", "joint5", "joint3"]
#: The hardware's order, as its joint_state_broadcaster reports it, with a joint not controlled
#: (a gripper with a position interface only: NaN velocity and effort).
HARDWARE_JOINTS = [
    "joint3",
    "joint5",
    "gripper_finger_joint",
    "joint1",
    "joint6",
    "joint2",
    "joint4",
]
#: Offsets of the held posture from the scenario's initial one [rad], distinct per joint.
OFFSETS = {
    "joint1": 0.05,
    "joint2": -0.1,
    "joint3": 0.15,
    "joint4": -0.2,
    "joint5": 0.25,
    "joint6": -0.3,
    "gripper_finger_joint": 0.02,
}
COMMAND_TOPIC = "/arm_standin_effort_controller/commands"
#: Placeholder of README's recipe → what this test runs.
PLACEHOLDERS = (
    "my_task.yaml",
    "my_arm.urdf",
    "tool0",
    "[j1,j2,j3,j4,j5,j6,j7]",
    "/my_effort_controller/commands",
)
WINDOW_COMMANDS = 3000  # counted after the first command
WINDOW_TIMEOUT_S = 30.0  # i.e. at least 100 commands/s: a broad band around 1 kHz
START_TIMEOUT_S = 120.0


# -- README ----------------------------------------------------------------------------------
def readme_recipe() -> list[str]:
    """The shell command lines of README.md's "On a real arm" code block (continuations joined)."""
    text = (ROOT / "README.md").read_text()
    at = text.find("**On a real arm**")
    assert at >= 0, "README.md has no 'On a real arm' section"
    m = re.compile(r"```bash\n(.*?)```", re.DOTALL).search(text, at)
    assert m is not None, "README.md's 'On a real arm' section has no bash block"
    lines: list[str] = []
    for line in m.group(1).replace("\\\n", " ").splitlines():
        code = line.split("  #", 1)[0].strip()  # trailing comments
        if code and not code.startswith("#"):
            lines.append(code)
    return lines


def substitute(line: str, values: dict[str, str]) -> str:
    """One recipe line with its placeholders replaced (each by a shell-quoted value)."""
    for key, value in values.items():
        line = line.replace(key, value)
    return line


def fresh_shell_env() -> dict[str, str]:
    """What a user's fresh shell has: no virtualenv, no project variables; only the DDS
    settings that keep this test on loopback and on its own domain (tests/conftest.py)."""
    keep = (
        "HOME",
        "LANG",
        "LC_ALL",
        "TMPDIR",
        "USER",
        "CYCLONEDDS_URI",
        "ROS_DOMAIN_ID",
        "ROS_AUTOMATIC_DISCOVERY_RANGE",
    )
    env = {k: os.environ[k] for k in keep if k in os.environ}
    env["PATH"] = "/usr/local/bin:/usr/bin:/bin"
    return env


# -- an independent model of the URDF --------------------------------------------------------
def _vec(text: str | None, default: str = "0 0 0") -> np.ndarray:
    return np.array([float(x) for x in (text or default).split()])


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


class UrdfModel:
    """Serial-chain kinematics, joint-space inertia M(q) and gravity torque g(q) of a URDF
    (revolute and fixed joints), with joint vectors in a given joint order. SI units."""

    def __init__(
        self, urdf: Path, joints: list[str], armature: dict[str, float], gravity: np.ndarray
    ) -> None:
        root = ET.parse(urdf).getroot()
        self.joints = list(joints)
        self.gravity = np.asarray(gravity, dtype=float)
        self.armature = np.array([float(armature.get(j, 0.0)) for j in self.joints])
        self.parent_joint: dict[str, ET.Element] = {}
        self.limits: dict[str, float] = {}
        for j in root.findall("joint"):
            self.parent_joint[j.find("child").get("link")] = j
            lim = j.find("limit")
            if lim is not None:
                self.limits[j.get("name")] = float(lim.get("effort"))
        self.links: dict[str, tuple[float, np.ndarray, np.ndarray]] = {}
        for link in root.findall("link"):
            inertial = link.find("inertial")
            if inertial is None:
                continue
            origin = inertial.find("origin")
            rc = _rpy(*_vec(origin.get("rpy") if origin is not None else None))
            com = _vec(origin.get("xyz") if origin is not None else None)
            i = inertial.find("inertia")
            g = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            inertia = np.array(
                [
                    [g["ixx"], g["ixy"], g["ixz"]],
                    [g["ixy"], g["iyy"], g["iyz"]],
                    [g["ixz"], g["iyz"], g["izz"]],
                ]
            )
            mass = float(inertial.find("mass").get("value"))
            self.links[link.get("name")] = (mass, com, rc @ inertia @ rc.T)

    def _frames(self, q: dict[str, float]) -> tuple[dict[str, np.ndarray], dict[str, tuple]]:
        """World poses (4×4) of every link and (origin, axis) of every revolute joint."""
        poses: dict[str, np.ndarray] = {}
        axes: dict[str, tuple[np.ndarray, np.ndarray]] = {}

        def pose(link: str) -> np.ndarray:
            if link in poses:
                return poses[link]
            j = self.parent_joint.get(link)
            if j is None:
                poses[link] = np.eye(4)
                return poses[link]
            o = j.find("origin")
            t = np.eye(4)
            t[:3, :3] = _rpy(*_vec(o.get("rpy") if o is not None else None))
            t[:3, 3] = _vec(o.get("xyz") if o is not None else None)
            t = pose(j.find("parent").get("link")) @ t
            if j.get("type") == "revolute":
                axis = _vec(j.find("axis").get("xyz"))
                axes[j.get("name")] = (t[:3, 3].copy(), t[:3, :3] @ axis / np.linalg.norm(axis))
                rot = np.eye(4)
                rot[:3, :3] = _axis_angle(axis, q[j.get("name")])
                t = t @ rot
            poses[link] = t
            return t

        for link in set(self.parent_joint) | set(self.links):
            pose(link)
        return poses, axes

    def _ancestors(self, link: str) -> set[str]:
        out: set[str] = set()
        while link in self.parent_joint:
            j = self.parent_joint[link]
            out.add(j.get("name"))
            link = j.find("parent").get("link")
        return out

    def _jacobians(self, link: str, point: np.ndarray, axes: dict) -> tuple[np.ndarray, np.ndarray]:
        up = self._ancestors(link)
        jv = np.zeros((3, len(self.joints)))
        jw = np.zeros((3, len(self.joints)))
        for c, name in enumerate(self.joints):
            if name in up:
                origin, z = axes[name]
                jv[:, c] = np.cross(z, point - origin)
                jw[:, c] = z
        return jv, jw

    def terms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M(q), g(q)) for q in this model's joint order [rad] → [kg m², N m]."""
        poses, axes = self._frames(dict(zip(self.joints, map(float, q))))
        n = len(self.joints)
        mass_matrix = np.diag(self.armature)
        grav = np.zeros(n)
        for link, (mass, com, inertia) in self.links.items():
            t = poses[link]
            p = t[:3, :3] @ com + t[:3, 3]
            jv, jw = self._jacobians(link, p, axes)
            iw = t[:3, :3] @ inertia @ t[:3, :3].T
            mass_matrix = mass_matrix + mass * jv.T @ jv + jw.T @ iw @ jw
            grav -= mass * jv.T @ self.gravity
        return mass_matrix, grav

    def position(self, q: np.ndarray, frame: str) -> np.ndarray:
        poses, _ = self._frames(dict(zip(self.joints, map(float, q))))
        return poses[frame][:3, 3]


def record_fields(msg: Float64MultiArray) -> dict[str, np.ndarray]:
    """A labelled record (msgs_conventions.md) split by its layout's labels."""
    out: dict[str, np.ndarray] = {}
    data = np.asarray(msg.data, dtype=float)
    at = msg.layout.data_offset
    for d in msg.layout.dim:
        out[d.label] = data[at : at + d.size]
        at += d.size
    return out


# -- the test --------------------------------------------------------------------------------
class Inbox:
    """Samples of one topic with their arrival times, and a condition to wait on."""

    def __init__(self) -> None:
        self.samples: list[tuple[float, Float64MultiArray]] = []
        self.cond = threading.Condition()

    def put(self, msg: Float64MultiArray, t: float) -> None:
        with self.cond:
            self.samples.append((t, msg))
            self.cond.notify_all()

    def wait(self, pred: Callable[[list], bool], timeout: float) -> bool:
        """Wait until ``pred(samples)`` [timeout in s]; re-checked on every sample and at least
        every 0.5 s (the predicate also looks at the recipe's processes)."""
        deadline = time.monotonic() + timeout
        with self.cond:
            while not pred(self.samples):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(min(left, 0.5))
            return True


def write_params(path: Path) -> dict:
    """The user's params file: the scenario's sections for the two nodes of the recipe (a real
    arm has no plant_sim and no disturbance_injector)."""
    scenario = yaml.safe_load(SCENARIO.read_text())
    keep = ("/**", "trajectory_publisher", "rnn_controller")  # also as /**/NODE (any namespace)
    params = {k: v for k, v in scenario.items() if k.removeprefix("/**/") in keep}
    # Blending into and out of the safe command mixes the two; this test checks that every
    # command is exactly a record's τ or the safe one, so it switches without blending
    # (tests/test_control_loop.py tests the blend itself).
    for k, v in params.items():
        if k.removeprefix("/**/") == "rnn_controller":
            v["ros__parameters"]["safe_blend_time"] = 0.0
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return scenario


def node_section(params: dict, node: str) -> dict:
    """The ``ros__parameters`` of ``node`` in a params file (``NODE:`` or ``/**/NODE:``)."""
    for key in (node, f"/**/{node}"):
        if key in params:
            return params[key]["ros__parameters"]
    raise KeyError(f"no section for {node!r} in {list(params)}")


def stop(proc: subprocess.Popen) -> int | None:
    """SIGINT, as Ctrl-C does; the exit code, or None if it had to be killed."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)
        return None


@pytest.mark.integration
def test_readme_real_arm_recipe_drives_a_standin_arm(tmp_path: Path) -> None:
    recipe = readme_recipe()
    joined = "\n".join(recipe)
    for key in PLACEHOLDERS:
        assert key in joined, f"README's real-arm recipe lost its placeholder {key!r}: {recipe}"
    assert len(recipe) == 2, recipe
    assert "trajectory_publisher" in recipe[0] and "rnn_controller" in recipe[1], recipe

    params = tmp_path / "task.yaml"
    scenario = write_params(params)
    initial = dict(
        zip(
            [f"joint{i}" for i in range(1, 7)],
            node_section(scenario, "plant_sim")["initial_position"],
        )
    )
    held = {j: float(initial.get(j, 0.0)) + OFFSETS[j] for j in HARDWARE_JOINTS}
    values = {
        "my_task.yaml": shlex.quote(str(params)),
        "my_arm.urdf": shlex.quote(str(URDF)),
        "tool0": TIP,
        "[j1,j2,j3,j4,j5,j6,j7]": "[" + ",".join(CONTROLLER_JOINTS) + "]",
        "/my_effort_controller/commands": COMMAND_TOPIC,
    }
    lines = [substitute(line, values) for line in recipe]

    side = yaml.safe_load(SIDECAR.read_text())
    model = UrdfModel(
        URDF, CONTROLLER_JOINTS, side.get("armature", {}), np.array(side["gravity"], dtype=float)
    )
    n = len(CONTROLLER_JOINTS)
    q_held = np.array([held[j] for j in CONTROLLER_JOINTS])
    tau_max = np.array([model.limits[j] for j in CONTROLLER_JOINTS])
    _, g_held = model.terms(q_held)

    commands, records = Inbox(), Inbox()
    arm = ArmStandin(
        int(os.environ["ROS_DOMAIN_ID"]),
        held,
        rate_hz=1000.0,
        position_only=["gripper_finger_joint"],
    )
    arm.listen(COMMAND_TOPIC, commands.put)
    arm.listen("/rnn_controller/state", records.put)
    arm.start()
    logs = [tmp_path / f"{Path(shlex.split(line)[0]).name}.log" for line in lines]
    procs: list[subprocess.Popen] = []
    t0 = time.monotonic()

    def tail() -> str:
        return "\n".join(
            f"--- {p.name} (exit {q.poll()}):\n{p.read_text()[-3000:]}" for p, q in zip(logs, procs)
        )

    try:
        for line, log in zip(lines, logs):  # as typed into a shell in the project's root
            with log.open("w") as fh:
                procs.append(
                    subprocess.Popen(
                        ["bash", "-c", "exec " + line],
                        cwd=ROOT,
                        env=fresh_shell_env(),
                        stdout=fh,
                        stderr=subprocess.STDOUT,
                        stdin=subprocess.DEVNULL,
                    )
                )

        def first(samples: list) -> bool:
            return bool(samples) or any(p.poll() is not None for p in procs)

        assert commands.wait(first, START_TIMEOUT_S) and commands.samples, (
            f"no command on {COMMAND_TOPIC} within {START_TIMEOUT_S:g} s\n{tail()}"
        )
        t_first = commands.samples[0][0]
        print(f"\nfirst command {t_first - t0:.2f} s after the recipe's processes started")
        start_count = len(commands.samples)

        def window(samples: list) -> bool:
            return len(samples) >= start_count + WINDOW_COMMANDS or any(
                p.poll() is not None for p in procs
            )

        commands.wait(window, WINDOW_TIMEOUT_S)
        with commands.cond:
            got = commands.samples[start_count : start_count + WINDOW_COMMANDS]
        assert len(got) == WINDOW_COMMANDS, (
            f"{len(got)} commands in {WINDOW_TIMEOUT_S:g} s after the first one\n{tail()}"
        )
        span = got[-1][0] - got[0][0]
        rate = (len(got) - 1) / span
        control_rate = float(scenario["/**"]["ros__parameters"]["control_rate_hz"])
        print(
            f"{len(got)} commands in {span:.2f} s: {rate:.0f} /s (control rate {control_rate:g} Hz)"
        )
        # One per control period: a timer cannot run faster than its period on average.
        assert len(got) - 1 <= 1.1 * control_rate * span + 20, (len(got), span)
        running = [p.poll() is None for p in procs]
        assert all(running), f"a recipe process exited while controlling\n{tail()}"
    finally:
        codes = [stop(p) for p in procs]
        arm.stop()
    assert codes == [0] * len(procs), f"exit codes {codes} after SIGINT\n{tail()}"

    with commands.cond, records.cond:
        cmds = [m for _, m in commands.samples]
        recs = [record_fields(m) for _, m in records.samples]

    # Every command: length n, finite, inside the URDF's effort limits, the documented layout.
    data = np.array([m.data for m in cmds], dtype=float)
    assert data.shape[1:] == (n,), {len(m.data) for m in cmds}
    assert np.all(np.isfinite(data))
    assert np.all(np.abs(data) <= tau_max), np.abs(data).max(axis=0)
    layouts = {
        (tuple((d.label, d.size, d.stride) for d in m.layout.dim), m.layout.data_offset)
        for m in cmds
    }
    assert layouts == {((("joints", n, n),), 0)}, layouts

    # The records: the stand-in's posture in the controller's order, the stamps it sent, the
    # recipe's tip frame, and τ = M(q) θ̈ + g(q) (arm at rest) wherever τ was not clipped.
    # Controlled, not only safe: most commands come from the QP (safe ones have no record).
    assert len(recs) >= len(cmds) // 2, f"{len(recs)} records for {len(cmds)} commands\n{tail()}"
    mass_matrix, _ = model.terms(q_held)
    r_tip = model.position(q_held, TIP)
    # stamp_ns is a float64: stamps since 1970 (~1.8e18 ns) are rounded to 256 ns in it, the
    # same rounding as float() of the stand-in's integer stamp.
    sent = {float(t) for t in arm.stamps}
    unclipped = 0
    for rec in recs:
        np.testing.assert_array_equal(rec["q"], q_held)
        np.testing.assert_array_equal(rec["qd"], np.zeros(n))
        assert rec["stamp_ns"][0] in sent, f"record stamp {rec['stamp_ns'][0]} was never sent"
        np.testing.assert_allclose(rec["r"], r_tip, atol=1e-9)
        if not np.any(rec["active_torque"]):
            unclipped += 1
            np.testing.assert_allclose(
                rec["tau"], mass_matrix @ rec["qdd"] + g_held, rtol=0, atol=1e-6
            )
    assert unclipped >= len(recs) // 2, f"only {unclipped} of {len(recs)} instants unclipped"

    # data[i] ↔ joints[i]: every command is a record's τ, or the safe command (g(q) at rest; zero
    # before any joint state arrived).
    taus = {tuple(rec["tau"]) for rec in recs}
    safe = [g_held, np.zeros(n)]
    stray = [
        row
        for row in data
        if tuple(row) not in taus and not any(np.allclose(row, s, rtol=0, atol=1e-9) for s in safe)
    ]
    assert not stray, (
        f"{len(stray)} of {len(data)} commands are neither a record's τ nor safe: {stray[:3]}"
    )
    n_safe = sum(bool(np.allclose(row, g_held, rtol=0, atol=1e-9)) for row in data)
    print(
        f"{len(cmds)} commands, {len(recs)} records ({unclipped} unclipped), "
        f"{sum(tuple(r) in taus for r in data)} commands paired with a record, {n_safe} safe; "
        f"stand-in: {arm.published / arm.running_s:.0f} states/s, longest gap "
        f"{arm.max_gap_s * 1e3:.1f} ms"
    )
