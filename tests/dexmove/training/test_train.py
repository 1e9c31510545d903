"""Training: the CLI end to end, validation and checkpoints, resume, error paths and DDP plumbing."""

from __future__ import annotations

import json
import os
import socket

import pytest
import torch
import torch.multiprocessing as mp
from typer.testing import CliRunner

from dexmove.nets import load_checkpoint
from dexmove.training import train
from dexmove.training.loop import lr_at
from dexmove_app.cli.main import app
from tests.dexmove.nets.conftest import one_thread  # noqa: F401 - autouse: one torch thread here too
from tests.dexmove.nets.synthetic import make_store

runner = CliRunner()


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return make_store(tmp_path_factory.mktemp("train") / "ds", episodes=12, frames=20)


def _cli(*args):
    return runner.invoke(app, ["train", *map(str, args)], catch_exceptions=False)


def test_train_cli_writes_checkpoint_and_resumes(data, tmp_path):
    out = tmp_path / "run"
    common = ["--data", data, "--out", out, "--batch-size", 16, "--val-every", 10]
    r = _cli("policy", *common, "--steps", 20, "--reflow-steps", 10, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["steps"] == 30 and res["final"]["step"] == 30 and res["final"]["phase"] == "reflow"
    net, meta = load_checkpoint(out, "policy")
    assert meta["progress"]["step"] == 30 and [h["step"] for h in meta["progress"]["history"]] == [10, 20, 30]
    assert meta["dataset"]["stores"][0]["episodes"] == 12
    # existing checkpoint without --resume
    r = _cli("policy", *common, "--steps", 20)
    assert r.exit_code == 2 and "--resume" in r.output
    # resume continues from step 30 to 40
    r = _cli("policy", *common, "--steps", 30, "--reflow-steps", 10, "--resume", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["final"]["step"] == 40
    assert [h["step"] for h in load_checkpoint(out)[1]["progress"]["history"]][-2:] == [30, 40]
    # resume on other data or as another network is refused
    other = make_store(tmp_path / "other", episodes=4, frames=12, seed=5)
    r = _cli("policy", "--data", other, "--out", out, "--resume", "--steps", 50)
    assert r.exit_code == 2 and "trained on other data" in r.output
    r = _cli("tafonet", "--data", data, "--out", out, "--resume")
    assert r.exit_code == 2 and "holds a 'policy' checkpoint" in r.output
    r = _cli("contact", "--data", tmp_path / "missing", "--out", tmp_path / "x")
    assert r.exit_code == 2 and "no DexMove dataset here" in r.output


def test_training_lowers_the_validation_loss(data, tmp_path):
    res = train("tafonet", [data], tmp_path / "t", steps=60, overrides={"batch_size": 16, "val_every": 20},
                progress=False)
    losses = [h["val_loss"] for h in res["history"]]
    assert len(losses) == 3 and losses[-1] < 0.5 * losses[0], losses
    res2 = train("tafonet", [data], tmp_path / "t2", steps=20, overrides={"batch_size": 16, "val_every": 20},
                 progress=False, variant={"use_shear": False})
    assert res2["final"]["val_loss"] > 0
    assert load_checkpoint(tmp_path / "t2")[0].cfg.use_shear is False


def test_lr_schedule_warms_up_then_decays():
    assert lr_at(0, 100, 1.0, 10) == pytest.approx(0.1)
    assert lr_at(9, 100, 1.0, 10) == pytest.approx(1.0)
    assert lr_at(100, 100, 1.0, 10) == pytest.approx(0.1)
    assert lr_at(50, 100, 1.0, 10) < lr_at(20, 100, 1.0, 10)


def _worker(rank: int, world: int, port: int, data: str, out: str, result_dir: str) -> None:
    os.environ.update(RANK=str(rank), WORLD_SIZE=str(world), LOCAL_RANK=str(rank), MASTER_ADDR="127.0.0.1",
                      MASTER_PORT=str(port))
    torch.set_num_threads(1)
    res = train("tafonet", [data], out, steps=4, progress=False,
                overrides={"batch_size": 4, "val_every": 4, "val_batches": 1, "norm_batches": 1})
    # each rank reads other batches, yet DDP keeps the weights identical: compare checksums
    with open(os.path.join(result_dir, f"rank{rank}.json"), "w") as f:
        json.dump({"checksum": res["param_checksum"], "world": res["world_size"]}, f)


def test_ddp_with_two_gloo_processes(data, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    mp.spawn(_worker, args=(2, port, str(data), str(tmp_path / "ddp"), str(tmp_path)), nprocs=2, join=True)
    res = [json.loads((tmp_path / f"rank{r}.json").read_text()) for r in range(2)]
    assert res[0]["world"] == res[1]["world"] == 2
    assert res[0]["checksum"] == res[1]["checksum"]
    assert load_checkpoint(tmp_path / "ddp")[1]["progress"]["step"] == 4


def test_set_overrides_network_fields_and_names_unknown_ones(data, tmp_path):
    out = tmp_path / "wide"
    r = _cli("policy", "--data", data, "--out", out, "--batch-size", 16, "--steps", 4, "--reflow-steps", 0,
             "--set", "d_model=32", "--set", "enc_layers=1", "--json")
    assert r.exit_code == 0, r.output
    net, meta = load_checkpoint(out, "policy")
    assert meta["config"]["d_model"] == 32 and meta["config"]["enc_layers"] == 1
    assert net.cfg.d_model == 32
    r = _cli("policy", "--data", data, "--out", tmp_path / "bad", "--steps", 4, "--set", "d_modle=32")
    assert r.exit_code == 2 and "d_modle" in r.output and "d_model" in r.output
    r = _cli("policy", "--data", data, "--out", tmp_path / "bad2", "--steps", 4, "--set", "d_model")
    assert r.exit_code == 2 and "FIELD=VALUE" in r.output


def test_init_fine_tunes_a_checkpoint_and_refuses_what_does_not_fit(data, tmp_path):
    from safetensors.torch import load_file

    base = tmp_path / "base"
    r = _cli("policy", "--data", data, "--out", base, "--batch-size", 16, "--steps", 40, "--reflow-steps", 0,
             "--val-every", 40, "--set", "d_model=32", "--set", "enc_layers=1", "--json")
    assert r.exit_code == 0, r.output
    base_val = json.loads(r.stdout)["final"]["val_loss"]
    other = make_store(tmp_path / "other", episodes=6, frames=20, seed=5)
    ft = tmp_path / "ft"
    # no --set: the network config is the checkpoint's (d_model 32, one encoder layer), not the preset's
    r = _cli("policy", "--data", other, "--out", ft, "--init", base, "--batch-size", 16, "--steps", 2,
             "--reflow-steps", 0, "--val-every", 1, "--json")
    assert r.exit_code == 0, r.output
    net, meta = load_checkpoint(ft, "policy")
    assert net.cfg.d_model == 32 and net.cfg.enc_layers == 1
    assert meta["progress"]["init"]["path"] == str(base)
    assert meta["progress"]["init"]["weights_sha256"] == load_checkpoint(base)[1]["weights_sha256"]
    assert meta["dataset"]["stores"][0]["episodes"] == 6
    # it starts from the checkpoint: after one step the weights are near the base's, far from a fresh net's
    w0, w1 = load_file(str(base / "weights.safetensors")), load_file(str(ft / "weights.safetensors"))
    fresh = tmp_path / "fresh"
    assert _cli("policy", "--data", other, "--out", fresh, "--batch-size", 16, "--steps", 2, "--reflow-steps", 0,
                "--set", "d_model=32", "--set", "enc_layers=1").exit_code == 0
    w2 = load_file(str(fresh / "weights.safetensors"))
    weights = [k for k in w0 if k.endswith(".weight") and w0[k].ndim == 2]

    def dist(a, b):
        return sum(float((a[k] - b[k]).norm()) for k in weights)

    assert dist(w1, w0) < 0.2 * dist(w2, w0)
    assert meta["progress"]["history"][0]["val_loss"] < 10 * max(base_val, 1.0)
    # a network field that differs from the checkpoint, another network, --resume with --init, an existing --out
    r = _cli("policy", "--data", other, "--out", tmp_path / "x1", "--init", base, "--set", "d_model=64")
    assert r.exit_code == 2 and "d_model" in r.output and "differ" in r.output
    r = _cli("tafonet", "--data", other, "--out", tmp_path / "x2", "--init", base)
    assert r.exit_code == 2 and "holds a 'policy' checkpoint" in r.output
    r = _cli("policy", "--data", other, "--out", ft, "--init", base, "--resume")
    assert r.exit_code == 2 and "--init" in r.output and "--resume" in r.output
    r = _cli("policy", "--data", other, "--out", ft, "--init", base)
    assert r.exit_code == 2 and "already exists" in r.output
    r = _cli("policy", "--data", other, "--out", tmp_path / "x3", "--init", tmp_path / "nothing")
    assert r.exit_code == 2 and "not a DexMove checkpoint" in r.output
