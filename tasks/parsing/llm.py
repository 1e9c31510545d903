"""The LLM / VLM goal parser (``llm``): a local transformers model asked for JSON goals.

The model is loaded by path (a folder with ``config.json``) or by name from the local Hugging Face cache
with ``local_files_only=True`` - it is never downloaded at run time. Models whose config has a
``vision_config`` are loaded as image-text models (``AutoModelForImageTextToText`` + ``AutoProcessor``) and
get the camera image; others as ``AutoModelForCausalLM`` + tokenizer, text only.

The prompt lists the scene (objects with names, aliases, colour, shape, size and pose; regions; people),
the conventions (table frame, metres, degrees) and the JSON schema :class:`LLMResponse`; decoding is greedy
(deterministic). The reply is parsed and validated like the offline parser's numbers: known objects,
finite numbers (no text or booleans as numbers), yaw within +-360 degrees, outlines on the table and clear
of every other object at its pose at that point of the command (each goal moves its object for the
goals after it). On failure the model is asked again with the error appended, at most ``max_retries``
times. The first JSON object is found in one bounded pass (:func:`extract_json`; replies longer than
:data:`MAX_REPLY_CHARS` are refused). Replies are stored in a JSON cache file keyed by a hash of model,
prompt and image, so a session can be replayed offline (``model=None`` with a cache replays only); an
entry that is not text is ignored.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from hardware.errors import ConfigError
from hardware.scene.checks import OVERLAP_TOLERANCE_M
from hardware.scene.polygon import overlap_depth
from hardware.scene.ranges import MAX_POSITION_M
from skills.move_goal import MoveGoal

from ..goals import ClarificationError, GoalSet, SceneState
from ..placement import on_table
from .base import GoalParser, register_parser
from .numbers import check_turn

__all__ = ["LLMConfig", "LLMParser", "LLMResponse", "MAX_REPLY_CHARS", "ResponseCache", "build_prompt", "extract_json"]

MAX_REPLY_CHARS = 1_000_000
"""Longest reply read (characters); a goal list is a few hundred."""
JSON_WORK_PER_CHAR = 64
"""Characters the JSON search may look at per character of the reply, over all its tries."""
JSON_WINDOW_CHARS = 4096
"""Characters of the reply handed to the decoder at first for one try (a goal list is a few hundred)."""
MAX_CACHE_BYTES = 64 << 20
"""Largest response cache file read."""

Coordinate = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_POSITION_M, le=MAX_POSITION_M)]


def _turn(value: float) -> float:
    return check_turn(value, f"yaw_deg {value:g}")


class _GoalOut(BaseModel):
    model_config = ConfigDict(extra="forbid")
    object: str = Field(min_length=1)
    x: Coordinate
    y: Coordinate
    yaw_deg: Annotated[float, Field(strict=True, allow_inf_nan=False), AfterValidator(_turn)] = 0.0
    explanation: str = ""


class LLMResponse(BaseModel):
    """What the model must answer: goals, or a clarification question naming candidates."""

    model_config = ConfigDict(extra="forbid")
    goals: list[_GoalOut] = Field(default_factory=list)
    explanation: str = ""
    clarify: str | None = Field(None, description="a question when the command is unclear")
    candidates: list[str] = Field(default_factory=list)


@dataclass(frozen=True)
class LLMConfig:
    max_retries: int = 2
    """Extra attempts after an invalid reply (bounded)."""
    max_new_tokens: int = 384
    device: str = "cpu"


class ResponseCache:
    """A JSON file ``{key: reply}``; written atomically after each new reply."""

    def __init__(self, path: str | Path | None):
        self.path = Path(path) if path is not None else None
        self._lock = threading.Lock()
        self.data: dict[str, str] = {}
        if self.path is not None and self.path.is_file():
            try:
                if self.path.stat().st_size > MAX_CACHE_BYTES:
                    raise ConfigError(f"LLM response cache {self.path}: larger than {MAX_CACHE_BYTES >> 20} MiB; "
                                      "delete it or pass another file")
                data = json.loads(self.path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:  # ValueError: JSON, huge ints
                if isinstance(exc, ConfigError):
                    raise
                raise ConfigError(f"LLM response cache {self.path}: unreadable ({type(exc).__name__}: "
                                  f"{str(exc)[:200]}); delete it or pass another file") from None
            if not isinstance(data, dict):
                raise ConfigError(f"LLM response cache {self.path}: expected a JSON object")
            self.data = data

    @staticmethod
    def key(model: str, prompt: str, image: np.ndarray | None) -> str:
        h = hashlib.sha256(model.encode())
        h.update(prompt.encode())
        if image is not None:
            h.update(np.ascontiguousarray(image).tobytes())
        return h.hexdigest()

    def get(self, key: str) -> str | None:
        """The cached reply, or None; an entry that is not text (a hand-edited or damaged file) is ignored."""
        reply = self.data.get(key)
        return reply if isinstance(reply, str) else None

    def put(self, key: str, reply: str) -> None:
        with self._lock:
            self.data[key] = reply
            if self.path is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                tmp = self.path.with_suffix(self.path.suffix + ".tmp")
                tmp.write_text(json.dumps(self.data, indent=1, sort_keys=True), encoding="utf-8")
                os.replace(tmp, self.path)


def _describe_scene(state: SceneState) -> str:
    lines = ["Objects (name; aliases; colour; shape; footprint size in m; current pose x, y in m, yaw in deg):"]
    for obj in state.scene.objects:
        pose = state.pose(obj.name)
        lo, hi = obj.footprint(pose).min(0), obj.footprint(pose).max(0)
        parts = f"; parts: {', '.join(f'{m.name} at {list(m.pos)}' for m in obj.landmarks)}" if obj.landmarks else ""
        lines.append(f"- {obj.name}; {', '.join(obj.aliases) or '-'}; {obj.color or '-'}; {obj.shape}; "
                     f"{hi[0] - lo[0]:.3f} x {hi[1] - lo[1]:.3f}; ({pose.x:.3f}, {pose.y:.3f}, "
                     f"{math.degrees(pose.yaw):.1f}){parts}")
    if state.scene.regions:
        lines.append("Regions (name; centre x, y; size in m):")
        lines += [f"- {r.name}; ({r.center[0]:.3f}, {r.center[1]:.3f}); {r.size[0]:.2f} x {r.size[1]:.2f}"
                  for r in state.scene.regions]
    if state.scene.people:
        lines.append("People (name; position x, y in m):")
        lines += [f"- {p.name}; ({p.position[0]:.2f}, {p.position[1]:.2f})" for p in state.scene.people]
    if state.last_object:
        lines.append(f"'it' refers to: {state.last_object}")
    hx, hy = state.scene.table.half_extents
    lines.append(f"The table spans x in [-{hx:.2f}, {hx:.2f}] and y in [-{hy:.2f}, {hy:.2f}] m.")
    return "\n".join(lines)


def build_prompt(text: str, state: SceneState, with_image: bool = False) -> str:
    """The instruction, the scene and the command."""
    schema = json.dumps(LLMResponse.model_json_schema(), separators=(",", ":"))
    image_note = "A camera image of the table is attached.\n" if with_image else ""
    return (
        "You turn commands for a robot that pushes objects on a table into target poses.\n"
        "Table frame: x away from the robot, y to the robot's left, metres; yaw in degrees, counter-clockwise "
        "seen from above.\n"
        f"{image_note}{_describe_scene(state)}\n"
        "Answer with one JSON object only, matching this JSON schema:\n"
        f"{schema}\n"
        "Use object names exactly as listed. If the command is ambiguous or names something not on the table, "
        "answer {\"clarify\": \"<question>\", \"candidates\": [...]} instead.\n"
        f"Command: {text}\nJSON:"
    )


_OBJECT_START = re.compile(r'\{\s*(?:"|\})')
"""Where a JSON object can start: a brace, then a key's quote or the closing brace."""


