"""Kinematics and dynamics of a fixed-base serial manipulator, from a URDF, via Pinocchio.

Frames and units: the world frame is the URDF root; positions in [m], joint angles in [rad],
velocities in [rad/s], accelerations in [rad/s^2], torques in [Nm]. Task quantities are the
tip frame's *origin* expressed in world axes ("position": x, y, z; "xy": x, y).

Dynamics: ``M(q) a + h(q, v) = tau`` with ``h = c(q, v) + g(q)``; ``M`` includes the
armature (joint-side rotor inertia ``G^2 Jm``), which Pinocchio adds to the diagonal in
``crba``, to ``armature * a`` in ``rnea`` and to the joint-space articulated inertia in ``aba``,
so inverse and forward dynamics stay each other's inverse. No friction is modelled.

A ``RobotModel`` owns one ``pinocchio.Data`` that every call reuses: an instance is not
thread-safe; give each thread its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robot_model.errors import (
    ModelInputError,
    RobotFileError,
    UnknownFrameError,
    UnknownJointError,
    UnknownRobotError,
)
from robot_model.sidecar import Sidecar, load_sidecar, sidecar_path

FloatArray = NDArray[np.float64]

TASKS: dict[str, int] = {"position": 3, "xy": 2}
"""Task types and their dimension m: "position" = (x, y, z), "xy" = planar (x, y)."""

PACKAGED_ROBOTS: tuple[str, ...] = ("puma560", "planar4")
"""URDFs shipped in this package (each with its sidecar YAML)."""


@dataclass(frozen=True)
class ExternalRobot:
    """A robot whose URDF comes from an installed distribution, with this package's defaults.

    Attributes:
        distribution: The installed distribution that holds the URDF (a PyPI name).
        urdf: The URDF's path inside that distribution's install tree.
        tip_frame: Default tip frame.
        joints: The actuated joints, in order; the URDF's other movable joints are locked at
            their neutral position (0 rad / 0 m).
        description: Free text.
    """

    distribution: str
    urdf: str
    tip_frame: str
    joints: tuple[str, ...]
    description: str


EXTERNAL_ROBOTS: dict[str, ExternalRobot] = {
    "panda": ExternalRobot(
        distribution="example-robot-data",
        urdf="cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf",
        tip_frame="panda_hand_tcp",
        joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
        description="Franka Emika Panda (example-robot-data), 7 arm joints; the two finger "
        "joints are locked at 0 m; tip = panda_hand_tcp; no armature, no friction.",
    ),
}
"""Robots loaded from other installed packages: name → where the URDF is and its defaults."""

ROBOT_NAMES: tuple[str, ...] = PACKAGED_ROBOTS + tuple(EXTERNAL_ROBOTS)
"""Names accepted by :meth:`RobotModel.from_name` / :meth:`RobotModel.packaged_urdf`."""

_URDF_DIR = Path(__file__).resolve().parent / "urdf"
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits from the URDF, in the model's joint order.

    Attributes:
        position_lower: Lower position limits [rad], shape (n,).
        position_upper: Upper position limits [rad], shape (n,).
        velocity: Symmetric velocity bounds, |v_i| <= velocity_i [rad/s], shape (n,).
        effort: Symmetric torque bounds, |tau_i| <= effort_i [Nm], shape (n,).
    """

    position_lower: FloatArray
    position_upper: FloatArray
    velocity: FloatArray
    effort: FloatArray


@dataclass(frozen=True)
class ModelTerms:
    """Everything one control instant needs, computed in one pass at a state (q, v).

    Attributes:
        r: Task position of the tip frame origin in the world frame [m], shape (m,).
        J: Task Jacobian, linear part of the tip Jacobian in world-aligned axes, dr/dt = J v
            [m/rad], shape (m, n).
        Jdot_v: dJ/dt v, the tip origin's classical acceleration at zero joint acceleration,
            so that d2r/dt2 = J a + Jdot_v [m/s^2], shape (m,).
        M: Joint-space inertia matrix including armature, symmetric positive definite
            [kg m^2], shape (n, n).
        h: Coriolis, centrifugal and gravity torques c(q, v) + g(q) [Nm], shape (n,).
    """

    r: FloatArray
    J: FloatArray
    Jdot_v: FloatArray
    M: FloatArray
    h: FloatArray


def _names(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names)


