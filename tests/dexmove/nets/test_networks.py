"""The three networks: they overfit a tiny batch, the causal mask holds, dropout acts only in training,
the memory cache and the traces change nothing, and predictions transform with the scene."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from dexmove.nets import build_net, euler_integrate, preset
from dexmove.nets.configs import SetAbstractionConfig
from dexmove.nets.features import policy_hist_dim
from dexmove.nets.frames import rot6d_to_matrix
from dexmove.nets.tafonet import force_from_field, mean_marker_gap_m, temporal_causal_mask


def _overfit(net, batch, steps: int, lr: float = 3e-3) -> tuple[float, float]:
    net = copy.deepcopy(net).train()
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    losses = []
    for _ in range(steps):
        g = torch.Generator().manual_seed(0)  # the same noise, times and dropout masks every step
        loss = net.loss(batch, g)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return losses[0], min(losses[-10:])


TINY = {
    "policy": {"d_model": 32, "heads": 2},
    "tafonet": {"d_model": 32, "heads": 2},
    "contact": {"num_points": 128, "mlp_widths": (64, 64, 128), "global_widths": (64, 128),
                "sa": (SetAbstractionConfig(32, 0.04, 8, (16, 32)), SetAbstractionConfig(8, 0.08, 8, (32, 64)))},
}


@pytest.mark.parametrize("network,steps", [("policy", 120), ("tafonet", 120), ("contact", 120)])
def test_each_network_overfits_a_tiny_batch(fitted, network, steps):
    net, batch = fitted(network, **TINY[network])
    first, last = _overfit(net, batch, steps)
    assert np.isfinite(first) and last < first / 10, (first, last)


def test_temporal_mask_lets_a_time_see_only_itself_and_the_past():
    m = temporal_causal_mask(2, 1, 3)  # times 0,0,0,1,1,1,2,2,2
    assert m.shape == (9, 9)
    assert m[0, :3].all() and not m[0, 3:].any()  # time 0 sees all fingers at time 0 only
    assert m[4, :6].all() and not m[4, 6:].any()
    assert m[8].all()


def test_tafonet_history_outputs_ignore_later_frames(fitted):
    net, batch = fitted("tafonet")
    net = net.eval()
    cond, _ = net.prepare(batch)
    _, tokens = net(cond)
    changed = {**cond, "tactile": cond["tactile"].clone()}
    changed["tactile"][:, -1] = torch.rand_like(changed["tactile"][:, -1])  # the current frame
    pred2, tokens2 = net(changed)
    per_frame = 4  # fingers
    tp = net.cfg.t_p
    past = slice(0, (tp - 1) * per_frame)
    assert torch.equal(tokens[:, past], tokens2[:, past])
    assert not torch.allclose(tokens[:, (tp - 1) * per_frame:], tokens2[:, (tp - 1) * per_frame:])


def test_tafonet_dropout_only_in_training(fitted):
    net, batch = fitted("tafonet")
    cond, _ = net.prepare(batch)
    net = copy.deepcopy(net)
    torch.nn.init.normal_(net.head[1].weight, std=0.1)  # the untrained output layer is zero
    net.eval()
    a, _ = net(cond, torch.Generator().manual_seed(1))
    b, _ = net(cond, torch.Generator().manual_seed(2))
    assert torch.equal(a, b)
    net.train()
    c, _ = net(cond, torch.Generator().manual_seed(1))
    d, _ = net(cond, torch.Generator().manual_seed(2))
    e, _ = net(cond, torch.Generator().manual_seed(1))
    assert not torch.allclose(c, d)
    assert torch.equal(c, e)  # seeded
    net.cfg.drop_time = net.cfg.drop_finger = net.cfg.drop_marker = 0.0
    f, _ = net(cond, torch.Generator().manual_seed(1))
    assert torch.allclose(f, a, atol=1e-6)  # no dropout configured: training forward = eval forward


def test_policy_dropout_only_in_training():
    cfg = preset("policy", "small")
    cfg.dropout = 0.3
    net = build_net("policy", cfg)
    cond = {"hist": torch.randn(2, 5, policy_hist_dim(cfg.uses_command)), "hist_mask": torch.ones(2, 5),
            "target": torch.randn(2, 3), "force_plan": torch.randn(2, 5, 4)}
    x, t = torch.randn(2, 5, 73), torch.rand(2)
    net.eval()
    assert torch.equal(net(x, t, cond), net(x, t, cond))
    net.train()
    assert not torch.allclose(net(x, t, cond), net(x, t, cond))


def test_policy_memory_cache_matches_full_recomputation(fitted):
    net, batch = fitted("policy")
    net = net.eval()
    cond, _ = net.prepare(batch)
    x0 = torch.randn(cond["hist"].shape[0], *net.sample_shape, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        cached = net.sample(cond, 10, x0=x0)
        full = euler_integrate(lambda x, t: net(x, t, cond), x0, 10)
    assert torch.allclose(cached, full, atol=1e-5)


def _rigid(history, target, dx, dy, dyaw):
    """Move the whole scene by a planar rigid transform."""
    c, s = np.cos(dyaw), np.sin(dyaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    t = np.array([dx, dy, 0.0])
    h = dict(history)
    h["p_hand"] = history["p_hand"] @ R.T + t
    for sfx in ("", "_plan"):  # the commands move with the scene too
        if "wrist_pos" + sfx in history:
            h["wrist_pos" + sfx] = history["wrist_pos" + sfx] @ R.T + t
            r6 = history["wrist_rot6d" + sfx]
            h["wrist_rot6d" + sfx] = np.concatenate([r6[..., :3] @ R.T, r6[..., 3:] @ R.T], axis=-1)
    op = history["obj_pose"]
    h["obj_pose"] = np.concatenate([op[..., :2] @ R[:2, :2].T + t[:2], op[..., 2:] + dyaw], axis=-1)
    tg = np.concatenate([R[:2, :2] @ target[:2] + t[:2], [target[2] + dyaw]])
    return h, tg, R, t


def test_policy_predictions_move_with_the_scene(fitted):
    net, batch = fitted("policy")
    net = net.eval()
    history = {k[5:]: v[0].numpy() for k, v in batch.items() if k.startswith("hist.")}
    target = batch["ep.target"][0].numpy()
    g = batch["fut.force"][0].numpy()
    a = net.predict(history, target, g, seed=3)
    h2, t2, R, t = _rigid(history, target, 0.3, -0.2, 1.1)
    b = net.predict(h2, t2, g, seed=3)
    assert np.allclose(b["wrist_pos"], a["wrist_pos"] @ R.T + t, atol=1e-4)
    assert np.allclose(b["p_hand"], a["p_hand"] @ R.T + t, atol=1e-4)
    assert np.allclose(b["a_hand"], a["a_hand"], atol=1e-4)
    Ra = rot6d_to_matrix(torch.as_tensor(a["wrist_rot6d"])).numpy()
    Rb = rot6d_to_matrix(torch.as_tensor(b["wrist_rot6d"])).numpy()
    assert np.allclose(Rb, R @ Ra, atol=1e-4)
    assert np.allclose(Ra @ np.swapaxes(Ra, -1, -2), np.eye(3), atol=1e-5)  # outputs are rotations
    assert a["p_hand"].shape == (1, 5, 16, 3) and a["a_hand"].shape == (1, 5, 16)


def test_traced_inference_equals_eager(fitted):
    net, batch = fitted("policy")
    net = net.eval()
    history = {k[5:]: v[:2].numpy() for k, v in batch.items() if k.startswith("hist.")}
    args = (history, batch["ep.target"][:2].numpy(), batch["fut.force"][:2].numpy())
    a = net.predict(*args, seed=0, trace=True)
    b = net.predict(*args, seed=0, trace=False)
    for k in a:
        assert np.allclose(a[k], b[k], atol=1e-6), k
    # a trace sees weights loaded in place
    other = build_net("policy", net.cfg)
    net2 = copy.deepcopy(net)
    net2.predict(*args, seed=0)
    net2.load_state_dict({**other.state_dict(), **{k: v for k, v in net.state_dict().items() if "norm." in k}})
    c = net2.predict(*args, seed=0)
    assert not np.allclose(c["a_hand"], a["a_hand"])


def test_tafonet_predict_and_force_extraction(fitted):
    net, batch = fitted("tafonet")
    net = net.eval()
    out = net.predict(batch["hist.tactile"][:3].numpy(), batch["hist.obj_pose"][:3].numpy(),
                      batch["ep.target"][:3].numpy())
    assert out["tactile"].shape == (3, 5, 4, 33, 4) and out["force"].shape == (3, 5, 4)
    assert out["tactile"][..., 3].min() >= 0 and out["tactile"][..., 3].max() <= 1
    gap = mean_marker_gap_m()
    peak = out["tactile"][..., 3].max(-1)
    assert np.allclose(out["force"], np.where(peak > 0.02, 0.003 * peak + gap, 0.0), atol=1e-7)
    assert 0.0001 < gap < 0.0002  # the mean under-read of the deepest marker on a 12 mm cap
    v = torch.zeros(4, 33, 4)
    v[0, 5, 3] = 0.5
    v[1, :, 3] = 2.0  # clipped at full scale
    v[3, :, 3] = 0.01  # below MIN_PEAK: not pressing
    assert torch.allclose(force_from_field(v), torch.tensor([0.0015 + gap, 0.003 + gap, 0.0, 0.0]))


def test_tafonet_ablation_switches(fitted):
    net, batch = fitted("tafonet", use_shear=False)
    assert net.c_in == 1
    out = net.eval().predict(batch["hist.tactile"][:1].numpy(), batch["hist.obj_pose"][:1].numpy(),
                             batch["ep.target"][:1].numpy())
    assert np.all(out["tactile"][..., :3] == 0)
    cfg = preset("tafonet", "small")
    cfg.cross_finger = False
    assert len(build_net("tafonet", cfg).cross_blocks) == 0
    assert len(build_net("tafonet", preset("tafonet", "small")).cross_blocks) == 1


def test_contact_predictions_move_with_the_object(fitted):
    net, batch = fitted("contact")
    net = net.eval()
    pc, obj, tgt = batch["ep.point_cloud"][0].numpy(), batch["ep.obj_init"][0].numpy(), batch["ep.target"][0].numpy()
    a = net.predict(pc, obj, tgt, num_samples=2, seed=0)
    assert a.shape == (1, 2, 25)
    dyaw, t = 0.7, np.array([0.1, -0.3, 0.0])
    c, s = np.cos(dyaw), np.sin(dyaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    move = lambda p: np.concatenate([R[:2, :2] @ p[:2] + t[:2], [p[2] + dyaw]])  # noqa: E731
    b = net.predict(pc @ R.T + t, move(obj), move(tgt), num_samples=2, seed=0)
    assert np.allclose(b[..., :16], a[..., :16], atol=1e-4)
    assert np.allclose(b[..., 22:], a[..., 22:] @ R.T + t, atol=1e-4)


def test_policy_with_command_input_reads_the_command_offset(fitted):
    from dexmove.nets.configs import config_from_dict, config_to_dict

    net, batch = fitted("policy", command_input=True)
    net = net.eval()
    assert net.cfg.uses_command
    history = {k[5:]: v[0].numpy() for k, v in batch.items() if k.startswith("hist.")}
    target, g = batch["ep.target"][0].numpy(), batch["fut.force"][0].numpy()
    a = net.predict(history, target, g, seed=3)
    lagging = dict(history, wrist_pos_plan=history["wrist_pos"] + np.array([0.0, 0.0, -0.01]))
    b = net.predict(lagging, target, g, seed=3)
    assert not np.allclose(a["wrist_pos"], b["wrist_pos"], atol=1e-5)  # the command is an input
    no_cmd = {k: v for k, v in history.items() if not k.endswith("_plan")}
    exact = dict(history, **{f"{n}_plan": history[n] for n in ("a_hand", "wrist_pos", "wrist_rot6d")})
    # a history without commands reads as commanded exactly where measured
    np.testing.assert_allclose(net.predict(no_cmd, target, g, seed=3)["wrist_pos"],
                               net.predict(exact, target, g, seed=3)["wrist_pos"], atol=1e-6)
    # checkpoints written before the field existed (their JSON lacks it) are rebuilt without it
    old = config_to_dict(net.cfg)
    del old["command_input"]
    assert not config_from_dict("policy", old).uses_command
    assert config_from_dict("policy", config_to_dict(net.cfg)).uses_command
    assert fitted("policy")[0].cfg.uses_command is False


def test_policy_noise_scale_zero_samples_from_the_mean_start(fitted):
    net, batch = fitted("policy")
    net = net.eval()
    history = {k[5:]: v[0].numpy() for k, v in batch.items() if k.startswith("hist.")}
    args = (history, batch["ep.target"][0].numpy(), batch["fut.force"][0].numpy())
    a, b = net.predict(*args, seed=1, noise_scale=0.0), net.predict(*args, seed=2, noise_scale=0.0)
    np.testing.assert_allclose(a["wrist_pos"], b["wrist_pos"], atol=1e-6)  # no start noise: seed-free
    c, d = net.predict(*args, seed=1), net.predict(*args, seed=2)
    assert not np.allclose(c["wrist_pos"], d["wrist_pos"], atol=1e-6)
