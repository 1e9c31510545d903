"""The hand's kinematic and collision model, used at run time (on the robot as in simulation) and by
synthesis: forward kinematics of the Allegro hand on a free wrist (:mod:`.kinematics`), how deep a point
cloud reaches into the hand at a pose (:mod:`.clearance`) and the self-collision filter on finger commands
(:mod:`.self_collision`). Built from :mod:`hardware.models.allegro_hand` (MjSpec); it needs MuJoCo for the
kinematics, never the simulator."""

from .clearance import HandClearance, Penetration, hand_clearance
from .kinematics import (
    HAND_DADR,
    HAND_QADR,
    WRIST_NQ,
    WRIST_NV,
    KinematicHand,
    build_kinematic_hand_spec,
    kinematic_hand,
)
from .self_collision import SelfCollisionConfig, SelfCollisionGuard, self_collision_guard

__all__ = [
    "HAND_DADR", "HAND_QADR", "HandClearance", "KinematicHand", "Penetration", "SelfCollisionConfig",
    "SelfCollisionGuard", "WRIST_NQ", "WRIST_NV", "build_kinematic_hand_spec", "hand_clearance", "kinematic_hand",
    "self_collision_guard",
]
