"""A stand-in for ``franky`` (franky-control): the names FrankaArm uses, with a point-mass wrist.

API mirrored (franky's README): ``Robot(ip)``, ``robot.relative_dynamics_factor``,
``robot.move(motion, asynchronous=True)``, ``join_motion()``, ``current_cartesian_state.pose.end_effector_pose``
(an ``Affine`` with ``translation`` and ``quaternion`` (x, y, z, w)), ``.velocity.end_effector_twist``
(``linear``, ``angular``), ``has_errors``, ``recover_from_errors()``, ``stop()``, ``is_in_control``;
``CartesianMotion(Affine, ReferenceType)``, ``CartesianStopMotion()``, ``ControlException``.

Behaviour: the end effector moves straight to the newest target at ``MAX_SPEED_M_S * factor`` in wall
time (orientation jumps). ``robot.inject_reflex(msg)`` makes the next move raise ControlException and
sets ``has_errors`` until ``recover_from_errors()``. Every motion is kept in ``robot.motions``.
"""

from __future__ import annotations

import enum
import time
import types

import numpy as np

MAX_SPEED_M_S = 1.0


def make_franky(start_translation=(0.4, 0.0, 0.4), start_quaternion_xyzw=(1.0, 0.0, 0.0, 0.0)) -> types.ModuleType:
    """A fresh stand-in module; robots start at the given end-effector pose (base frame)."""
    mod = types.ModuleType("franky")

    class ControlException(RuntimeError):
        pass

    class NetworkException(RuntimeError):
        pass

    class ReferenceType(enum.Enum):
        Absolute = 0
        Relative = 1

    class Affine:
        def __init__(self, translation=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0)):
            self.translation = np.asarray(translation, float).copy()
            self.quaternion = np.asarray(quaternion, float) / np.linalg.norm(quaternion)

    class Twist:
        def __init__(self, linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0)):
            self.linear, self.angular = np.asarray(linear, float), np.asarray(angular, float)

    class CartesianMotion:
        def __init__(self, target, reference_type=ReferenceType.Absolute, relative_dynamics_factor=1.0):
            self.target, self.reference_type = target, reference_type

    class CartesianStopMotion:
        def __init__(self, relative_dynamics_factor=1.0):
            pass

    class JointMotion:
        def __init__(self, target, relative_dynamics_factor=1.0):
            self.target = [float(v) for v in target]

    class Robot:
        def __init__(self, fci_hostname: str):
            if fci_hostname == "unreachable":
                raise NetworkException(f"Connection to {fci_hostname} timed out")
            self.fci_hostname = fci_hostname
            self.relative_dynamics_factor = 1.0
            self._p = np.asarray(start_translation, float).copy()
            self._q = np.asarray(start_quaternion_xyzw, float).copy()
            self._goal: np.ndarray | None = None
            self._t = time.monotonic()
            self._v = np.zeros(3)
            self._reflex = ""
            self.has_errors = False
            self.motions: list = []
            self.recoveries = 0

        def inject_reflex(self, message: str = "cartesian_reflex") -> None:
            self._reflex = message

        def _advance(self) -> None:
            now = time.monotonic()
            dt, self._t = now - self._t, now
            if self._goal is None:
                self._v = np.zeros(3)
                return
            d = self._goal - self._p
            dist = float(np.linalg.norm(d))
            step = MAX_SPEED_M_S * float(self.relative_dynamics_factor) * dt
            if dist <= step:
                self._p, self._goal, self._v = self._goal.copy(), None, np.zeros(3)
            else:
                self._v = d / dist * step / max(dt, 1e-9)
                self._p = self._p + d / dist * step

        def move(self, motion, asynchronous: bool = False) -> None:
            self._advance()
            if self._reflex:
                self.has_errors, msg, self._reflex = True, self._reflex, ""
                raise ControlException(f"libfranka: Move command aborted: motion aborted by reflex! [{msg}]")
            if self.has_errors:
                raise ControlException("libfranka: robot is in reflex mode; call recover_from_errors()")
            self.motions.append(motion)
            if isinstance(motion, CartesianStopMotion | JointMotion):  # the stand-in has no joint model
                self._goal = None
                return
            t = motion.target
            if motion.reference_type == ReferenceType.Relative:
                self._goal = self._p + t.translation
            else:
                self._goal, self._q = t.translation.copy(), t.quaternion.copy()

        def join_motion(self, timeout=None) -> bool:
            return True

        def stop(self) -> None:
            self._goal = None

        def recover_from_errors(self) -> bool:
            self.has_errors = False
            self.recoveries += 1
            return True

        @property
        def is_in_control(self) -> bool:
            self._advance()
            return self._goal is not None

        @property
        def current_cartesian_state(self):
            self._advance()
            pose = types.SimpleNamespace(end_effector_pose=Affine(self._p, self._q))
            vel = types.SimpleNamespace(end_effector_twist=Twist(self._v, np.zeros(3)))
            return types.SimpleNamespace(pose=pose, velocity=vel)

    for obj in (ControlException, NetworkException, ReferenceType, Affine, Twist, CartesianMotion,
                CartesianStopMotion, JointMotion, Robot):
        setattr(mod, obj.__name__, obj)
    return mod