def _decode_at(decoder: json.JSONDecoder, reply: str, start: int) -> tuple[Any, int, int]:
    """``(value, end, cost)`` of the JSON value at ``start``, or ``(None, -1, cost)``; ``cost``: characters looked at.

    The value is decoded from a window of :data:`JSON_WINDOW_CHARS` first (an error message of the decoder
    costs as much as the text before it, so the whole reply is never handed over for junk); only when the
    window ended inside the value is the rest of the reply tried."""
    piece = reply[start:start + JSON_WINDOW_CHARS]
    try:
        value, end = decoder.raw_decode(piece)
        return value, start + end, end
    except json.JSONDecodeError as exc:
        cut = start + len(piece) < len(reply)
        if not (cut and (exc.pos >= len(piece) - 64 or exc.msg.startswith("Unterminated"))):
            return None, -1, exc.pos + 1
    except (ValueError, RecursionError):  # an integer with too many digits, nesting too deep
        return None, -1, len(piece)
    try:
        value, end = decoder.raw_decode(reply[start:])
        return value, start + end, end
    except (ValueError, RecursionError):
        return None, -1, len(reply) - start


def extract_json(reply: str) -> dict[str, Any]:
    """The first JSON object in ``reply`` (text around it is ignored); ValueError otherwise.

    Linear: the decoder tries each place an object can start (:data:`_OBJECT_START`) and stops at its
    first syntax error, on a bounded window; the characters all tries look at are capped at
    :data:`JSON_WORK_PER_CHAR` times the reply's length, so nested junk (``{"a":{"a":...``) cannot make
    it quadratic. An object nested in a value that is not one (``[{...}]``) counts."""
    if not isinstance(reply, str):
        raise ValueError(f"the reply is not text but {type(reply).__name__}")
    if len(reply) > MAX_REPLY_CHARS:
        raise ValueError(f"the reply has {len(reply)} characters; at most {MAX_REPLY_CHARS} are read")
    decoder = json.JSONDecoder()
    budget = JSON_WORK_PER_CHAR * len(reply) + 10_000
    for m in _OBJECT_START.finditer(reply):
        if budget <= 0:
            break
        value, _end, cost = _decode_at(decoder, reply, m.start())
        budget -= cost
        if isinstance(value, dict):
            return value
    raise ValueError(f"no JSON object in the reply: {reply[:200]!r}")


