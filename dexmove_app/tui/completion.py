"""Command-line helpers: history (up/down) and completion of scene names (objects, aliases, regions, people).

:class:`NameCompleter` completes the *end* of what is typed: the longest run of trailing words that
starts a known name ("move the bl" -> "move the blue book" when "blue book" is a name; "to reg" ->
"to region 1"). Meta commands (``:layout``, ``:tidy``...) complete too. :class:`SceneSuggester` plugs
it into Textual's :class:`~textual.widgets.Input` (shown greyed, accepted with Tab or the right arrow).
"""

from __future__ import annotations

from collections.abc import Iterable

from textual.suggester import Suggester

from hardware.scene import Scene

__all__ = ["CommandHistory", "NameCompleter", "SceneSuggester", "scene_names"]


def scene_names(scene: Scene) -> list[str]:
    """Every name language may use for the scene: objects and aliases, regions, people (lower case)."""
    names: list[str] = []
    for obj in scene.objects:
        names += obj.all_names()
    names += [r.name for r in scene.regions] + [p.name for p in scene.people]
    return list(dict.fromkeys(n.lower() for n in names))


class NameCompleter:
    """Complete the trailing words of a command with one of ``names`` (case-insensitive)."""

    def __init__(self, names: Iterable[str], commands: Iterable[str] = ()):
        self.names = sorted(dict.fromkeys(n.lower() for n in names), key=lambda n: (len(n), n))
        self.commands = sorted(commands)

    def complete(self, text: str) -> str | None:
        """``text`` with its end completed, or None when no name (or meta command) fits."""
        if not text.strip():
            return None
        low = text.lower()
        if low.startswith(":") and " " not in low:
            for c in self.commands:
                if c.startswith(low) and c != low:
                    return text + c[len(low):]
            return None
        if text.endswith(" "):
            return None
        words = low.split(" ")
        for k in range(min(len(words), 4), 0, -1):  # the longest tail first: "region" beats "on"
            tail = " ".join(words[-k:])
            if not tail:
                continue
            for name in self.names:
                if name.startswith(tail) and name != tail:
                    return text + name[len(tail):]
        return None

    def candidates(self, prefix: str) -> list[str]:
        """Names starting with ``prefix`` (for listing)."""
        p = prefix.lower()
        return [n for n in self.names if n.startswith(p)]


class SceneSuggester(Suggester):
    """Textual suggester backed by a :class:`NameCompleter` (the completer can be swapped on a scene change)."""

    def __init__(self, completer: NameCompleter):
        super().__init__(use_cache=False, case_sensitive=True)
        self.completer = completer

    async def get_suggestion(self, value: str) -> str | None:
        return self.completer.complete(value)


class CommandHistory:
    """Entered commands, newest last; :meth:`older` / :meth:`newer` walk it like a shell's history."""

    def __init__(self, max_entries: int = 200):
        self.entries: list[str] = []
        self.max_entries = max_entries
        self._pos = 0
        self._draft = ""

    def add(self, text: str) -> None:
        text = text.strip()
        if text and (not self.entries or self.entries[-1] != text):
            self.entries.append(text)
            del self.entries[:-self.max_entries]
        self._pos = len(self.entries)
        self._draft = ""

    def older(self, current: str) -> str:
        """The entry before the current position (keeps ``current`` as the draft when leaving it)."""
        if self._pos == len(self.entries):
            self._draft = current
        if self._pos > 0:
            self._pos -= 1
        return self.entries[self._pos] if self.entries else current

    def newer(self) -> str:
        """The entry after the current position, or the draft past the newest."""
        if self._pos < len(self.entries):
            self._pos += 1
        return self.entries[self._pos] if self._pos < len(self.entries) else self._draft
