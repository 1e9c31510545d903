"""Plumbing of the LLM parser: loading a local model, prompting, validation, bounded retries, replay cache.

The model here is a tiny *random* GPT-2 built in a temporary folder, so its replies are noise: these tests
check the plumbing (offline loading, retry and validation paths, the cache), not the quality of any model.
"""

from __future__ import annotations

import json
import time

import pytest

from hardware.errors import ConfigError
from tasks import ClarificationError, get_parser, parse_command
from tasks.parsing.llm import LLMConfig, LLMParser, build_prompt, extract_json

VALID = '{"goals": [{"object": "big can", "x": 0.3, "y": -0.2, "yaw_deg": 0}], "explanation": "forward"}'


@pytest.fixture(scope="module")
def tiny_gpt2(tmp_path_factory):
    """A 1-layer random GPT-2 and a byte-level BPE tokenizer saved to a local folder."""
    import torch
    from tokenizers import ByteLevelBPETokenizer
    from transformers import GPT2Config, GPT2LMHeadModel, PreTrainedTokenizerFast

    folder = tmp_path_factory.mktemp("tiny_gpt2")
    bpe = ByteLevelBPETokenizer()
    bpe.train_from_iterator(['{"goals": [{"object": "book", "x": 0.1, "y": 0.2}]}', "move the book to region 1"] * 20,
                            vocab_size=300, min_frequency=1, special_tokens=["<|endoftext|>"])
    tok = PreTrainedTokenizerFast(tokenizer_object=bpe, eos_token="<|endoftext|>", pad_token="<|endoftext|>")
    tok.save_pretrained(folder)
    torch.manual_seed(0)
    cfg = GPT2Config(vocab_size=len(tok), n_positions=4096, n_embd=16, n_layer=1, n_head=2)
    GPT2LMHeadModel(cfg).save_pretrained(folder)
    return folder


def test_random_model_is_loaded_locally_and_retries_are_bounded(tiny_gpt2, desk_state, tmp_path):
    cache = tmp_path / "replies.json"
    parser = LLMParser(model=str(tiny_gpt2), cache_file=cache, config=LLMConfig(max_retries=1, max_new_tokens=8))
    with pytest.raises(ConfigError, match=r"no valid goals .* after 2 attempt\(s\)"):
        parser.parse("move the book to region 1", desk_state)
    assert parser.calls == 2  # one try + one retry, then it gives up
    stored = json.loads(cache.read_text())
    assert len(stored) == 2 and all(isinstance(v, str) for v in stored.values())
    # replay: the same prompts come from the cache; the model is not called again
    again = LLMParser(model=str(tiny_gpt2), cache_file=cache, config=LLMConfig(max_retries=1, max_new_tokens=8))
    with pytest.raises(ConfigError, match="after 2 attempt"):
        again.parse("move the book to region 1", desk_state)
    assert again.calls == 0


def test_invalid_replies_are_retried_with_the_error(desk_state):
    replies = iter(["no json here", '{"goals": [{"object": "piano", "x": 0, "y": 0}]}',
                    '{"goals": [{"object": "book", "x": 2.0, "y": 0}]}', VALID])
    prompts = []

    def fake(prompt, image):
        prompts.append(prompt)
        return next(replies)

    parser = LLMParser(generate=fake, config=LLMConfig(max_retries=3))
    gs = parser.parse("push the big can 10 cm forward", desk_state)
    assert [(g.object, g.x, g.y) for g in gs.goals] == [("large can", 0.3, -0.2)]  # alias resolved to the name
    assert parser.calls == 4
    assert "unknown object 'piano'" in prompts[2] and "off the table" in prompts[3]


def test_clarification_reply_and_replay_only(desk_state, tmp_path):
    reply = '{"clarify": "which can?", "candidates": ["large can", "small can"]}'
    cache = tmp_path / "c.json"
    parser = LLMParser(generate=lambda p, i: reply, cache_file=cache)
    with pytest.raises(ClarificationError, match="which can\\? candidates: large can, small can") as info:
        parse_command("move the can", desk_state, parser)
    assert info.value.candidates == ["large can", "small can"]
    replay = get_parser("llm", cache_file=cache)  # no model: replay only (the key has no model name)
    with pytest.raises(ConfigError, match="not cached"):
        replay.parse("move the book", desk_state)


def test_prompt_and_json_extraction(desk_state):
    prompt = build_prompt("move the book", desk_state)
    assert "large can; big can; silver; cylinder" in prompt and "region 1" in prompt and '"goals"' in prompt
    assert extract_json('Sure! {"goals": [{"object": "a", "x": 1, "y": {"n": 2}}]} done')["goals"][0]["x"] == 1
    with pytest.raises(ValueError, match="no JSON object"):
        extract_json("{not json")


def test_missing_model_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="never downloaded at run time"):
        LLMParser(model=str(tmp_path / "nope"))._load()
    with pytest.raises(ConfigError, match="needs a model"):
        LLMParser()


