"""Checkpoints round-trip bit-exactly, never unpickle, and reject corrupt or mismatched files clearly."""

from __future__ import annotations

import json

import pytest
import torch

from dexmove.nets import build_net, load_checkpoint, preset, save_checkpoint
from dexmove.nets.checkpoint import WEIGHTS, load_train_state, save_train_state
from dexmove.nets.configs import config_from_dict, config_to_dict
from dexmove.nets.features import policy_hist_dim
from hardware.errors import ConfigError, RegistryError


@pytest.mark.parametrize("network", ["policy", "tafonet", "contact"])
def test_checkpoint_round_trips_bit_exactly(tmp_path, fitted, network):
    net, _ = fitted(network)
    save_checkpoint(tmp_path / "ck", network, net, net.cfg, {"stores": [{"episodes": 10}]}, {"step": 7})
    loaded, meta = load_checkpoint(tmp_path / "ck", network)
    assert meta["progress"]["step"] == 7 and meta["dataset"]["stores"][0]["episodes"] == 10
    a, b = net.state_dict(), loaded.state_dict()
    assert set(a) == set(b)
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert bool(loaded.norm.fitted)
    assert loaded.cfg == net.cfg
    assert not loaded.training


def test_config_round_trip_and_validation():
    for net in ("policy", "tafonet", "contact"):
        for name in ("small", "paper"):
            cfg = preset(net, name)
            assert config_from_dict(net, json.loads(json.dumps(config_to_dict(cfg)))) == cfg
    with pytest.raises(ConfigError, match=r"unknown field\(s\) \['d_modle'\].*known:.*d_model"):
        config_from_dict("policy", {"d_modle": 3})
    with pytest.raises(ConfigError, match="cross_finger: expected true/false"):
        config_from_dict("tafonet", {"cross_finger": "no"})
    with pytest.raises(RegistryError, match=r"unknown config preset 'huge'.*\['small', 'paper'\]"):
        preset("policy", "huge")
    assert preset("contact", "paper").mlp_widths == (128, 128, 512, 1024, 1024)
    assert build_net("contact", preset("contact", "paper")).pointnet.out_dim == 1024


def test_corrupt_and_mismatched_checkpoints_are_config_errors(tmp_path):
    net = build_net("tafonet", preset("tafonet", "small"))
    ck = save_checkpoint(tmp_path / "ck", "tafonet", net, net.cfg)
    with pytest.raises(ConfigError, match="holds a 'tafonet' network, expected 'policy'"):
        load_checkpoint(ck, "policy")
    with pytest.raises(ConfigError, match="not a DexMove checkpoint"):
        load_checkpoint(tmp_path / "nothing")
    # a config that does not fit the weights
    meta = json.loads((ck / "checkpoint.json").read_text())
    meta["config"]["d_model"] = 64
    (ck / "checkpoint.json").write_text(json.dumps(meta))
    with pytest.raises(ConfigError, match="weights do not fit the configured network: shape mismatch"):
        load_checkpoint(ck)
    # flipped bytes in the weights
    ck = save_checkpoint(tmp_path / "ck2", "tafonet", net, net.cfg)
    raw = bytearray((ck / WEIGHTS).read_bytes())
    raw[-10] ^= 0xFF
    (ck / WEIGHTS).write_bytes(bytes(raw))
    with pytest.raises(ConfigError, match="SHA-256"):
        load_checkpoint(ck)
    # a truncated weights file without a recorded hash
    meta = json.loads((ck / "checkpoint.json").read_text())
    meta.pop("weights_sha256")
    (ck / "checkpoint.json").write_text(json.dumps(meta))
    (ck / WEIGHTS).write_bytes(bytes(raw[:100]))
    with pytest.raises(ConfigError, match="corrupt weights file"):
        load_checkpoint(ck)
    (ck / "checkpoint.json").write_text("{not json")
    with pytest.raises(ConfigError, match="corrupt checkpoint description"):
        load_checkpoint(ck)


