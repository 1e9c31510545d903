"""The offline goal parser (``offline``, the default): rules plus fuzzy matching, deterministic, no network.

A command is split into clauses ("... and then ...", "... and the mouse to region 2"); a clause without a
verb inherits the previous one. Per clause:

* **verb**: move / push / slide / put / place / bring ...; rotate / turn; hand / give / pass; sort;
  "put X back" / "return X";
* **object phrase** (the words between the verb and the target): grounded by
  :mod:`tasks.parsing.grounding`; "the grip of the drill" / "the drill's grip" / "by its handle" name a
  part (scene landmark);
* **target phrase**: a region ("to region 1", "into the second region", "to the tray"), a side of
  another object ("to the left of the keyboard", "behind", "in front of", "next to", "between A and
  B"), a displacement ("10 cm forward", "left by 5 cm"), coordinates ("to x 0.1 y -0.2"), the table
  centre, a person ("to the person", "to alice" = handover), a rotation ("by 45 degrees clockwise",
  "to 90 degrees", "around", "to face the person"), "back where it was".

Directions and angle conventions: :mod:`tasks.parsing.spatial`. Every number is read whole, in the unit
given (mm, cm, m, inches; degrees, rad), and checked before anything else (:mod:`tasks.parsing.numbers`:
finite, a distance within the table's diagonal, a rotation within one turn; "10,5 cm" is 10.5 cm). A
distance without a unit is in cm; "to the left" without a distance is ``OfflineConfig.default_step_m``. A
negative distance means the opposite direction, and the goal's explanation says so ("-10 cm forward" is
"10 cm back").
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene.schema import ObjectBase
from skills.move_goal import MoveGoal

from ..goals import ClarificationError, GoalSet, SceneState
from ..handover import HandoverConfig, handover_goal
from ..placement import PlacementConfig, find_free_spot, target_key
from ..sorting import SORT_RULES, assign_regions, sort_goals
from . import numbers, spatial
from .base import GoalParser, register_parser
from .grounding import GroundingConfig, ground_object, ground_objects, normalize

__all__ = ["OfflineConfig", "OfflineParser"]

MOVE_VERBS = {"move", "push", "slide", "put", "place", "bring", "shift", "nudge", "drag", "set", "take",
              "position", "get", "carry", "send", "relocate", "leave", "drop"}
ROTATE_VERBS = {"rotate", "turn", "spin", "twist", "orient", "reorient"}
HAND_VERBS = {"hand", "give", "pass", "deliver", "offer"}
SORT_VERBS = {"sort", "organize", "organise", "group", "separate", "arrange"}
RETURN_VERBS = {"return", "restore", "undo"}
VERBS = MOVE_VERBS | ROTATE_VERBS | HAND_VERBS | SORT_VERBS | RETURN_VERBS
POLITE = {"please", "can", "could", "would", "you", "kindly", "now", "robot", "then", "also", "and", "next",
          "finally", "lastly", "first", "afterwards"}

WORD_NUMBERS = {"zero": 0, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7,
                "eight": 8, "nine": 9, "ten": 10, "twelve": 12, "fifteen": 15, "twenty": 20, "thirty": 30,
                "forty": 40, "forty-five": 45, "fifty": 50, "sixty": 60, "ninety": 90, "a": 1, "half": 0.5}
NUM_LIT = r"[-+]?(?:\d+(?:\.\d+)?|\.\d+)(?:e[-+]?\d+)?"
"""A number literal: sign, decimal point, exponent (decimal commas are points by now: numbers.prepare)."""
NUM = rf"(?<![\w.+-]){NUM_LIT}|\b(?:forty-five|" + "|".join(
    sorted((w for w in WORD_NUMBERS if w not in ("a", "half")), key=len, reverse=True)) + r")\b"
UNITS = numbers.DISTANCE_UNITS
UNIT = "|".join(sorted(UNITS, key=len, reverse=True))
ANGLE = "|".join(sorted(numbers.ANGLE_UNITS, key=len, reverse=True))
"""Angle unit words (degrees, deg, rad, ...); :data:`numbers.ANGLE_UNITS` turns them into degrees."""
DIRECTIONS = {
    "forward": (1, 0), "forwards": (1, 0), "away": (1, 0), "further": (1, 0), "farther": (1, 0),
    "back": (-1, 0), "backward": (-1, 0), "backwards": (-1, 0), "closer": (-1, 0), "toward me": (-1, 0),
    "towards me": (-1, 0), "toward the robot": (-1, 0), "towards the robot": (-1, 0),
    "left": (0, 1), "right": (0, -1),
}
DIR = "|".join(sorted((re.escape(d) for d in DIRECTIONS), key=len, reverse=True))

RE_DIST = re.compile(rf"(?P<num>{NUM})\s*(?P<unit>{UNIT})\b")
RE_ANGLE = re.compile(rf"(?P<num>{NUM})\s*(?P<unit>{ANGLE})\b")
RE_DIRECTION = re.compile(rf"\b(?P<dir>{DIR})\b")
RE_XY = re.compile(rf"\bx\s*(?P<x>{NUM_LIT})\s*(?P<ux>{UNIT})?\s*(?:and\s*)?y\s*(?P<y>{NUM_LIT})"
                   rf"\s*(?P<uy>{UNIT})?")
RE_PAIR = re.compile(rf"\b(?:to|at)\s+(?:position\s+|point\s+|coordinates\s+)?(?P<x>{NUM_LIT})\s*"
                     rf"(?P<ux>{UNIT})?\s+(?P<y>{NUM_LIT})\s*(?P<uy>{UNIT})?(?!\s*(?:{ANGLE})\b)")
SIDE_PATTERNS = [
    (re.compile(r"\b(?:to|on)?\s*(?:the\s+)?left\s+(?:side\s+)?of\s+(?P<ref>.+)"), "left"),
    (re.compile(r"\b(?:to|on)?\s*(?:the\s+)?right\s+(?:side\s+)?of\s+(?P<ref>.+)"), "right"),
    (re.compile(r"\bin\s+front\s+of\s+(?P<ref>.+)"), "front"),
    (re.compile(r"\b(?:behind|beyond|(?:to\s+)?the\s+far\s+side\s+of)\s+(?P<ref>.+)"), "behind"),
    (re.compile(r"\b(?:next\s+to|beside|besides|near|nearby|by\s+the\s+side\s+of|close\s+to|alongside)\s+"
                r"(?P<ref>.+)"), "next"),
]
RE_BETWEEN = re.compile(r"\bbetween\s+(?P<a>.+?)\s+and\s+(?P<b>.+)")
RE_FACE = re.compile(r"\b(?:to\s+)?fac(?:e|es|ing)\s+(?P<who>.+)")
RE_PART_OF = re.compile(r"^(?:the\s+)?(?P<part>[a-z]+)\s+of\s+(?P<obj>.+)$")
RE_PART_POSS = re.compile(r"^(?P<obj>.+?)\s+'s\s+(?P<part>[a-z]+)$")
RE_PART_BY = re.compile(r"\b(?:by|with|holding)\s+(?:the|its|his|her)\s+(?P<part>[a-z]+)(?:\s+first)?"
                        r"|\b(?P<part2>[a-z]+)\s+first\b")
RE_PUT_BACK = re.compile(r"\bback(?:\s+(?:where|to where|to its|in its|in place|into place|to the place|to the spot"
                         r"|to its original|to the original|to the start))|\bback\s*$|\bwhere it (?:was|came from)")
RE_SORT_BY = re.compile(r"\bby\s+(?P<rule>color|category|kind|type|size)\b")
TARGET_START = re.compile(
    rf"\s(?:to|into|onto|in|on|towards?|at|by|next to|beside|near|between|behind|beyond|in front of|back|"
    rf"so|clockwise|counterclockwise|counter-clockwise|anticlockwise|anti-clockwise|around|a\s+quarter|"
    rf"a\s+half|half\s+a|quarter|"
    rf"{DIR})\b|\s(?:{NUM})\s*(?:{UNIT}|{ANGLE})\b"
    rf"|\s(?:{NUM})(?=\s+(?:to\s+the\s+|towards?\s+(?:the\s+)?)?(?:{DIR})\b)")
OPPOSITE = {(1, 0): "back", (-1, 0): "forward", (0, 1): "right", (0, -1): "left"}
"""The direction opposite to a unit vector of :data:`DIRECTIONS` (a negative distance goes there)."""


@dataclass(frozen=True)
class OfflineConfig:
    default_step_m: float = 0.10
    """Distance of a displacement given without one ("move it to the left"), m."""
    placement: PlacementConfig = field(default_factory=PlacementConfig)
    grounding: GroundingConfig = field(default_factory=GroundingConfig)
    handover: HandoverConfig = field(default_factory=HandoverConfig)


def _number(tok: str) -> float:
    return float(WORD_NUMBERS[tok]) if tok in WORD_NUMBERS else float(tok)


def _degrees(m: re.Match[str]) -> float:
    """The angle (deg) of a :data:`RE_ANGLE`-style match (groups ``num`` and ``unit``), checked to be a turn."""
    deg = _number(m.group("num")) * numbers.ANGLE_UNITS[m.group("unit")]
    return numbers.check_turn(deg, f"{m.group('num')} {m.group('unit')}")


def _cm(step_m: float) -> str:
    """A distance for an explanation: ``10 cm``, ``10.5 cm``, ``1.5 cm``."""
    return f"{step_m * 100:.4g} cm"


def _listing(items: list[str], most: int = 3) -> str:
    return ", ".join(repr(i) for i in items[:most]) + (", ..." if len(items) > most else "")


def _refuse_unused(target: str, what: str, angles: bool = False) -> None:
    """ClarificationError when ``target`` holds a distance (or, with ``angles``, an angle) that ``what``
    does not use: such a number would be dropped silently ("to the second region -10 mm")."""
    m = RE_DIST.search(target) or (RE_ANGLE.search(target) if angles else None)
    if m is not None:
        raise ClarificationError(f"{m.group(0)!r} does not fit {what} ({target!r}); a distance goes with a "
                                 "direction ('10 cm forward'), an angle with a rotation ('by 45 degrees')", target, [])


def _name_words(state: SceneState, objects_only: bool = False) -> frozenset[str]:
    """Words of the scene's names (objects, aliases, categories, parts; regions and people unless
    ``objects_only``): never read as units."""
    scene = state.scene
    names = [n for o in scene.objects for n in [*o.all_names(), o.category or ""]]
    names += [n for o in scene.objects for lm in o.landmarks for n in lm.all_names()]
    if not objects_only:
        names += [r.name for r in scene.regions] + [p.name for p in scene.people]
    return frozenset(w for n in names for w in normalize(n).split())


def _split_clauses(text: str) -> list[str]:
    parts = re.split(r"\s*(?:;|\bafter that\b|\band then\b|,\s*then\b|\bthen\b|\.\s+)\s*", text)
    out: list[str] = []
    for part in parts:
        part = part.strip(" ,.")
        if not part:
            continue
        pieces, start = [], 0
        for m in re.finditer(r"\s+(?:and|,)\s+|\s*,\s+", part):
            before = part[start:m.start()]
            after = part[m.end():]
            if re.search(r"\bbetween\b(?!.*\band\b)", before):
                continue
            first = after.split()[0] if after.split() else ""
            # "X to A and Y to B": two moves even when the second object comes without an article
            two_moves = re.search(r"\b(?:to|into|onto)\b", before) and re.search(r"\b(?:to|into|onto)\b", after)
            if first in VERBS or re.match(r"(?:the|a|an|it)\b.*\b(?:to|into|onto|in)\b", after) or two_moves:
                pieces.append(part[start:m.start()])
                start = m.end()
        pieces.append(part[start:])
        out += [p.strip(" ,.") for p in pieces if p.strip(" ,.")]
    return out


@register_parser("offline")
class OfflineParser(GoalParser):
    """Rule-based grounding with embedding fuzzy matching; the same text and scene give the same goals."""

    def __init__(self, config: OfflineConfig | None = None, **overrides):
        self.config = replace(config or OfflineConfig(), **overrides)

    def parse(self, text: str, state: SceneState, image: np.ndarray | None = None) -> GoalSet:
        work = SceneState(state.scene, dict(state.poses), dict(state.previous), state.last_object)
        clean = normalize(numbers.prepare(text))
        numbers.check_quantities(clean, numbers.max_distance_m(state.scene.table.size), _name_words(state))
        clauses = _split_clauses(clean)
        if not clauses:
            raise ClarificationError("the command is empty; say what to move where, e.g. 'move the book to "
                                     "region 1'")
        goals: list[MoveGoal] = []
        reserved: dict[str, np.ndarray] = {}
        verb = None
        for clause in clauses:
            words = clause.split()
            while words and words[0] in POLITE and words[0] not in VERBS:
                words = words[1:]
            if words and words[0] in VERBS:
                verb, rest = words[0], " ".join(words[1:])
            elif verb is not None:
                rest = " ".join(words)
            else:
                raise ClarificationError(
                    f"what should I do with {clause!r}? start with an action: move, push, rotate, turn, hand, "
                    "give, sort, put ... back", clause, [])
            new = self._clause(verb, rest, work, reserved)
            for g in new:
                obj = work.scene.object(g.object)
                reserved[target_key(g.object)] = obj.footprint(g.pose)
                work.record_move(g.object, g.pose)
            goals += new
        explanation = "; ".join(g.explanation for g in goals)
        return GoalSet(goals=goals, explanation=explanation, text=text, notes=list(dict.fromkeys(work.notes)))

    # ------------------------------------------------------------------ one clause
    def _clause(self, verb: str, rest: str, state: SceneState, reserved: dict[str, np.ndarray]) -> list[MoveGoal]:
        cfg = self.config
        rest = re.sub(r"^(?:up|over|along|out)\s+", "", rest)
        if verb in SORT_VERBS:
            return self._sort(rest, state, reserved)
        m = TARGET_START.search(" " + rest)
        obj_phrase = (" " + rest)[: m.start()].strip() if m else rest.strip()
        target = (" " + rest)[m.start():].strip() if m else ""
        if verb in MOVE_VERBS and obj_phrase.endswith(" back"):
            obj_phrase, target = obj_phrase[:-5], "back " + target
        part, obj = self._object(obj_phrase, target, state)
        bypart = RE_PART_BY.search(target)
        unknown_part = None
        if bypart and part is None:
            cand = bypart.group("part") or bypart.group("part2")
            if cand and any(cand in lm.all_names() for lm in obj.landmarks):
                part = cand
            elif cand:
                unknown_part = cand
        cur = state.pose(obj.name)

        if verb in RETURN_VERBS or RE_PUT_BACK.search(target) or (verb in MOVE_VERBS and target == "back"):
            if not RE_DIST.search(target):
                pose = state.original_pose(obj.name)
                pose = spatial.check_free(state, obj, pose, cfg.placement, "put back", reserved)
                return [MoveGoal.at(obj.name, pose, f"{obj.name} back to where it was")]

        person_words = self._person_phrase(target, state)
        if verb in HAND_VERBS or (person_words is not None and not RE_FACE.search(target)
                                  and verb not in ROTATE_VERBS):
            _refuse_unused(target, "a handover", angles=True)
            person = spatial.find_person(state, person_words or target or "person")
            if unknown_part is not None and part is None:
                names = [n for lm in obj.landmarks for n in lm.all_names()]
                raise ClarificationError(f"{obj.name!r} has no part {unknown_part!r}; its parts: "
                                         f"{', '.join(names) or 'none annotated'}", unknown_part, names)
            return [handover_goal(state, obj, person, part, cfg.handover, reserved)]

        face = RE_FACE.search(target)
        if face:
            _refuse_unused(target, "turning to face something", angles=True)
            who = face.group("who")
            target_xy, what = self._face_target(who, state, obj)
            lm_xy = np.asarray(obj.landmark(part).pos) if part else None
            pose = spatial.facing(state, obj, target_xy, lm_xy)
            return [MoveGoal.at(obj.name, pose, f"turn {obj.name} to face {what}")]

        yaw_change = self._rotation(target, verb)
        if verb in ROTATE_VERBS:
            absolute = re.search(rf"\bto\s+(?P<num>{NUM})\s*(?P<unit>{ANGLE})\b", target)
            if absolute:
                _refuse_unused(target, "a turn to an absolute angle")
                yaw = math.radians(_degrees(absolute))
                pose, shifted = spatial.turn_in_place(state, obj, Pose2D(cur.x, cur.y, yaw), self.config.placement,
                                                      f"turn {obj.name}", reserved)
                return [MoveGoal.at(obj.name, pose, f"turn {obj.name} to {math.degrees(yaw):.4g} deg{shifted}")]
            if yaw_change is None:
                raise ClarificationError(f"rotate {obj.name} by how much? say e.g. 'by 45 degrees' or "
                                         "'90 degrees clockwise'", target, [])
            has_move = RE_DIST.search(target) or RE_DIRECTION.search(re.sub(r"clockwise|counter", "", target))
            if not has_move:
                pose, shifted = spatial.turn_in_place(state, obj, Pose2D(cur.x, cur.y, cur.yaw + yaw_change),
                                                      self.config.placement, f"rotate {obj.name}", reserved)
                return [MoveGoal.at(obj.name, pose,
                                    f"rotate {obj.name} by {math.degrees(yaw_change):.4g} deg{shifted}")]

        pose, why = self._place(obj, target, state, reserved)
        if yaw_change is not None:
            pose = Pose2D(pose.x, pose.y, pose.yaw + yaw_change)
            why += f", rotated by {math.degrees(yaw_change):.4g} deg"
        return [MoveGoal.at(obj.name, pose, why)]

    def _object(self, phrase: str, target: str, state: SceneState) -> tuple[str | None, ObjectBase]:
        g = self.config.grounding
        names = _name_words(state, objects_only=True)
        stray = next((w for w in phrase.split() if re.fullmatch(NUM_LIT, w) and w not in names), None)
        if stray is not None:  # a number the target phrase did not take would be dropped silently
            raise ClarificationError(f"what does {stray!r} mean in {phrase!r}? a move needs a distance with its unit "
                                     "and a direction, e.g. 'move the book 10 cm forward'", phrase, [])
        for rx in (RE_PART_OF, RE_PART_POSS):
            m = rx.match(phrase)
            if m:
                try:
                    obj = ground_object(m.group("obj"), state, g)
                except ClarificationError:
                    continue
                if any(m.group("part") in lm.all_names() for lm in obj.landmarks):
                    return m.group("part"), obj
        if phrase.strip() in ("", "me") and state.last_object is not None and target:
            return None, ground_object("it", state, g)
        return None, ground_object(phrase, state, g)

    @staticmethod
    def _person_phrase(target: str, state: SceneState) -> str | None:
        names = [p.name.lower() for p in state.scene.people]
        words = {"person", "human", "user", "operator", "someone", "me", "man", "woman", "hand", "guest",
                 "colleague", "people"}
        tokens = set(target.replace("'s", " ").split())
        if tokens & set(names) or tokens & words:
            return target
        return None

    @staticmethod
    def _face_target(who: str, state: SceneState, obj: ObjectBase) -> tuple[np.ndarray, str]:
        toks = set(who.replace("'s", " ").split())
        if toks & {"robot", "me", "us"} and "person" not in toks:
            return np.array([-10.0, state.pose(obj.name).y]), "the robot"
        if toks & ({"person", "human", "user", "operator", "someone"} | {p.name.lower() for p in state.scene.people}):
            person = spatial.find_person(state, who)
            return np.asarray(person.position, dtype=float), person.name
        ref = ground_object(who, state)
        return state.pose(ref.name).xy, ref.name

    @staticmethod
    def _rotation(target: str, verb: str) -> float | None:
        """Relative yaw change (rad) named in ``target``: "by 45 degrees", "90 degrees clockwise", "around"."""
        sign = -1.0 if re.search(r"(?<!counter)(?<!counter-)(?<!anti)(?<!anti-)\bclockwise\b", target) else 1.0
        angles = [a.group(0) for a in RE_ANGLE.finditer(target)]
        if len(angles) > 1:  # only one would be used: the others would be dropped silently
            raise ClarificationError(f"{len(angles)} angles in one move ({_listing(angles)}); give one "
                                     "rotation per step, e.g. 'rotate it by 45 degrees and then by 10 degrees'",
                                     target, [])
        m = re.search(rf"(?:\bby\s+)?(?P<num>{NUM})\s*(?P<unit>{ANGLE})\b", target)
        if re.search(rf"\bto\s+(?:{NUM})\s*(?:{ANGLE})\b", target) and verb in ROTATE_VERBS:
            return None
        if m:
            return sign * math.radians(_degrees(m))
        if re.search(r"\b(?:around|round|upside)\b|\bhalf\s+(?:a\s+)?turn\b", target):
            return math.pi
        if re.search(r"\bquarter\s+turn\b", target):
            return sign * math.pi / 2
        if verb in ROTATE_VERBS and re.search(r"clockwise|anticlockwise|anti-clockwise", target):
            return sign * math.pi / 2
        return None

    def _place(self, obj: ObjectBase, target: str, state: SceneState,
               reserved: dict[str, np.ndarray]) -> tuple[Pose2D, str]:
        cfg = self.config
        cur = state.pose(obj.name)
        target_wo_rot = re.sub(rf"(?:\brotated\s+|\band\s+rotate\s+it\s+)?(?:\bby\s+)?(?:{NUM})\s*(?:{ANGLE})\b"
                               r"(?:\s+(?:counter-?|anti-?)?clockwise)?", " ", target).strip()
        if not target_wo_rot:
            raise ClarificationError(f"where should {obj.name} go? say e.g. 'to region 1', 'to the left of the "
                                     f"keyboard' or '10 cm forward'", target,
                                     [r.name for r in state.scene.regions])
        m = RE_BETWEEN.search(target_wo_rot)
        if m or any(rx.search(target_wo_rot) for rx, _ in SIDE_PATTERNS):
            _refuse_unused(target_wo_rot, "a place beside or between objects")
        if m:
            a, b = ground_object(m.group("a"), state), ground_object(m.group("b"), state)
            return spatial.between(state, obj, a, b, cfg.placement, reserved), f"{obj.name} between {a.name} and {b.name}"
        for rx, side in SIDE_PATTERNS:
            m = rx.search(target_wo_rot)
            if m:
                ref = ground_object(m.group("ref"), state)
                pose = spatial.beside(state, obj, ref, side, cfg.placement, reserved)
                label = {"front": "in front of", "behind": "behind", "next": "next to"}.get(side, f"{side} of")
                return pose, f"{obj.name} {label} {ref.name}"
        m = RE_XY.search(target_wo_rot) or RE_PAIR.search(target_wo_rot)
        if m:
            x = float(m.group("x")) * UNITS.get(m.group("ux") or "m", 1.0)
            y = float(m.group("y")) * UNITS.get(m.group("uy") or m.group("ux") or "m", 1.0)
            pose = Pose2D(x, y, cur.yaw)
            return spatial.check_free(state, obj, pose, cfg.placement, "coordinates", reserved), \
                f"{obj.name} to ({x:.2f}, {y:.2f}) m"
        if re.search(r"\b(?:region|area|zone|tray|bin|box|spot)\b", target_wo_rot) or self._names_region(
                target_wo_rot, state):
            _refuse_unused(target_wo_rot, "a region")
            region = spatial.find_region(state, re.sub(r"^(?:to|into|onto|in|on|inside)\s+", "", target_wo_rot))
            pose = spatial.region_target(state, obj, region, cfg.placement, reserved)
            return pose, f"{obj.name} to {region.name}"
        if re.search(r"\b(?:center|middle)\b", target_wo_rot):
            _refuse_unused(target_wo_rot, "the table centre")
            spot = find_free_spot(state.scene, obj.local_footprint(), Pose2D(0.0, 0.0, cur.yaw),
                                  spatial.obstacles(state, obj.name, reserved), cfg.placement, max_radius_m=0.4)
            if spot is None:
                raise ConfigError(f"no free place near the table centre for {obj.name!r}")
            return spot, f"{obj.name} to the table centre"
        d = RE_DIRECTION.search(target_wo_rot)
        if d:
            given = re.findall(rf"(?<![\w.+-]){NUM_LIT}", target_wo_rot)
            if len(given) > 1:  # one distance per move: the others would be dropped silently
                raise ClarificationError(f"{len(given)} distances in one move ({_listing(given)}); give one "
                                         "per step, e.g. 'move it 10 cm forward and then 5 cm left'", target, [])
            unit = np.asarray(DIRECTIONS[d.group("dir")], dtype=float)
            dist = RE_DIST.search(target_wo_rot)
            bare = re.search(rf"(?:\bby\s+)?(?P<num>{NUM})(?!\s*(?:{ANGLE})\b)(?![\w.])", target_wo_rot)
            limit = numbers.max_distance_m(state.scene.table.size)
            if dist:
                step = numbers.check_distance(_number(dist.group("num")) * UNITS[dist.group("unit")],
                                              f"{dist.group('num')} {dist.group('unit')}", limit)
            elif bare and bare.group("num") not in ("one",):
                step = numbers.check_distance(_number(bare.group("num")) * 0.01, f"{bare.group('num')} (cm)", limit)
            else:
                step = cfg.default_step_m
            said, where = f"{_cm(step)} {d.group('dir')}", d.group("dir")
            if step < 0:  # explicit: a negative distance goes the opposite way, and the explanation says so
                where = OPPOSITE[(int(unit[0]), int(unit[1]))]
                unit, step = -unit, -step
                said = f"{_cm(step)} {where} (the command's {said}: a negative distance is the opposite direction)"
            pose = spatial.displaced(state, obj, float(unit[0] * step), float(unit[1] * step))
            pose = spatial.check_free(state, obj, pose, cfg.placement, f"{_cm(step)} {where}", reserved)
            return pose, f"{obj.name} {said}"
        regions = [r.name for r in state.scene.regions]
        raise ClarificationError(f"where is {target!r}? say a region ({', '.join(regions) or 'none in this scene'}), "
                                 "a side of another object, a distance and direction, or a person", target, regions)

    @staticmethod
    def _names_region(text: str, state: SceneState) -> bool:
        return any(r.name.lower() in text for r in state.scene.regions)

    def _sort(self, rest: str, state: SceneState, reserved: dict[str, np.ndarray]) -> list[MoveGoal]:
        m = RE_SORT_BY.search(rest)
        rule = {"kind": "category", "type": "category"}.get(m.group("rule"), m.group("rule")) if m else None
        phrase = rest[: m.start()].strip() if m else re.split(r"\s(?:into|in|to|onto)\s", rest)[0]
        if rule is None or rule not in SORT_RULES:
            raise ClarificationError(f"sort by what? known rules: {', '.join(SORT_RULES)} (e.g. 'sort the cans by "
                                     "size')", rest, list(SORT_RULES))
        objects = ground_objects(phrase or "everything", state, plural_ok=True, cfg=self.config.grounding)
        after = rest[m.end():] if m else ""
        names = re.findall(r"(region\s+\w+|tray|bin)", after)
        regions = [spatial.find_region(state, n) for n in names] or list(state.scene.regions)
        mapping = assign_regions(objects, rule, regions)  # type: ignore[arg-type]
        goals = sort_goals(state, objects, mapping, self.config.placement)
        if not goals:
            raise ConfigError(f"nothing to do: {', '.join(o.name for o in objects)} are already sorted by {rule}")
        return [g.model_copy(update={"explanation": f"sort by {rule}: {g.explanation}"}) for g in goals]