def _describe(exc: Exception) -> str:
    """One line for the retry prompt and the final error: every validation problem with its field."""
    if isinstance(exc, ValidationError):
        return "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'reply'}: {e['msg'].removeprefix('Value error, ')}"
                         for e in exc.errors())
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _to_goals(reply: str, state: SceneState, text: str) -> GoalSet:
    data = LLMResponse.model_validate(extract_json(reply))
    if data.clarify:
        raise ClarificationError(f"{data.clarify} candidates: {', '.join(data.candidates)}", text, data.candidates)
    if not data.goals:
        raise ValueError("the reply has no goals")
    goals = []
    poses = dict(state.poses)  # where each object is when the goal's turn comes
    for g in data.goals:
        try:
            obj = state.scene.object(g.object)
        except KeyError:
            raise ValueError(f"unknown object {g.object!r}; use one of {state.scene.object_names}") from None
        goal = MoveGoal(object=obj.name, x=g.x, y=g.y, yaw=math.radians(g.yaw_deg), explanation=g.explanation)
        outline = obj.footprint(goal.pose)
        if not on_table(state.scene, outline):
            raise ValueError(f"goal for {obj.name} at ({g.x}, {g.y}) puts it off the table")
        for other in state.scene.objects:
            if other.name == obj.name:
                continue
            depth = overlap_depth(outline, other.footprint(poses[other.name]))
            if depth > OVERLAP_TOLERANCE_M:
                at = poses[other.name]
                raise ValueError(f"goal for {obj.name} at ({g.x}, {g.y}) overlaps {other.name} at its pose "
                                 f"({at.x:.3f}, {at.y:.3f}) by {depth * 100:.1f} cm; choose a free place")
        poses[obj.name] = goal.pose
        goals.append(goal)
    return GoalSet(goals=goals, explanation=data.explanation, text=text)


Generate = Callable[[str, "np.ndarray | None"], str]