def test_weights_file_holds_no_pickle(tmp_path):
    net = build_net("policy", preset("policy", "small"))
    ck = save_checkpoint(tmp_path / "ck", "policy", net, net.cfg)
    head = (ck / WEIGHTS).read_bytes()[:16]
    assert not head.startswith(b"\x80") and not head.startswith(b"PK")  # neither pickle nor torch zip
    assert sorted(p.name for p in ck.iterdir()) == ["checkpoint.json", "weights.safetensors"]


def test_train_state_round_trip(tmp_path):
    net = build_net("policy", preset("policy", "small"))
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    cond = {"hist": torch.randn(2, 5, policy_hist_dim(net.cfg.uses_command)), "hist_mask": torch.ones(2, 5), "target": torch.randn(2, 3),
            "force_plan": torch.randn(2, 5, 4)}
    net.flow_loss(torch.randn(2, 5, 73), cond).backward()
    opt.step()
    save_train_state(tmp_path, net, opt, {"step": 3})
    net2 = build_net("policy", preset("policy", "small"))
    opt2 = torch.optim.AdamW(net2.parameters(), lr=1e-3)
    assert load_train_state(tmp_path, net2, opt2)["step"] == 3
    for k, v in net.state_dict().items():
        assert torch.equal(v, net2.state_dict()[k])
    s1, s2 = opt.state_dict()["state"], opt2.state_dict()["state"]
    assert all(torch.equal(s1[i]["exp_avg_sq"], s2[i]["exp_avg_sq"]) for i in s1)
    other = build_net("policy", preset("policy", "paper"))
    with pytest.raises(ConfigError, match="does not match the configured network"):
        load_train_state(tmp_path, other, torch.optim.AdamW(other.parameters()))


@pytest.mark.parametrize("field, value, message", [
    ("d_model", 10**9, r"d_model must be an integer in \[1, 4096\]"),
    ("d_model", -4, r"d_model must be an integer"),
    ("heads", 5, r"d_model 48 must be divisible by heads 5"),
    ("temporal_layers", 10**6, r"temporal_layers must be an integer in \[1, 32\]"),
    ("drop_time", 7.0, r"drop_time must be a number in \[0, 1"),
    ("channel_weights", [1.0, 1.0], r"channel_weights must be 4 numbers"),
    ("t_p", 0, r"t_p must be an integer in \[1, 64\]"),
])
def test_a_hostile_network_config_is_refused_before_anything_is_allocated(tmp_path, monkeypatch, field, value, message):
    """checkpoint.json can ask for any size: sizes, divisibility and rates are checked before the network is built."""
    from dexmove.nets import checkpoint as ck_module

    net = build_net("tafonet", preset("tafonet", "small"))
    ck = save_checkpoint(tmp_path / "ck", "tafonet", net, net.cfg)
    meta = json.loads((ck / "checkpoint.json").read_text())
    meta["config"][field] = value
    (ck / "checkpoint.json").write_text(json.dumps(meta))
    built = []
    monkeypatch.setattr(ck_module, "build_net", lambda *a: built.append(a))
    with pytest.raises(ConfigError, match=message) as err:
        load_checkpoint(ck)
    assert str(ck / "checkpoint.json") in str(err.value)
    assert not built  # refused before a network of that size was allocated


def test_nan_weights_are_refused_at_load(tmp_path):
    net = build_net("tafonet", preset("tafonet", "small"))
    name = next(k for k, v in net.state_dict().items() if v.is_floating_point() and v.numel() > 1)
    with torch.no_grad():
        dict(net.named_parameters()).get(name, net.state_dict()[name]).view(-1)[0] = float("nan")
    ck = save_checkpoint(tmp_path / "ck", "tafonet", net, net.cfg)  # the recorded hash matches: only the check catches it
    with pytest.raises(ConfigError, match=r"hold NaN or inf"):
        load_checkpoint(ck)
