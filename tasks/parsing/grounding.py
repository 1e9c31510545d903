"""Ground object phrases against a scene: names, aliases, colours, shapes, categories, sizes, "it".

:func:`ground_objects` turns a noun phrase ("the blue book", "the big can", "the smaller one", "cans",
"it") into the scene objects it means. Words are matched lexically first (names and aliases, then
attribute filters); only a phrase whose noun matches nothing is matched fuzzily with the offline
sentence-embedding model (:mod:`tasks.parsing.embedding`). A phrase that matches nothing, or several
things when one was meant, raises :class:`~tasks.goals.ClarificationError` naming the candidates.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hardware.scene.polygon import polygon_area
from hardware.scene.schema import BoxObject, CylinderObject, ObjectBase

from ..goals import ClarificationError, SceneState

__all__ = ["GroundingConfig", "ground_object", "ground_objects", "normalize"]

ARTICLES = {"the", "a", "an", "this", "that", "these", "those", "my", "your", "please"}
PRONOUNS = {"it", "that", "this", "them", "its"}
GENERIC = {"one", "ones", "object", "objects", "thing", "things", "item", "items", "everything", "all", "stuff"}
BIG = {"big", "bigger", "biggest", "large", "larger", "largest", "huge", "tall", "taller", "tallest", "heavy",
       "heavier", "heaviest"}
SMALL = {"small", "smaller", "smallest", "little", "tiny", "short", "shorter", "shortest", "light", "lighter",
         "lightest", "mini"}
SHAPE_WORDS = {
    "box": {"box", "boxes", "boxy", "rectangular", "flat", "square", "block"},
    "cylinder": {"cylinder", "cylinders", "cylindrical", "round", "tube"},
}
COLOR_SYNONYMS = {"grey": "gray", "silver": "silver", "golden": "gold", "violet": "purple"}
COLOR_FAMILY = {"silver": "gray", "gray": "gray", "white": "white", "black": "black"}
"""Colours people use loosely: "the grey can" also finds a silver one."""


@dataclass(frozen=True)
class GroundingConfig:
    max_edits_short: int = 1
    """Edits (insert, delete, substitute, swap two neighbours) a word of up to ``long_word`` letters may be
    from a name, alias or category and still be read as it."""
    max_edits_long: int = 2
    """The same for longer words."""
    long_word: int = 6
    clarify_candidates: int = 3
    """How many objects a clarification offers, ranked by embedding similarity."""


def normalize(text: str) -> str:
    """Lower case, British/US spellings unified, punctuation other than ``.-`` stripped, single spaces."""
    t = text.lower().replace("colour", "color").replace("centre", "center").replace("grey", "gray")
    t = re.sub(r"[’']s\b", " 's", t)
    t = re.sub(r"[^a-z0-9.\-+'\s]", " ", t)
    return " ".join(t.split())


def _singular(word: str) -> str:
    if word.endswith("es") and word[:-2] in ("box", "glass"):
        return word[:-2]
    if word.endswith("s") and len(word) > 3 and not word.endswith("ss"):
        return word[:-1]
    return word


def _color_key(color: str | None) -> str | None:
    if not color:
        return None
    c = color.lower()
    return COLOR_FAMILY.get(c, c)


def _area(obj: ObjectBase) -> float:
    return abs(polygon_area(obj.local_footprint()))


def _size(obj: ObjectBase) -> float:
    """What "big" means: footprint area times height (m^3), so a taller can is bigger."""
    lo, hi = obj.local_bounds()
    return _area(obj) * float(hi[2] - lo[2])


def _shape_of(obj: ObjectBase) -> str:
    if isinstance(obj, CylinderObject):
        return "cylinder"
    if isinstance(obj, BoxObject):
        return "box"
    return obj.shape


def _names(objs: list[ObjectBase]) -> list[str]:
    return [o.name for o in objs]


def _find_names(words: list[str], objects: list[ObjectBase]) -> tuple[list[ObjectBase], set[int]]:
    """Objects whose name or alias appears in ``words`` (longest first, word-aligned), and the word
    positions used."""
    entries = sorted(((n.lower().split(), o) for o in objects for n in o.all_names()), key=lambda e: -len(e[0]))
    used: set[int] = set()
    found: list[ObjectBase] = []
    for toks, obj in entries:
        for i in range(len(words) - len(toks) + 1):
            span = set(range(i, i + len(toks)))
            if span & used:
                continue
            if [_singular(w) for w in words[i:i + len(toks)]] == [_singular(t) for t in toks]:
                used |= span
                if obj not in found:
                    found.append(obj)
    return found, used


def ground_objects(phrase: str, state: SceneState, plural_ok: bool = False,
                   cfg: GroundingConfig | None = None) -> list[ObjectBase]:
    """The objects ``phrase`` refers to. With ``plural_ok`` a phrase may mean several ("the cans",
    "everything"); otherwise exactly one or a :class:`ClarificationError`."""
    cfg = cfg or GroundingConfig()
    scene = state.scene
    words = [w for w in normalize(phrase).split() if w not in ARTICLES]
    words = [w for w in words if w != "'s"]
    all_objs = list(scene.objects)
    if not words:
        raise ClarificationError(f"which object? the command names none; candidates: {', '.join(_names(all_objs))}",
                                 phrase, _names(all_objs))
    if len(words) == 1 and words[0] in PRONOUNS:
        if state.last_object is None:
            raise ClarificationError(f"what does {words[0]!r} refer to? no object was mentioned before; "
                                     f"candidates: {', '.join(_names(all_objs))}", phrase, _names(all_objs))
        return [scene.object(state.last_object)]

    named, used = _find_names(words, all_objs)
    rest = [w for i, w in enumerate(words) if i not in used]
    colors = {_color_key(o.color) for o in all_objs if o.color}
    want_color = {_color_key(COLOR_SYNONYMS.get(w, w)) for w in rest} & colors
    exact_color = {COLOR_SYNONYMS.get(w, w) for w in rest} & {(o.color or "").lower() for o in all_objs}
    want_big = any(w in BIG for w in rest)
    want_small = any(w in SMALL for w in rest)
    want_shapes = {s for s, ws in SHAPE_WORDS.items() if set(rest) & ws}
    categories = {(o.category or "").lower() for o in all_objs} - {""}
    name_tokens = {_singular(t) for o in all_objs for n in o.all_names() for t in n.lower().split()}
    nouns = [w for w in rest if w not in BIG | SMALL and _color_key(COLOR_SYNONYMS.get(w, w)) not in colors
             and not any(w in ws for ws in SHAPE_WORDS.values()) and w not in ("and", "of", "with", "other")]
    plural = plural_ok and (any(w.endswith("s") and _singular(w) != w for w in words) or "all" in words
                            or "everything" in words)

    if named:
        cands = named
        if want_color:
            cands = [o for o in cands if _color_key(o.color) in want_color]
            if not cands:
                described = ", ".join(f"{o.name} is {o.color or 'uncoloured'}" for o in named)
                raise ClarificationError(f"no {' '.join(words)} in the scene ({described})", phrase, _names(named))
    else:
        cands = all_objs
        unknown = []
        for w in nouns:
            s = _singular(w)
            if w in GENERIC or s in GENERIC:
                if w in ("one", "ones") and state.last_object and not (want_color or want_shapes):
                    last = scene.object(state.last_object)
                    same = [o for o in all_objs if last.category and o.category == last.category]
                    cands = same or cands
                continue
            if s in categories:
                cands = [o for o in cands if (o.category or "").lower() == s]
            elif s in name_tokens:
                cands = [o for o in cands if s in {_singular(t) for n in o.all_names() for t in n.lower().split()}]
            else:
                unknown.append(w)
        matched = [w for w in nouns if w not in unknown]
        if unknown and not matched:  # nothing the phrase names is known: a spelling, or a question
            cands = _spelled(unknown, cands, state, cfg) or _clarify(" ".join(words), state, cfg, cands)
        if want_color:
            exact = [o for o in cands if (o.color or "").lower() in exact_color]
            cands = exact or [o for o in cands if _color_key(o.color) in want_color]
        if want_shapes:
            cands = [o for o in cands if _shape_of(o) in want_shapes]
        if not cands:
            raise ClarificationError(f"nothing in the scene is {' '.join(words)!r}; objects: "
                                     f"{', '.join(_names(all_objs))}", phrase, _names(all_objs))
    if (want_big or want_small) and len(cands) > 1:
        key = max if want_big else min
        if plural and len(cands) > 2:
            ranked = sorted(cands, key=_size, reverse=want_big)
            return ranked[: len(ranked) // 2]
        return [key(cands, key=_size)]
    if plural:
        return cands
    if len(cands) > 1:
        what = " ".join(words)
        raise ClarificationError(f"which {what}? candidates: {', '.join(_names(cands))}", phrase, _names(cands))
    return cands


def ground_object(phrase: str, state: SceneState, cfg: GroundingConfig | None = None) -> ObjectBase:
    """The one object ``phrase`` refers to (see :func:`ground_objects`)."""
    return ground_objects(phrase, state, False, cfg)[0]


def _descriptions(obj: ObjectBase) -> list[str]:
    color = f"{obj.color} " if obj.color else ""
    out = [f"{color}{n}" for n in obj.all_names()] + list(obj.all_names())
    if obj.category:
        out.append(f"{color}{obj.category}")
    return out


def edit_distance(a: str, b: str) -> int:
    """Optimal string alignment distance: insertions, deletions, substitutions and swaps of neighbours."""
    d = [[0] * (len(b) + 1) for _ in range(len(a) + 1)]
    for i in range(len(a) + 1):
        d[i][0] = i
    for j in range(len(b) + 1):
        d[0][j] = j
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            cost = 0 if a[i - 1] == b[j - 1] else 1
            d[i][j] = min(d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                d[i][j] = min(d[i][j], d[i - 2][j - 2] + 1)
    return d[len(a)][len(b)]


def _words_of(obj: ObjectBase) -> set[str]:
    words = {_singular(t) for n in obj.all_names() for t in n.lower().split()}
    if obj.category:
        words.add(_singular(obj.category.lower()))
    return words


def _spelled(unknown: list[str], objs: list[ObjectBase], state: SceneState, cfg: GroundingConfig) -> list[ObjectBase]:
    """The one object among ``objs`` whose name, alias or category every unknown word is a misspelling of
    (the nearest within the edit limits, unique); [] when there is none or it is ambiguous. Adds a
    "did you mean" note to ``state``."""
    hits: list[ObjectBase] = []
    read_as: dict[str, str] = {}
    for obj in objs:
        ok = True
        for w in unknown:
            s = _singular(w)
            limit = cfg.max_edits_short if len(s) <= cfg.long_word else cfg.max_edits_long
            best = min(((edit_distance(s, t), t) for t in _words_of(obj)), default=(limit + 1, ""))
            if best[0] > limit or len(s) < 3:
                ok = False
                break
            read_as[w] = best[1]
        if ok:
            hits.append(obj)
    if len(hits) != 1:
        return []
    obj = hits[0]
    said = " ".join(unknown)
    state.notes.append(f"did you mean {obj.name!r}? ({said!r} was read as {obj.name!r})")
    return hits


def _clarify(query: str, state: SceneState, cfg: GroundingConfig, objs: list[ObjectBase]) -> list[ObjectBase]:
    """Raise a ClarificationError for a word the scene does not have, offering the objects it is closest to
    in embedding space (a semantic neighbour is a question, never a substitution)."""
    from .embedding import similarity  # lazy: the language models load only when a parser needs them

    pool = objs if objs else list(state.scene.objects)
    ranked = sorted(pool, key=lambda o: -float(similarity(query, _descriptions(o)).max()))
    offer = _names(ranked[: cfg.clarify_candidates])
    raise ClarificationError(f"there is no {query!r} on this desk; did you mean {' or '.join(offer)}? objects in "
                             f"scene {state.scene.name!r}: {', '.join(state.scene.object_names)}", query, offer)