@register_parser("llm")
class LLMParser(GoalParser):
    """``model``: a local folder or a model name in the local HF cache (None: replay ``cache_file`` only).
    ``generate``: replaces the model call (prompt, image) -> reply, e.g. for a remote service or tests."""

    takes_images = True

    def __init__(self, model: str | None = None, cache_file: str | Path | None = None,
                 config: LLMConfig | None = None, generate: Generate | None = None):
        if model is None and cache_file is None and generate is None:
            raise ConfigError("the llm parser needs a model (local folder or cached name) or a response cache")
        self.model_ref = model
        self.config = config or LLMConfig()
        if self.config.max_retries < 0:
            raise ConfigError(f"LLMConfig.max_retries must be >= 0, got {self.config.max_retries}")
        self.cache = ResponseCache(cache_file)
        self._generate = generate
        self._loaded: tuple[Any, Any, bool] | None = None
        self.calls = 0
        """Model calls made (cache hits excluded)."""

    # ------------------------------------------------------------------ model
    def _load(self) -> tuple[Any, Any, bool]:
        if self._loaded is not None:
            return self._loaded
        if self.model_ref is None:
            raise ConfigError("the llm parser has no model, only a response cache, and this prompt is not cached")
        os.environ.setdefault("HF_HUB_OFFLINE", "1")
        from transformers import AutoConfig  # lazy: the language models load only when a parser needs them

        ref = self.model_ref
        try:
            cfg = AutoConfig.from_pretrained(ref, local_files_only=True)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"llm model {ref!r}: not found locally ({exc.__class__.__name__}); pass a folder "
                              "with config.json or a model already in the Hugging Face cache - models are never "
                              "downloaded at run time") from None
        vision = getattr(cfg, "vision_config", None) is not None
        if vision:
            from transformers import (  # lazy: the language models load only when a parser needs them
                AutoModelForImageTextToText,
                AutoProcessor,
            )

            proc = AutoProcessor.from_pretrained(ref, local_files_only=True)
            model = AutoModelForImageTextToText.from_pretrained(ref, local_files_only=True)
        else:
            from transformers import (  # lazy: the language models load only when a parser needs them
                AutoModelForCausalLM,
                AutoTokenizer,
            )

            proc = AutoTokenizer.from_pretrained(ref, local_files_only=True)
            model = AutoModelForCausalLM.from_pretrained(ref, local_files_only=True)
        model.to(self.config.device).eval()
        self._loaded = (model, proc, vision)
        return self._loaded

    def _call_model(self, prompt: str, image: np.ndarray | None) -> str:
        if self._generate is not None:
            return self._generate(prompt, image)
        import torch  # lazy: torch loads only with a language model

        model, proc, vision = self._load()
        if vision and image is not None:
            from PIL import Image  # lazy: images are converted only for image models

            messages = [{"role": "user", "content": [{"type": "image"}, {"type": "text", "text": prompt}]}]
            chat = proc.apply_chat_template(messages, add_generation_prompt=True)
            inputs = proc(images=Image.fromarray(image), text=chat, return_tensors="pt")
        else:
            tok = proc.tokenizer if vision else proc
            if getattr(tok, "chat_template", None):
                chat = tok.apply_chat_template([{"role": "user", "content": prompt}], tokenize=False,
                                               add_generation_prompt=True)
            else:
                chat = prompt
            inputs = tok(chat, return_tensors="pt")
        inputs = {k: v.to(self.config.device) for k, v in inputs.items()}
        tok = proc.tokenizer if vision else proc
        with torch.no_grad():
            out = model.generate(**inputs, max_new_tokens=self.config.max_new_tokens, do_sample=False,
                                 pad_token_id=tok.pad_token_id if tok.pad_token_id is not None else tok.eos_token_id)
        new = out[0, inputs["input_ids"].shape[1]:]
        return tok.decode(new, skip_special_tokens=True)

    # ------------------------------------------------------------------ parse
    def parse(self, text: str, state: SceneState, image: np.ndarray | None = None) -> GoalSet:
        prompt = build_prompt(text, state, image is not None)
        errors: list[str] = []
        model_id = self.model_ref or "<replay>"
        for _attempt in range(self.config.max_retries + 1):
            p = prompt if not errors else (f"{prompt}\nYour previous answer was invalid: {errors[-1]}\n"
                                           "Answer again with valid JSON only.\nJSON:")
            key = ResponseCache.key(model_id, p, image)
            reply = self.cache.get(key)
            if reply is None:
                reply = self._call_model(p, image)
                self.calls += 1
                self.cache.put(key, reply)
            try:
                return _to_goals(reply, state, text)
            except ClarificationError:
                raise
            except (ValueError, ValidationError) as exc:
                errors.append(_describe(exc)[:300])
        raise ConfigError(f"the llm parser got no valid goals for {text!r} after {len(errors)} attempt(s): "
                          + " | ".join(errors))
