"""Fuzz language commands with seeded mutations of valid ones (hostile numbers and units, signs, words
dropped or repeated, clauses doubled, Unicode): each is refused with a ConfigError - and then nothing moves
- or gives valid goals, within 2 s; a sample goes through `dexmove parse` (exit 0 or 2, no traceback)."""

from __future__ import annotations

import math
import random
import re
import zlib

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware.errors import ConfigError
from hardware.sim import build_sim
from tasks import run_command
from tasks.executor import TaskExecutor, TaskReport
from tasks.parsing import embedding
from tasks.placement import on_table

from .mutations import MAX_SECONDS, timed

runner = CliRunner()
N_CASES = 300
CLI_SAMPLE = 10

VALID = [
    "push the book 10 cm forward", "slide the book 5 cm to the right", "move the large can 15 mm left",
    "move the lego 5 cm towards the robot", "move the mouse to the left", "rotate the book by 45 degrees",
    "turn the keyboard 10 degrees clockwise", "rotate the lego to 0 degrees", "rotate the book a quarter turn",
    "move the book to region 1", "move the large can to the second region", "move the large can behind the keyboard",
    "put the small can in front of the keyboard", "put the mouse at (0.35, 0.15)", "hand the small can to the person",
    "move the book to region 1 and then rotate it by 90 degrees", "move the book 0.05 m back",
    "move the small can to region 1 and the large can to region 2", "sort the cans by size",
]
NUMBERS = ["nan", "NaN", "inf", "-inf", "infinity", "1e308", "-1e308", "1e-300", "1e999", "-10", "+10", "0", "-0",
           "10,5", "1,500", "1.2.3", "9" * 40, "9" * 5000, "0x10", "½", "١٠", "１０", "1/2", "10-20", "minus 5",
           "1e5", ".5", "5.", "3.14159265358979323846264338327950288", "1000", "-1e-5", "  7  "]
UNITS = ["cm", "mm", "m", "km", "ft", "CM", "Metres", "°", "rad", "degrees", "deg", "", "inches", "µm", "turns", "cms"]


def _mutate(text: str, rng: random.Random) -> str:
    words = text.split()
    kind = rng.choice(["number", "number", "number", "unit", "drop", "repeat", "clause", "sign", "unicode",
                       "insert"])
    nums = [i for i, w in enumerate(words) if re.fullmatch(r"[-+]?[\d.,()]+", w)]
    if kind == "number":
        if nums:
            words[rng.choice(nums)] = rng.choice(NUMBERS)
        else:
            words.insert(rng.randrange(len(words) + 1), f"{rng.choice(NUMBERS)} {rng.choice(UNITS)}")
    elif kind == "unit":
        units = [i for i, w in enumerate(words) if w in ("cm", "mm", "m", "degrees")]
        i = rng.choice(units) if units else rng.randrange(len(words))
        words[i] = rng.choice(UNITS)
    elif kind == "drop" and len(words) > 1:
        del words[rng.randrange(len(words))]
    elif kind == "repeat":
        i = rng.randrange(len(words))
        words.insert(i, words[i])
    elif kind == "clause":
        words += ["and", "then", *rng.choice(VALID).split()]
    elif kind == "sign" and nums:
        words[rng.choice(nums)] = "-" + words[rng.choice(nums)]
    elif kind == "unicode":
        i = rng.randrange(len(words))
        words[i] = words[i] + rng.choice(["\u200b", "\x00", "\ufeff", "é", "🙂", "\n", "°"])
    else:
        words.insert(rng.randrange(len(words) + 1), rng.choice(["by", "to", "of", "it", "the", "region", "back"]))
    return " ".join(words)


def _cases(n: int, seed: int) -> list[str]:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        text = rng.choice(VALID)
        for _ in range(rng.choice([1, 1, 2, 3])):
            text = _mutate(text, rng)
        out.append(text)
    return out


def _trigram_embedding(text: str) -> np.ndarray:
    """A deterministic stand-in for the sentence-embedding model: character trigrams hashed into 384 dims."""
    vec = np.zeros(384)
    padded = f"  {text} "
    for i in range(len(padded) - 2):
        vec[zlib.crc32(padded[i:i + 3].encode()) % 384] += 1.0
    vec /= max(np.linalg.norm(vec), 1e-12)
    vec.setflags(write=False)
    return vec


@pytest.fixture(scope="module")
def cheap_embeddings():
    """Fuzzy grounding runs on :func:`_trigram_embedding` instead of the neural model: its code path (thresholds,
    margins, clarifications) is fuzzed, while loading the model (tens of seconds on a busy 2-core machine) would
    take the whole fuzz budget; the model itself is tested in tests/tasks."""
    with pytest.MonkeyPatch.context() as m:
        m.setattr(embedding, "_embed_one", _trigram_embedding)
        yield


@pytest.fixture(scope="module")
def rig_and_executor(cheap_embeddings):
    """A simulated rig and an executor that records what it would run (nothing moves in this test)."""
    from hardware.scene import load_default_scene

    world, rig = build_sim(load_default_scene(), cameras=False)
    rig.connect()
    ran: list[list] = []

    class Recorder(TaskExecutor):
        def run(self, goals):
            ran.append(list(goals))
            return TaskReport(list(goals))

    yield world, rig, Recorder(rig), ran
    rig.close()


def test_fuzz_commands_refuse_or_give_valid_goals_and_refusals_move_nothing(rig_and_executor):
    world, rig, ex, ran = rig_and_executor
    t0, refused, accepted = world.time, 0, 0
    for i, text in enumerate(_cases(N_CASES, seed=7)):
        before = len(ran)
        result, error, seconds = timed(lambda t=text: run_command(rig, t, executor=ex))
        assert seconds < MAX_SECONDS, f"case {i} took {seconds:.1f} s: {text[:200]!r}"
        assert world.time == t0  # parsing never moves anything
        if error is not None:
            assert isinstance(error, ConfigError), f"case {i} {text[:200]!r}: {type(error).__name__}: {error}"
            assert len(ran) == before, f"case {i}: refused but the executor ran"
            refused += 1
            continue
        goals, _report = result
        assert len(ran) == before + 1
        for g in goals.goals:  # a valid result: finite, a scene object, on the table, yaw wrapped
            obj = rig.scene.object(g.object)
            assert all(math.isfinite(v) for v in (g.x, g.y, g.yaw)) and -math.pi <= g.yaw <= math.pi
            assert on_table(rig.scene, obj.footprint(g.pose))
        accepted += 1
    assert refused > N_CASES // 4 and accepted > N_CASES // 10
    # a sample through `dexmove parse` (in this test: the embedding model is loaded once per process)
    codes = set()
    for text in _cases(CLI_SAMPLE, seed=8):
        res, error, seconds = timed(lambda t=text: runner.invoke(app, ["parse", t, "--json"]))
        assert error is None and seconds < MAX_SECONDS * 2
        assert res.exception is None or isinstance(res.exception, SystemExit), (text, res.exception)
        assert res.exit_code in (0, 2), (text, res.output)
        codes.add(res.exit_code)
    assert codes == {0, 2}


