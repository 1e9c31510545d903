"""Settings of the DexMove skill's closed loop (times in seconds of the rig's clock, lengths in metres,
angles in radians unless a name says degrees). Why a setting has its value - the trials and tests behind
it - is in ``docs/evaluation.md`` ("Settings of the DexMove skill")."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from hardware.errors import ConfigError

from ..motion import UNCOVER_M
from ..move_goal import SuccessRule

__all__ = ["MoveConfig"]


@dataclass(frozen=True)
class MoveConfig:
    """Settings of the DexMove closed loop."""

    history: int = 5
    """T_p: frames of history fed to the networks."""
    execute_steps: int = 5
    """Steps of each predicted chunk executed before re-planning (<= T_f)."""
    max_time_s: float = 30.0
    """Time-out of the push phase, from the first contact."""
    contact_candidates: int = 16
    """K: contact poses sampled from the contact policy."""
    approach_clearance_m: float = 0.08
    """Height of the waypoint above the contact wrist pose (the descent starts there)."""
    transit_clearance_m: float | None = 0.03
    """The wrist crosses over to that waypoint no lower than the perceived object's top (and that of other
    objects near the path) plus the finger length plus this, rising first where it is lower. None: straight
    to the waypoint."""
    neighbour_clearance_m: float | None = 0.01
    """A contact candidate whose hand comes this close to another object (the rig's scene model at its
    tracked pose) is used only when no candidate keeps clear (a finger coming down beside a tall can tips it
    over). None: other objects do not rule the contact choice (the transit still crosses above them)."""
    table_edge_m: float = 0.03
    """A push ends (``leaving_table``, recoverable) when the object's outline reaches this far past the table's
    edge: the goal is on the table, so the push overshot (on a random desk a book went over the edge). At
    1 cm a keyboard swinging near the edge of the benchmark's table stopped on a harmless overhang and
    missed a goal it reaches otherwise (seed 0, Fric. B, trial 17)."""
    push_neighbour_clearance_m: float | None = 0.003
    """A push ends (``near_neighbour``, recoverable: the hand lifts and contact is made again) before a
    commanded hand state - wrist pose and fingers - comes this close to another object (the rig's scene model
    at its tracked pose when the push began): the policy's hand sweeps wider than a planner's corridor
    allows for on a crowded desk. None: no guard."""
    refuse_crowded: bool = True
    """When even the contact candidate chosen brings the hand within ``push_neighbour_clearance_m`` of the part
    of a neighbour where a touch could tip it over (:func:`~.candidates.crowding`), the run ends
    :data:`~skills.base.CROWDED_REASON` before the hand comes down, and the task layer hands the move to a
    skill with a smaller footprint. False: the hand comes down there anyway; on random desks the guard then
    ended push after push at once and the loop knocked cans and stacks over."""
    fragile_clearance_m: float = 0.025
    """The clearance of the contact choice and the push guard from the part of another object where a touch
    could tip it over (the upper part of a can: :attr:`skills.perception_source.Neighbours.fragile`), when
    larger than theirs: the commanded hand leads the real one, whose fingers deflect."""
    guarded_approach_m: float = 0.03
    """When no finger touches the object after the descent, the hand closes in horizontally - the
    fingertip nearest the perceived cloud towards its nearest point - in ``guarded_step_m`` steps until a
    finger touches, at most this far. 0 disables it."""
    guarded_step_m: float = 0.005
    """Step of the guarded approach."""
    guarded_stop_moved_m: float = 0.006
    """The guarded approach also stops once the tracked object has moved this far from where it was when
    the approach began (a fingertip touching it with the rigid shell, outside the gel, reports no contact);
    above the tracker's noise, camera biases included (ArUco: about 2 mm).
    inf: tactile contact only."""
    min_tip_height_m: float = 0.004
    """Lowest fingertip height above the table a contact candidate may ask for (checked with a 6 cm
    allowance for bent fingers)."""
    max_link_penetration_m: float = 0.004
    """A contact candidate whose palm or finger links reach this deep into the perceived cloud is not
    collision free (:mod:`dexmove.hand_model.clearance`); inf disables the check."""
    max_tip_penetration_m: float = 0.01
    """Fingertips may press into the cloud this far (the contact itself, plus perception noise)."""
    table_clearance_m: float | None = None
    """If set, the palm and finger links (not the fingertips) of a contact candidate must stay this far
    above the table top; None: not checked."""
    self_collision_margin_m: float = 0.006
    """Every hand command keeps links of different fingers this far apart by moving their abduction joints
    apart (:mod:`dexmove.hand_model.self_collision`); 0 disables the filter."""
    self_collision_reflex_m: float = 0.0025
    """When the *measured* posture brings two fingers' links closer than this (contact deflected them
    sideways), their abduction joints are moved apart for the rest of the push segment; 0 disables it."""
    lost_contact_s: float = 1.0
    """No finger in contact for this long ends the push (and triggers a recovery)."""
    topple_tilt_deg: float = 25.0
    """An object tilted this far (degrees) after the hand has backed off has toppled: the run fails."""
    tilt_backoff_deg: float = 10.0
    """An object tilting this far (degrees) during the push ends it: the hand lifts off so that the object
    falls back upright, and a recovery re-establishes contact. >= ``topple_tilt_deg`` disables the back-off."""
    descent_block_rad: float = 0.3
    """The descent onto the contact pose stops where a finger joint has fallen behind its target by this
    much more than when the descent began (the fingers are on the object already); the push starts from
    there. inf disables it."""
    object_lost_s: float = 0.5
    """The skill goes on with the last tracked pose through dropouts up to this long, then stops."""
    object_lost_contact_s: float = 1.5
    """While a finger touches the object the push goes on this long with its dead-reckoned pose (it moves
    with the wrist, :class:`~skills.observation.Observer`) before it stops; the hand then lifts off, which
    uncovers the markers, and contact is re-established."""
    uncover_m: float = UNCOVER_M
    """When the tracker cannot see the object with the hand lifted (a top marker under the hand), the wrist
    moves this far aside from where the object was last seen (:func:`skills.motion.step_aside`) and looks
    again."""
    max_slip_m: float = 0.04
    """Slip detector: the wrist travelling this far within ``slip_window_s`` while the object moves less
    than ``slip_follow_ratio`` of it (translation plus 0.1 m per radian of turn) ends the push."""
    slip_window_s: float = 1.0
    """Window of the slip detector."""
    slip_follow_ratio: float = 0.25
    """Share of the wrist's travel the object must follow within the window."""
    stall_progress_m: float = 0.003
    """Progress (position error plus 0.1 m per radian of yaw error) smaller than this does not count."""
    stall_s: float = 4.0
    """No progress for this long ends the push ("stalled")."""
    success_margin: float = 0.7
    """The push stops once the object is within this fraction of the success tolerances, or has been
    within the full tolerances for ``hold_s``."""
    hold_s: float = 1.0
    """See ``success_margin``."""
    pose_filter_frames: int = 8
    """The push's success decisions use the mean of the last this many tracked poses (1: each alone)."""
    verify_frames: int = 12
    """After the release the object's pose is the mean of this many readings."""
    max_corrections: int = 2
    """Pushes resumed when the verification after a release finds the object outside the tolerances."""
    max_recoveries: int = 8
    """Re-contacts after a slip, a lost contact, a stall or a tilt back-off."""
    target_yaw_lookahead_rad: float = 0.6
    """The yaw shown to the networks is at most this far from the object's current yaw (a target that
    advances as the object turns); inf shows the real target."""
    min_shown_residual_m: float = 0.045
    """Residual floor: while the position is outside ``success_margin`` of its tolerance, the networks are
    shown a target at least this far from the object, along the true residual; the success checks use the
    true target. Off while a recorder is attached. 0: the true position."""
    min_shown_turn_rad: float = 0.15
    """The same floor for the yaw shown to the networks; 0: the true yaw."""
    swing_min_turn_rad: float = math.radians(30.0)
    """A goal that turns a long object (``swing_min_length_m``) at least this far while moving it less than
    ``swing_max_distance_m`` goes by way of a waypoint with half the turn (:mod:`.swing`). inf: never."""
    swing_max_distance_m: float = 0.25
    """See ``swing_min_turn_rad``."""
    swing_min_length_m: float = 0.16
    """The perceived object's longest horizontal extent from which a goal may swing."""
    swing_leg_m: float = 0.2
    """Length of each leg of the swing detour."""
    swing_reach_m: float = 0.04
    """The swing waypoint counts as reached once the object is this close to its position."""
    settle_s: float = 0.4
    """Time the object is left to settle after the hand is lifted, before a measurement."""
    success_rule: SuccessRule = "paper"
    """The success rule of the verification (:func:`skills.move_goal.tolerance`)."""
    seed: int = 0
    """Seed of the networks' sampling and of the perceived clouds."""

    def __post_init__(self) -> None:
        if self.execute_steps < 1:
            raise ConfigError(f"execute_steps must be >= 1, got {self.execute_steps}")

    @classmethod
    def with_overrides(cls, base: MoveConfig | None, overrides: dict[str, Any]) -> MoveConfig:
        """``base`` (default settings when None) with ``overrides``; ``timeout_s``, every skill's name for
        its time-out (``dexmove eval --timeout-s``), sets ``max_time_s``. ConfigError naming unknown keys."""
        overrides = dict(overrides)
        if "timeout_s" in overrides:
            overrides["max_time_s"] = overrides.pop("timeout_s")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ConfigError(f"move_object_to_pose: unknown option(s) {unknown}; known: {sorted(known | {'timeout_s'})}")
        return replace(base or cls(), **overrides)