def test_run_command_gives_image_models_the_camera_image(sim, desk):
    """An image-taking parser gets the elbow camera's frame; nothing moves when the reply clarifies."""
    import numpy as np

    from tasks import run_command

    class StillCamera:  # stands in for the elbow camera (no offscreen rendering needed)
        def capture_color(self):
            return np.full((4, 6, 3), 7, dtype=np.uint8)

        def close(self):
            pass

    seen = []

    def fake(prompt, image):
        seen.append(image)
        return '{"clarify": "which can?", "candidates": ["large can", "small can"]}'

    world, rig = sim
    rig.cameras["elbow"] = StillCamera()
    t0 = world.time
    with pytest.raises(ClarificationError):
        run_command(rig, "move the can", LLMParser(generate=fake))
    del rig.cameras["elbow"]
    assert world.time == t0
    assert seen[0].shape == (4, 6, 3) and int(seen[0][0, 0, 0]) == 7


def _reply_parser(*replies, retries=0):
    it = iter(replies)
    return LLMParser(generate=lambda p, i: next(it), config=LLMConfig(max_retries=retries))


@pytest.mark.parametrize("goal, fragment", [
    ('{"object": "book", "x": -0.15, "y": -0.22, "yaw_deg": 1e300}', "the angle 'yaw_deg 1e+300'"),
    ('{"object": "book", "x": -0.15, "y": -0.22, "yaw_deg": 400}', "at most 360 degrees"),
    ('{"object": "book", "x": 1e308, "y": 0}', "less than or equal to 10"),
    ('{"object": "book", "x": "0.1", "y": 0}', "valid number"),
    ('{"object": "book", "x": true, "y": 0}', "valid number"),
    ('{"object": "book", "x": NaN, "y": 0}', "finite number"),
    ('{"object": "book", "x": 0.05, "y": 0.0}', "overlaps keyboard at its pose (0.050, 0.000)"),
])
def test_llm_replies_get_the_same_number_checks(desk_state, goal, fragment):
    parser = _reply_parser('{"goals": [' + goal + ']}')
    with pytest.raises(ConfigError, match="no valid goals") as info:
        parser.parse("move the book", desk_state)
    assert fragment in str(info.value)
    if "overlaps" in fragment:
        assert "goal for book" in str(info.value)  # names both objects


def test_a_goal_may_use_a_place_an_earlier_goal_freed(desk_state):
    reply = ('{"goals": [{"object": "keyboard", "x": 0.05, "y": 0.33}, {"object": "book", "x": 0.05, "y": 0.0}]}')
    gs = _reply_parser(reply).parse("swap", desk_state)
    assert [(g.object, g.x, g.y) for g in gs.goals] == [("keyboard", 0.05, 0.33), ("book", 0.05, 0.0)]
    reply_wrong_order = ('{"goals": [{"object": "book", "x": 0.05, "y": 0.0}, '
                         '{"object": "keyboard", "x": 0.05, "y": 0.33}]}')
    with pytest.raises(ConfigError, match="overlaps keyboard"):
        _reply_parser(reply_wrong_order).parse("swap", desk_state)


@pytest.mark.parametrize("junk", ["{" * 100_000, '{"a":' * 20_000, '{"a": "' * 15_000, "x" * 100_000,
                                  "[" * 50_000 + '{"goals": 1', '{"a": ' + "9" * 100_000 + "}"])
def test_json_extraction_is_linear_on_a_100_kb_reply(junk):
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="no JSON object"):
        extract_json(junk)
    assert time.perf_counter() - t0 < 0.5
    t0 = time.perf_counter()
    if junk.startswith('{"a":{'):  # 20000 nested objects: the bounded search gives up before the real one
        with pytest.raises(ValueError, match="no JSON object"):
            extract_json(junk + ' then {"goals": []}')
    else:
        assert extract_json(junk + ' then {"goals": []}') == {"goals": []}
    assert time.perf_counter() - t0 < 0.5


def test_json_extraction_finds_the_object_after_junk_and_skips_non_objects():
    assert extract_json("x" * 100_000 + ' {"goals": []} tail') == {"goals": []}
    assert extract_json('[1, {"no": 1}] and {"goals": [2]}') == {"no": 1}
    assert extract_json('{bad} {"goals": [3]}') == {"goals": [3]}
    with pytest.raises(ValueError, match="at most"):
        extract_json("{" * 1_000_001)


def test_non_string_cache_entries_are_ignored(desk_state, tmp_path):
    from tasks.parsing.llm import ResponseCache

    cache = tmp_path / "c.json"
    key = ResponseCache.key("<replay>", build_prompt("move the book", desk_state), None)
    cache.write_text(json.dumps({key: {"goals": "not a string"}}))
    with pytest.raises(ConfigError, match="not cached"):  # ignored: replay-only has nothing to give
        LLMParser(cache_file=cache).parse("move the book", desk_state)
    parser = LLMParser(cache_file=cache, generate=lambda p, i: VALID)
    assert parser.parse("move the book", desk_state).goals[0].object == "large can" and parser.calls == 1
    assert isinstance(json.loads(cache.read_text())[key], str)  # replaced by the real reply


@pytest.mark.parametrize("content", ['{"k": ' + "9" * 5000 + "}", "[" * 100_000, '{"k": NaN', b"\xff\xfe"])
def test_unreadable_cache_files_are_config_errors(tmp_path, content):
    cache = tmp_path / "c.json"
    cache.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(ConfigError, match="LLM response cache .* unreadable"):
        LLMParser(cache_file=cache)
