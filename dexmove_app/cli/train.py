"""``dexmove train {contact,tafonet,policy}``: train a network on episode stores into a checkpoint."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from hardware.errors import ConfigError

from ._common import console, log_command_start, print_json, run_cli

app = typer.Typer(help="Train the contact policy, TaFo-Net or DexMove-Policy on episode stores (the paper, section 4).",
                  no_args_is_help=True)


class Preset(StrEnum):
    small = "small"
    paper = "paper"


class Variant(StrEnum):
    full = "full"
    no_cross_finger = "no-cross-finger"
    no_shear = "no-shear"


DataOpt = Annotated[list[Path], typer.Option("--data", help="Episode store directory (repeat for several).")]
OutOpt = Annotated[Path, typer.Option("--out", help="Checkpoint directory to write (or resume).")]
ConfigOpt = Annotated[Preset, typer.Option("--config", help="Size preset: small (this CPU) or paper.")]
StepsOpt = Annotated[int | None, typer.Option("--steps", help="Main optimisation steps (default: the preset's).")]
ResumeOpt = Annotated[bool, typer.Option("--resume", help="Continue the checkpoint in --out.")]
InitOpt = Annotated[Path | None, typer.Option(
    "--init", help="Fine-tune: start from this checkpoint directory's weights (its network config) instead of "
                   "fresh ones, normalised anew on --data; e.g. the shipped dexmove/checkpoints/policy.")]
BatchOpt = Annotated[int | None, typer.Option("--batch-size", help="Per-process batch size.")]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Seed of weights, data order and noise.")]
ThreadsOpt = Annotated[int | None, typer.Option("--threads", help="torch CPU threads per process.")]
DeviceOpt = Annotated[str, typer.Option("--device", help="cpu, cuda or cuda:N (torchrun picks LOCAL_RANK).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")]
ReflowOpt = Annotated[int | None, typer.Option(help="ReFlow steps after --steps.")]
ValEveryOpt = Annotated[int | None, typer.Option(help="Steps between validations.")]
CkptEveryOpt = Annotated[int | None, typer.Option(help="Steps between checkpoints.")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="Network config field FIELD=VALUE on top of the preset (repeatable), e.g. --set d_model=128 "
                  "--set enc_layers=3; the fields are those in the checkpoint.json 'config'.")]


def parse_sets(items: list[str] | None) -> dict:
    """``["d_model=128", "dropout=0.1"]`` -> ``{"d_model": 128, "dropout": 0.1}`` (values read as JSON,
    else kept as text); the network config checks the field names and types."""


    out: dict = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected FIELD=VALUE, e.g. --set d_model=128")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out


def _run(network: str, data, out, config, steps, resume, batch_size, seed, threads, device, json_out,
         reflow_steps=None, val_every=None, ckpt_every=None, variant: Variant = Variant.full,
         channel_weights: tuple[float, ...] | None = None, net_fields: dict | None = None,
         init: Path | None = None) -> None:
    from dexmove.training import train  # lazy: only this command needs it (`dexmove --help` stays fast)

    overrides = {"batch_size": batch_size, "seed": seed, "val_every": val_every, "ckpt_every": ckpt_every}

    def log(rec):
        if not json_out:
            extra = f", sample mse {rec['val_sample_mse']:.4f}" if "val_sample_mse" in rec else ""
            if "val_force_mae_mm" in rec:
                extra += (f", G error {rec['val_force_mae_mm']:.3f} mm (persistence "
                          f"{rec['val_persistence_force_mae_mm']:.3f} mm)")
            console.print(f"step {rec['step']}: train {rec['train_loss']:.4f}, val {rec['val_loss']:.4f}{extra} "
                          f"({rec['elapsed_s']:.0f} s)")

    net_over = dict({"no-cross-finger": {"cross_finger": False}, "no-shear": {"use_shear": False}}
                    .get(variant.value, {}))
    if channel_weights is not None:
        net_over["channel_weights"] = list(channel_weights)
    net_over.update(net_fields or {})
    log_command_start(seed=seed, config={"network": network, "data": [str(d) for d in data], "out": str(out),
                                         "preset": config.value, "steps": steps, "reflow_steps": reflow_steps,
                                         "resume": resume, "init": init, "variant": net_over, **overrides})
    res = train(network, data, out, config.value, steps=steps, reflow_steps=reflow_steps, resume=resume,
                overrides=overrides, device=device, threads=threads, log=log, variant=net_over or None, init=init)
    if json_out:
        print_json({k: v for k, v in res.items() if k != "history"})
    else:
        f = res["final"]
        console.print(f"{network}: {res['steps']} steps in {res['seconds']:.0f} s, final val loss "
                      f"{f.get('val_loss', float('nan')):.4f}; checkpoint in {res['out']}")


@app.command("contact")
@run_cli
def contact(data: DataOpt, out: OutOpt, config: ConfigOpt = Preset.small, steps: StepsOpt = None,
            resume: ResumeOpt = False, batch_size: BatchOpt = None, seed: SeedOpt = None,
            threads: ThreadsOpt = None, device: DeviceOpt = "cpu", json_out: JsonOpt = False,
            reflow_steps: ReflowOpt = None,
            val_every: ValEveryOpt = None,
            ckpt_every: CkptEveryOpt = None,
            init: InitOpt = None) -> None:
    """The flow-matching contact policy on 'synthesis' episodes (point cloud, target -> contact hand pose).

    Example: dexmove train contact --data /work/datasets/synth_v1 --out runs/contact --steps 2000
    """
    _run("contact", data, out, config, steps, resume, batch_size, seed, threads, device, json_out,
         reflow_steps, val_every, ckpt_every, init=init)


@app.command("policy")
@run_cli
def policy(data: DataOpt, out: OutOpt, config: ConfigOpt = Preset.small, steps: StepsOpt = None,
           resume: ResumeOpt = False, batch_size: BatchOpt = None, seed: SeedOpt = None,
           threads: ThreadsOpt = None, device: DeviceOpt = "cpu", json_out: JsonOpt = False,
           reflow_steps: ReflowOpt = None,
           val_every: ValEveryOpt = None,
           ckpt_every: CkptEveryOpt = None,
           command_input: Annotated[bool, typer.Option(
               help="History features include the command's offset from the measurement (PolicyConfig.command_input).")] = False,
           set_fields: SetOpt = None,
           init: InitOpt = None,
           ) -> None:
    """DexMove-Policy on 'synthesis', 'rollout' and 'relabel' windows (X_1 = plan / command increments). The wrist-only ablation is this command on a
    wrist-only dataset.

    Examples:
      dexmove train policy --data /work/datasets/synth_v1 --out runs/policy --steps 6000
      dexmove train policy --data /work/datasets/my_rollouts --out runs/policy_ft --init dexmove/checkpoints/policy --steps 3000
    """
    fields = parse_sets(set_fields)
    if command_input:
        fields["command_input"] = True
    _run("policy", data, out, config, steps, resume, batch_size, seed, threads, device, json_out,
         reflow_steps, val_every, ckpt_every, net_fields=fields or None, init=init)


@app.command("tafonet")
@run_cli
def tafonet(data: DataOpt, out: OutOpt, config: ConfigOpt = Preset.small, steps: StepsOpt = None,
            resume: ResumeOpt = False, batch_size: BatchOpt = None, seed: SeedOpt = None,
            threads: ThreadsOpt = None, device: DeviceOpt = "cpu", json_out: JsonOpt = False,
            variant: Annotated[Variant, typer.Option(help="Ablation: no-cross-finger or no-shear.")] = Variant.full,
            channel_weights: Annotated[str | None, typer.Option(
                help="Weights of V's 4 channels in eq. (11), e.g. 1,1,1,4 (default all 1).")] = None,
            val_every: ValEveryOpt = None,
            ckpt_every: CkptEveryOpt = None,
            init: InitOpt = None) -> None:
    """TaFo-Net on tactile windows of any episode kind.

    Example: dexmove train tafonet --data /work/datasets/demos_v1 --out runs/tafonet --variant no-shear
    """
    weights = None
    if channel_weights is not None:
        try:
            weights = tuple(float(w) for w in channel_weights.split(","))
        except ValueError:
            weights = ()
        if len(weights) != 4 or min(weights) < 0:
            raise typer.BadParameter(f"expected 4 non-negative numbers like 1,1,1,4, got {channel_weights!r}",
                                     param_hint="--channel-weights")
    _run("tafonet", data, out, config, steps, resume, batch_size, seed, threads, device, json_out,
         None, val_every, ckpt_every, variant, weights, init=init)