def _is_continuous(jm: Any) -> bool:
    """True for Pinocchio's unbounded revolute joints (URDF ``continuous``: nq=2, nv=1)."""
    return bool(jm.nq == 2 and jm.nv == 1 and "RUB" in jm.shortname())


def _external_urdf(name: str, robot: ExternalRobot) -> Path:
    """The installed URDF of an external robot, or RobotFileError naming what to install."""
    from importlib import metadata

    try:
        dist = metadata.distribution(robot.distribution)
    except metadata.PackageNotFoundError:
        msg = (
            f"robot {name!r} needs the {robot.distribution!r} package "
            f"(pip install {robot.distribution})"
        )
        raise RobotFileError(msg) from None
    path = Path(str(dist.locate_file(robot.urdf)))
    if not path.is_file():
        msg = f"robot {name!r}: {robot.distribution} is installed but has no {robot.urdf}"
        raise RobotFileError(msg)
    return path


class RobotModel:
    """A serial manipulator: forward kinematics, task Jacobian and rigid-body dynamics.

    Args:
        urdf_path: URDF file. Its sidecar (same stem, ``.yaml``) is read if present.
        tip_frame: Frame whose origin is the task point (any URDF link or joint name).
        task: "position" for the 3-D position (m = 3) or "xy" for the planar x-y position
            (m = 2), both in the world frame.
        joint_names: The actuated joints and their order in every vector and matrix of this
            class; None means all movable joints in URDF order. Joints left out are locked at
            0 rad.
        armature: Joint-side rotor inertia [kg m^2] added to the diagonal of M. None: from
            the sidecar if there is one, else zero; True: from the sidecar (required);
            False: zero; a sequence: one value >= 0 per actuated joint.
        gravity: Gravity acceleration in the world frame [m/s^2], shape (3,). None: from the
            sidecar if it says, else Pinocchio's (0, 0, -9.81).

    Raises:
        RobotFileError: The URDF or sidecar is missing or invalid, or the URDF has joints
            this class cannot handle (supported: revolute, prismatic and continuous joints;
            a continuous joint is one angle [rad] here, Pinocchio's (cos, sin) inside).
        UnknownFrameError: ``tip_frame`` is not a frame of the model.
        UnknownJointError: A name of ``joint_names`` (or of the sidecar armature) is not a
            movable joint of the URDF.
        ModelInputError: ``task``, ``joint_names``, ``armature`` or ``gravity`` is invalid.
    """

    known_tasks: ClassVar[tuple[str, ...]] = tuple(TASKS)

    def __init__(
        self,
        urdf_path: str | Path,
        *,
        tip_frame: str,
        task: str = "position",
        joint_names: Sequence[str] | None = None,
        armature: bool | Sequence[float] | None = None,
        gravity: Sequence[float] | None = None,
    ) -> None:
        self.urdf_path: Path = Path(urdf_path)
        if task not in TASKS:
            msg = f"task: unknown task type {task!r}; valid types are {_names(list(TASKS))}"
            raise ModelInputError(msg)
        self.task: str = task
        self.m: int = TASKS[task]

        full = self._load_urdf(self.urdf_path)
        self.sidecar: Sidecar | None = load_sidecar(self.urdf_path)
        movable = tuple(full.names[j] for j in range(1, full.njoints))
        for j in range(1, full.njoints):
            jm = full.joints[j]
            if jm.nv != 1 or not (jm.nq == 1 or _is_continuous(jm)):
                msg = (
                    f"{self.urdf_path}: joint {full.names[j]!r} ({jm.shortname()}) has "
                    f"nq={jm.nq}, nv={jm.nv}; only 1-DoF joints (revolute, prismatic, "
                    "continuous) are supported"
                )
                raise RobotFileError(msg)

        selected = self._select_joints(movable, joint_names)
        locked = [full.getJointId(name) for name in movable if name not in selected]
        # Locked joints sit at the neutral configuration: 0 rad / 0 m, and (cos, sin) = (1, 0)
        # for a continuous joint.
        model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
        self.joint_names: tuple[str, ...] = selected
        self.n: int = len(selected)

        # Pinocchio keeps URDF order; perm[k] is the Pinocchio index of user joint k.
        pin_order = [model.names[j] for j in range(1, model.njoints)]
        perm = np.array([pin_order.index(name) for name in selected], dtype=np.intp)
        identity = bool(np.array_equal(perm, np.arange(self.n)))
        self._perm: NDArray[np.intp] | None = None if identity else perm
        self._inv_perm: NDArray[np.intp] | None = None if identity else np.argsort(perm)
        # Configuration space (nq) vs velocity space (nv = n): each joint's first q index, and
        # which joints (Pinocchio order) are continuous, stored as (cos, sin) in q.
        self._idx_q: NDArray[np.intp] = np.array(
            [model.joints[j].idx_q for j in range(1, model.njoints)], dtype=np.intp
        )
        cont = np.array([_is_continuous(model.joints[j]) for j in range(1, model.njoints)])
        self._continuous: NDArray[np.intp] | None = np.flatnonzero(cont) if cont.any() else None
        self.continuous_joints: tuple[str, ...] = tuple(
            name for k, name in enumerate(pin_order) if cont[k]
        )

        if not model.existFrame(tip_frame):
            frames = [f.name for f in model.frames if f.name != "universe"]
            msg = (
                f"{self.urdf_path}: unknown tip frame {tip_frame!r}; "
                f"valid frames are {_names(frames)}"
            )
            raise UnknownFrameError(msg)
        self.tip_frame: str = tip_frame
        self._frame_id: int = model.getFrameId(tip_frame)

        self.armature: FloatArray = self._resolve_armature(armature, movable)
        model.armature = self._to_pin(self.armature)
        self.gravity: FloatArray = self._resolve_gravity(gravity)
        model.gravity.linear = self.gravity

        self._model: pin.Model = model
        self._data: pin.Data = model.createData()
        self._pin_keep: tuple[Any, ...] = ()  # see pin_terms
        self._zero_a: FloatArray = np.zeros(self.n)
        self._tril = np.tril_indices(self.n, -1)

        lower = np.array(model.lowerPositionLimit, dtype=np.float64)[self._idx_q]
        upper = np.array(model.upperPositionLimit, dtype=np.float64)[self._idx_q]
        if self._continuous is not None:  # no angle limit; Pinocchio's are on cos and sin
            lower[self._continuous] = -np.inf
            upper[self._continuous] = np.inf
        self.limits: JointLimits = JointLimits(
            position_lower=self._from_pin(lower),
            position_upper=self._from_pin(upper),
            velocity=self._from_pin(np.array(model.velocityLimit, dtype=np.float64)),
            effort=self._from_pin(np.array(model.effortLimit, dtype=np.float64)),
        )
        for arr in (*vars(self.limits).values(), self.armature, self.gravity):
            arr.setflags(write=False)

    # --- construction helpers -------------------------------------------------------------
    @staticmethod
    def packaged_urdf(name: str) -> Path:
        """Return the path of a packaged URDF, or of an external robot's installed URDF.

        Args:
            name: One of :data:`ROBOT_NAMES` ("puma560", "planar4", "panda").

        Raises:
            UnknownRobotError: ``name`` is not a known robot (never mapped to another one).
            RobotFileError: An external robot's distribution is not installed.
        """
        if name in EXTERNAL_ROBOTS:
            return _external_urdf(name, EXTERNAL_ROBOTS[name])
        if name not in PACKAGED_ROBOTS:
            msg = f"unknown robot {name!r}; packaged robots are {_names(ROBOT_NAMES)}"
            raise UnknownRobotError(msg)
        return _URDF_DIR / f"{name}.urdf"

    @classmethod
    def from_name(cls, name: str, **overrides: Any) -> RobotModel:
        """Load a packaged robot with the defaults of its sidecar (tip frame, task, armature).

        Args:
            name: One of :data:`ROBOT_NAMES`.
            **overrides: Keyword arguments of :class:`RobotModel` that replace the defaults,
                e.g. ``armature=False`` or ``joint_names=[...]``.

        Raises:
            UnknownRobotError: ``name`` is not a known robot.
            RobotFileError: An external robot's distribution is not installed.
        """
        path = cls.packaged_urdf(name)
        sidecar = load_sidecar(path)
        kwargs: dict[str, Any] = {}
        if name in EXTERNAL_ROBOTS:
            kwargs["tip_frame"] = EXTERNAL_ROBOTS[name].tip_frame
            kwargs["joint_names"] = list(EXTERNAL_ROBOTS[name].joints)
        if sidecar is not None:
            if sidecar.tip_frame is not None:
                kwargs["tip_frame"] = sidecar.tip_frame
            if sidecar.task is not None:
                kwargs["task"] = sidecar.task
        kwargs.update(overrides)
        return cls(path, **kwargs)

    @staticmethod
    def _load_urdf(path: Path) -> pin.Model:
        if not path.is_file():
            msg = f"{path}: URDF file not found"
            raise RobotFileError(msg)
        try:
            return pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            msg = f"{path}: cannot parse the URDF: {exc}"
            raise RobotFileError(msg) from exc

    def _select_joints(
        self, movable: tuple[str, ...], joint_names: Sequence[str] | None
    ) -> tuple[str, ...]:
        if joint_names is None:
            return movable
        if isinstance(joint_names, str):
            msg = f"joint_names: expected a sequence of joint names, got the string {joint_names!r}"
            raise ModelInputError(msg)
        selected = tuple(joint_names)
        for name in selected:
            if name not in movable:
                msg = (
                    f"{self.urdf_path}: unknown joint {name!r} in joint_names; "
                    f"movable joints are {_names(movable)}"
                )
                raise UnknownJointError(msg)
        if len(set(selected)) != len(selected) or not selected:
            msg = f"joint_names: expected distinct names, at least one, got {list(selected)}"
            raise ModelInputError(msg)
        return selected

    def _resolve_armature(
        self, armature: bool | Sequence[float] | None, movable: tuple[str, ...]
    ) -> FloatArray:
        if armature is False:
            return np.zeros(self.n)
        if armature is None or armature is True:
            if self.sidecar is None:
                if armature is True:
                    msg = (
                        f"armature=True but {self.urdf_path} has no sidecar "
                        f"{sidecar_path(self.urdf_path)} to read it from"
                    )
                    raise RobotFileError(msg)
                return np.zeros(self.n)
            for name in self.sidecar.armature:
                if name not in movable:
                    msg = (
                        f"{self.sidecar.path}: armature names unknown joint {name!r}; "
                        f"movable joints are {_names(movable)}"
                    )
                    raise UnknownJointError(msg)
            return np.array([self.sidecar.armature.get(n, 0.0) for n in self.joint_names])
        values = self._vector("armature", armature)
        if np.any(values < 0.0):
            msg = f"armature: expected values >= 0 [kg m^2], got {values.tolist()}"
            raise ModelInputError(msg)
        return values.copy()

    def _resolve_gravity(self, gravity: Sequence[float] | None) -> FloatArray:
        if gravity is None:
            if self.sidecar is not None and self.sidecar.gravity is not None:
                return np.array(self.sidecar.gravity, dtype=np.float64)
            return np.array(pin.Model().gravity.linear, dtype=np.float64)
        return self._vector("gravity", gravity, size=3).copy()

    # --- input hygiene and joint order --------------------------------------------------------
    def _vector(self, name: str, x: ArrayLike, size: int | None = None) -> FloatArray:
        """Return ``x`` as a finite float64 vector of shape (size,) (default n), or raise."""
        expected = self.n if size is None else size
        try:
            arr = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            msg = f"{name}: expected a float vector of shape ({expected},), got {x!r}"
            raise ModelInputError(msg) from exc
        if arr.shape != (expected,):
            msg = f"{name}: expected shape ({expected},), got shape {arr.shape}"
            raise ModelInputError(msg)
        # A finite sum proves every entry finite (NaN and inf propagate); only on a non-finite
        # sum (or an overflow) look at the entries.
        if not math.isfinite(arr.sum()):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                msg = (
                    f"{name}: expected finite values, got {arr[bad].tolist()} "
                    f"at indices {bad.tolist()}"
                )
                raise ModelInputError(msg)
        return arr

    def _to_pin(self, x: FloatArray) -> FloatArray:
        """Reorder a joint vector from this model's order into Pinocchio's."""
        return x if self._inv_perm is None else x[self._inv_perm]

    def _q_to_pin(self, q: FloatArray) -> FloatArray:
        """Joint angles (n,) [rad or m] in this model's order → Pinocchio's configuration (nq,).

        A continuous joint's angle becomes its (cos, sin); every other joint is one entry.
        """
        qp = self._to_pin(q)
        if self._continuous is None:
            return qp
        out = np.empty(self._model.nq)
        out[self._idx_q] = qp
        c = self._continuous
        out[self._idx_q[c]] = np.cos(qp[c])
        out[self._idx_q[c] + 1] = np.sin(qp[c])
        return out

    def _from_pin(self, x: FloatArray) -> FloatArray:
        """Reorder a joint vector from Pinocchio's order into this model's."""
        return x if self._perm is None else x[self._perm]

    def _matrix_from_pin(self, mat: FloatArray) -> FloatArray:
        return mat if self._perm is None else mat[np.ix_(self._perm, self._perm)]

    # --- public properties ------------------------------------------------------------------
    @property
    def task_dim(self) -> int:
        """Task dimension m (alias of ``m``)."""
        return self.m

    @property
    def description(self) -> str:
        """Free-text description from the sidecar ("" without one)."""
        return "" if self.sidecar is None else self.sidecar.description

    @property
    def pin_model(self) -> pin.Model:
        """The (reduced) Pinocchio model in Pinocchio's joint order. Do not modify it."""
        return self._model

    def __repr__(self) -> str:
        return (
            f"RobotModel({str(self.urdf_path)!r}, tip_frame={self.tip_frame!r}, "
            f"task={self.task!r}, joint_names={list(self.joint_names)})"
        )

    # --- kinematics ---------------------------------------------------------------------------
    def _tip_kinematics(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """r, J, Jdot_v of the tip after forwardKinematics(q, v, 0) and joint Jacobians."""
        model, data, fid, m = self._model, self._data, self._frame_id, self.m
        r = np.array(pin.updateFramePlacement(model, data, fid).translation[:m])
        J = pin.getFrameJacobian(model, data, fid, _LWA)[:m]
        if self._perm is not None:
            J = J[:, self._perm]
        jdot_v = np.array(pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear[:m])
        return r, np.ascontiguousarray(J), jdot_v

    def forward_kinematics(self, q: ArrayLike) -> FloatArray:
        """Task position of the tip frame origin in the world frame.

        Args:
            q: Joint positions [rad], shape (n,).

        Returns:
            r [m], shape (m,).
        """
        qp = self._q_to_pin(self._vector("q", q))
        pin.forwardKinematics(self._model, self._data, qp)
        placement = pin.updateFramePlacement(self._model, self._data, self._frame_id)
        return np.array(placement.translation[: self.m])

    def kinematics(self, q: ArrayLike, v: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Task position, Jacobian and velocity-product acceleration of the tip.

        Args:
            q: Joint positions [rad], shape (n,).
            v: Joint velocities [rad/s], shape (n,).

        Returns:
            ``(r, J, Jdot_v)``: r [m] (m,), J [m/rad] (m, n) with dr/dt = J v, and
            Jdot_v = dJ/dt v [m/s^2] (m,), all in world axes.
        """
        qp = self._q_to_pin(self._vector("q", q))
        vp = self._to_pin(self._vector("v", v))
        pin.forwardKinematics(self._model, self._data, qp, vp, self._zero_a)
        pin.computeJointJacobians(self._model, self._data)
        return self._tip_kinematics()

    # --- dynamics -----------------------------------------------------------------------------
    def _mass_matrix(self, qp: FloatArray) -> FloatArray:
        M = np.array(pin.crba(self._model, self._data, qp))
        # crba fills the upper triangle; mirror it so M is exactly symmetric.
        M[self._tril] = M.T[self._tril]
        return self._matrix_from_pin(M)

    def dynamics(self, q: ArrayLike, v: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Joint-space inertia and bias torques.

        Args:
            q: Joint positions [rad], shape (n,).
            v: Joint velocities [rad/s], shape (n,).

        Returns:
            ``(M, h)``: M [kg m^2] (n, n), symmetric, armature included; h = c(q, v) + g(q)
            [Nm] (n,).
        """
        qp = self._q_to_pin(self._vector("q", q))
        vp = self._to_pin(self._vector("v", v))
        M = self._mass_matrix(qp)
        h = self._from_pin(np.array(pin.nonLinearEffects(self._model, self._data, qp, vp)))
        return M, h

    def terms(self, q: ArrayLike, v: ArrayLike) -> ModelTerms:
        """All model terms of one control instant (the fast path).

        One ``forwardKinematics`` with zero acceleration, ``computeJointJacobians``,
        ``crba`` (symmetrised) and ``nonLinearEffects`` on the shared ``pinocchio.Data``.

        Args:
            q: Joint positions [rad], shape (n,).
            v: Joint velocities [rad/s], shape (n,).

        Returns:
            The :class:`ModelTerms` at (q, v); its arrays are fresh copies.
        """
        qp = self._q_to_pin(self._vector("q", q))
        vp = self._to_pin(self._vector("v", v))
        model, data = self._model, self._data
        pin.forwardKinematics(model, data, qp, vp, self._zero_a)
        pin.computeJointJacobians(model, data)
        r, J, jdot_v = self._tip_kinematics()
        M = self._mass_matrix(qp)
        h = self._from_pin(np.array(pin.nonLinearEffects(model, data, qp, vp)))
        return ModelTerms(r=r, J=J, Jdot_v=jdot_v, M=M, h=h)

    @property
    def pin_order(self) -> NDArray[np.intp]:
        """perm[k] = Pinocchio's index of this model's joint k (see :meth:`pin_terms`)."""
        return np.arange(self.n, dtype=np.intp) if self._perm is None else self._perm.copy()

    def pin_terms(
        self, q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The Pinocchio outputs that :meth:`terms` is made of, unchecked and uncopied.

        For a compiled caller that checked ``q`` and ``v`` itself (finite float64 vectors of
        shape (n,)) and reads the result before the next call on this model. The same
        Pinocchio calls in the same order as :meth:`terms`, so the values are the same bit
        for bit.

        Returns:
            ``(r, J, Jdot_v, M, h)`` in Pinocchio's joint order (:attr:`pin_order`): the tip
            position (3,) [m], the frame Jacobian (6, n) in world-aligned axes (linear rows
            first), the classical tip acceleration (3,) [m/s^2], the inertia whose upper
            triangle is valid (n, n) and c + g (n,) [Nm].
        """
        qp = self._q_to_pin(q)
        vp = self._to_pin(v)
        model, data, fid = self._model, self._data, self._frame_id
        pin.forwardKinematics(model, data, qp, vp, self._zero_a)
        pin.computeJointJacobians(model, data)
        placement = pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, _LWA)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA)
        M = pin.crba(model, data, qp)
        h = pin.nonLinearEffects(model, data, qp, vp)
        # .translation and .linear are views into these objects (no owner reference kept by
        # the arrays): hold the objects until the next call.
        self._pin_keep = (placement, acc)
        return placement.translation, J, acc.linear, M, h

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Joint torques that produce acceleration ``a``: tau = M(q) a + h(q, v).

        Args:
            q: Joint positions [rad], shape (n,).
            v: Joint velocities [rad/s], shape (n,).
            a: Joint accelerations [rad/s^2], shape (n,).

        Returns:
            tau [Nm], shape (n,), armature torque ``armature * a`` included (``pin.rnea``).
        """
        qp = self._q_to_pin(self._vector("q", q))
        vp = self._to_pin(self._vector("v", v))
        ap = self._to_pin(self._vector("a", a))
        return self._from_pin(np.array(pin.rnea(self._model, self._data, qp, vp, ap)))

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint accelerations under torques ``tau``: a = M(q)^-1 (tau - h(q, v)).

        Args:
            q: Joint positions [rad], shape (n,).
            v: Joint velocities [rad/s], shape (n,).
            tau: Joint torques [Nm], shape (n,).

        Returns:
            a [rad/s^2], shape (n,) (``pin.aba``, armature included; the inverse of
            :meth:`inverse_dynamics`).
        """
        qp = self._q_to_pin(self._vector("q", q))
        vp = self._to_pin(self._vector("v", v))
        taup = self._to_pin(self._vector("tau", tau))
        return self._from_pin(np.array(pin.aba(self._model, self._data, qp, vp, taup)))

    def integrate(self, q: ArrayLike, v: ArrayLike, dt: float) -> FloatArray:
        """Configuration reached from ``q`` moving at constant velocity ``v`` for ``dt``.

        Args:
            q: Joint positions [rad], shape (n,).
            v: Joint velocities [rad/s], shape (n,).
            dt: Duration [s], finite.

        Returns:
            ``pin.integrate(model, q, v * dt)`` [rad], shape (n,).
        """
        qp = self._q_to_pin(self._vector("q", q))
        vp = self._to_pin(self._vector("v", v))
        if isinstance(dt, bool) or not isinstance(dt, int | float | np.floating | np.integer):
            msg = f"dt: expected a finite number of seconds, got {dt!r}"
            raise ModelInputError(msg)
        if not math.isfinite(dt):
            msg = f"dt: expected a finite number of seconds, got {dt!r}"
            raise ModelInputError(msg)
        if self._continuous is not None:
            # Every joint is 1-DoF: the angle grows by v dt, not wrapped into (-pi, pi].
            return self._from_pin(self._to_pin(self._vector("q", q)) + vp * float(dt))
        return self._from_pin(np.array(pin.integrate(self._model, qp, vp * float(dt))))
