"""``dexmove eval``: success rate and time of a method on seeded trials in the simulator (paper Sec. 5.1).

The command parses its options and calls :func:`dexmove_app.evaluation.run_eval`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from rich.markdown import Markdown
from rich.table import Table

from hardware.errors import ConfigError
from hardware.interfaces.arm import ArmKind as Arm
from hardware.rig import SensorModel as Sensors
from hardware.scene.loader import Friction
from skills.move_goal import SuccessRule

from ._common import RAY_HELP, PerceptionOpt, console, err_console, log_command_start, print_json, run_cli

__all__ = ["app"]

TrackerChoice = Literal["auto", "aruco", "markerless", "exact"]

app = typer.Typer(invoke_without_command=True)  # help: eval_cmd's docstring (a help= here would hide its examples)


def _objects(value: str | None) -> tuple[str, ...] | None:
    if not value:
        return None
    return tuple(v.strip() for v in value.split(",") if v.strip())


@app.callback()
@run_cli
def eval_cmd(
    ctx: typer.Context,
    method: Annotated[str, typer.Option(help="Method to evaluate (see `dexmove eval methods`).")] = "dexmove",
    scene: Annotated[str | None, typer.Option(help="Builtin scene name or YAML path (instead of --friction).")] = None,
    friction: Annotated[Friction, typer.Option(help="A: bare table (builtin 'default'); B: tape strips ('fric_b').")] = "A",
    trials: Annotated[int, typer.Option(help="Trials per object (the total is this times the number of objects; "
                                             "printed before starting).")] = 3,
    seed: Annotated[int, typer.Option(help="Seed of the trials (initial and target poses).")] = 0,
    objects: Annotated[str | None, typer.Option(help="Comma-separated objects (default: all in the scene).")] = None,
    workers: Annotated[int, typer.Option(help="Parallel worker processes (with --ray local: the cluster's CPUs).")] = 1,
    ray: Annotated[str | None, typer.Option("--ray", help=RAY_HELP)] = None,
    clutter: Annotated[bool, typer.Option(help="Keep the scene's other objects on the table.")] = False,
    rule: Annotated[SuccessRule, typer.Option(help="Success rule: paper (10 %, floors 1 cm / 3 deg) or corn.")] = "paper",
    timeout_s: Annotated[float | None, typer.Option(help="Override the skill's time-out (s).")] = None,
    out: Annotated[Path | None, typer.Option(help="Resumable results file (JSON Lines, one trial a line).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the full report as JSON.")] = False,
    progress: Annotated[bool, typer.Option(help="Show a progress bar on stderr.")] = True,
    video: Annotated[Path | None, typer.Option("--video", help="Film each trial into this folder "
                                                               "(<object>-<index>.mp4, with the overlay).")] = None,
    only_failures: Annotated[bool, typer.Option("--only-failures", help="Keep the videos and recordings of the "
                                                                        "trials that failed only.")] = False,
    rerun: Annotated[Path | None, typer.Option("--rerun", help="A rerun recording (.rrd) of the trials, one subtree "
                                                               "per trial (`dexmove replay FILE`).")] = None,
    arm: Annotated[Arm, typer.Option(help="What carries the hand: floating (a free wrist) or fr3 (the Franka "
                                          "arm through IK; reach, link contacts and joint speeds reported).")] = "floating",
    in_reach: Annotated[bool, typer.Option("--in-reach", help="Draw starts and targets only where the simulated "
                                                             "FR3 can work an object from every side (its outline "
                                                             "within 0.65 m of the arm's base), for either arm.")] = False,
    perception: PerceptionOpt = "camera",
    sensors: Annotated[Sensors, typer.Option(help="Camera perception: realistic (RealSense-like depth noise, missing "
                                                  "pixels, quantisation, mask errors) or ideal (the renderer's exact "
                                                  "depth and masks); also the tracker's (see --tracker).")] = "realistic",
    tracker: Annotated[TrackerChoice, typer.Option(help="How the object tracker measures: aruco (markers seen by "
                                                        "the three cameras, hidden by the hand and arm; pose noise), "
                                                        "markerless (enough of the object in view), exact (the "
                                                        "simulator state); auto: aruco with realistic sensors, "
                                                        "exact with ideal ones.")] = "auto",
) -> None:
    """Run seeded trials of a method and print the success rate, Wilson 95 % interval and mean time.

    Trials depend only on (seed, object, trial index): every method faces the same ones. Success is the
    paper's rule on the true final pose (position within 10 % of the distance, yaw within 10 % of the
    rotation, floors 1 cm and 3 deg, no self-collision); time is from first contact to the end.

    Recordings (--video, --rerun) render the simulated world apart from the skill's sensors, so they do not
    change the results.

    Examples:
      dexmove eval --trials 3 --friction B --json
      dexmove eval --method single_contact_push --objects book,mouse --workers 2 --out results.jsonl
      dexmove eval --method single_contact_push --trials 30 --ray auto    # on a running Ray cluster
      dexmove eval --trials 2 --objects book --video runs/videos --only-failures --rerun runs/eval.rrd
    """
    if ctx.invoked_subcommand is not None:
        return

    from ..evaluation import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        EvalConfig,
        TrialConfig,
        run_eval,
    )
    from ..evaluation.trials import IN_REACH_M  # lazy: only this command needs it
    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    if scene is not None and friction != "A":
        raise ConfigError("--scene and --friction both given: a scene file carries its own friction patches; "
                          "pass one of them")
    if only_failures and video is None and rerun is None:
        raise ConfigError("--only-failures applies to --video and --rerun: give one of them")
    if rerun is not None and rerun.suffix.lower() != ".rrd":
        raise ConfigError(f"--rerun {rerun}: the name must end in .rrd")
    cfg = EvalConfig(method=method, friction=friction, scene=scene, trials=trials, seed=seed,
                     objects=_objects(objects),
                     trial=TrialConfig(clutter=clutter, reach_m=IN_REACH_M if in_reach else None), success_rule=rule,
                     method_options={} if timeout_s is None else {"timeout_s": timeout_s}, arm=arm,
                     perception=perception, sensors=sensors, tracker=None if tracker == "auto" else tracker)
    log_command_start(seed=seed, config=cfg)
    n_objects = len(cfg.objects) if cfg.objects else len(load_scene_arg(cfg.scene_arg).objects)
    err_console.print(f"{trials} trials per object x {n_objects} objects = {trials * n_objects} trials "
                      f"({method}, {workers} worker{'s' if workers != 1 else ''}, {_perceived(cfg.perception, cfg.sensors_run, cfg.tracker_run)})")
    report = run_eval(cfg, workers=workers, out=out, progress=progress, video_dir=video, rerun=rerun,
                      only_failures=only_failures, ray=ray)
    for path in report.get("recordings", {}).get("videos", []):
        err_console.print(f"wrote {path}")
    if report.get("recordings", {}).get("rerun"):
        err_console.print(f"wrote {report['recordings']['rerun']}")
    if json_out:
        print_json(report)
        return
    _print_report(report)


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f}%"


def _perceived(perception: str, sensors: str | None, tracker: str | None) -> str:
    """How the skill saw the objects, for the start line and a report's title."""
    seen = f"camera perception, {sensors or 'ideal'} sensors" if perception == "camera" else \
        "model clouds: privileged perception"
    return f"{seen}, {tracker or 'exact'} tracker"


def _print_report(report: dict[str, Any]) -> None:

    where = f"friction {report['friction']}" if report["friction"] else f"scene {report['scene']}"
    table = Table(title=f"{report['method']} on {where}, seed {report['seed']}, {report['trials_per_object']} "
                        f"trials per object ({report['success_rule']} rule, "
                        f"{_perceived(report.get('perception', 'model'), report.get('sensors'), report.get('tracker'))})")
    for col in ("object", "success", "95% CI", "mean time (s)"):
        table.add_column(col)
    for name, cell in report["per_object"].items():
        lo, hi = cell["success_ci95"]
        table.add_row(name, f"{_pct(cell['success_rate'])} ({cell['successes']}/{cell['n']})",
                      f"{_pct(lo)}-{_pct(hi)}", "-" if cell["mean_time_s"] is None else f"{cell['mean_time_s']:.1f}")
    lo, hi = report["success_ci95"]
    table.add_row("all", f"{_pct(report['success_rate'])} ({report['successes']}/{report['n']})",
                  f"{_pct(lo)}-{_pct(hi)}", "-" if report["mean_time_s"] is None else f"{report['mean_time_s']:.1f}",
                  style="bold")
    console.print(table)
    if report["resumed_trials"]:
        console.print(f"{report['resumed_trials']} trial(s) read back from the results file")
    arm = report.get("arm_summary")
    if arm:
        console.print(f"FR3 arm: {arm['trials_with_link_contacts']}/{arm['trials']} trials with an arm link touching an "
                      f"object or the table, {arm['trials_with_self_contacts']} with two links touching, "
                      f"{arm['trials_with_limit_hits']} with a joint at a limit, "
                      f"{arm['trials_with_reach_clamps']} with unreachable wrist targets clamped; peak joint speed "
                      f"{arm['peak_joint_speed_rad_s']:.2f} rad/s ({100 * arm['peak_joint_speed_fraction']:.0f} % of the limit)")


@app.command("methods")
@run_cli
def methods_cmd(json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False) -> None:
    """List the registered evaluation methods.

    Examples:
      dexmove eval methods
      dexmove eval methods --json
    """
    from ..evaluation import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        available_methods,
        get_method,
    )

    specs = [get_method(m).to_dict() for m in available_methods()]
    if json_out:
        print_json(specs)
        return
    for s in specs:
        console.print(f"[bold]{s['name']}[/bold]: skill {s['skill']!r} {s['options'] or ''} - {s['description']}")


def _names(value: str | None) -> tuple[str, ...] | None:
    return _objects(value)


@app.command("suite")
@run_cli
def suite_cmd(
    table: Annotated[str, typer.Argument(help="table1, table2, table3, table4, robustness or all.")],
    trials: Annotated[int, typer.Option(help="Trials per cell (the paper: 30), shared out over its objects.")] = 30,
    workers: Annotated[int, typer.Option(help="Parallel worker processes (with --ray local: the cluster's CPUs).")] = 1,
    ray: Annotated[str | None, typer.Option("--ray", help=RAY_HELP)] = None,
    methods: Annotated[str | None, typer.Option(help="Comma-separated methods for every table (default: "
                                                     "each table's own).")] = None,
    objects: Annotated[str | None, typer.Option(help="Comma-separated objects for every table (default: "
                                                     "each table's own).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the trials.")] = 0,
    rule: Annotated[SuccessRule, typer.Option(help="Success rule: paper or corn.")] = "paper",
    timeout_s: Annotated[float | None, typer.Option(help="Override every method's time-out (s).")] = None,
    tafonet: Annotated[Path | None, typer.Option(help="TaFo-Net checkpoint for Table 4's force error.")] = None,
    dataset: Annotated[list[Path] | None, typer.Option(help="Episode store(s) for Table 4's held-out windows "
                                                            "(repeat the option for several).")] = None,
    out: Annotated[Path | None, typer.Option(help="Resumable results directory: one JSONL file per run in "
                                                  "OUT/runs (default: the --report directory).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the suite result (raw trials included) as "
                                                          "JSON; --report DIR also writes it to DIR/suite.json.")] = False,
    report: Annotated[Path | None, typer.Option(help="Write report.md, suite.json and plots here.")] = None,
    skip_unavailable: Annotated[bool, typer.Option(help="Report methods that cannot run (no checkpoint) as "
                                                        "unavailable instead of failing.")] = False,
    plan_only: Annotated[bool, typer.Option("--plan", help="Only print how many cells, runs and trials it "
                                                          "takes.")] = False,
    s_per_trial: Annotated[float | None, typer.Option(help="With --plan: measured wall seconds per trial on one "
                                                           "worker, for an estimate.")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar on stderr.")] = True,
    perception: PerceptionOpt = "camera",
) -> None:
    """Reproduce the paper's Tables 1-4 and the robustness study in simulation, with a report.

    Cells share runs where their trials coincide; every method meets the same seeded trials.

    Examples:
      dexmove eval suite table1 --trials 3 --methods single_contact_push --workers 2 --report runs/t1
      dexmove eval suite all --skip-unavailable --report runs/suite      # resumable: re-run to continue
      dexmove eval suite table4 --tafonet ckpt/tafonet --dataset data/synth --report runs/t4
      dexmove eval suite all --ray auto --skip-unavailable --report runs/suite   # on a Ray cluster
    """
    from ..evaluation import SkillsBackend  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..evaluation.suite import (
        SuiteConfig,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )
    from ..evaluation.suite_tables import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        plan,
        run_suite,
    )

    cfg = SuiteConfig(trials=trials, seed=seed, methods=_names(methods), objects=_names(objects),
                      success_rule=rule, timeout_s=timeout_s,
                      tafonet=None if tafonet is None else str(tafonet),
                      datasets=tuple(str(d) for d in dataset or ()), perception=perception)
    if plan_only:
        print_json(plan(table, cfg, s_per_trial, workers))
        return
    if out is None and report is not None:
        out = report
    log_command_start(seed=seed, config=cfg)
    estimate = plan(table, cfg, s_per_trial, workers)
    err_console.print(f"suite {table}: {_plan_summary(estimate)}")
    result = run_suite(table, cfg, SkillsBackend(), workers=workers, out=out, skip_unavailable=skip_unavailable,
                       progress=progress, ray=ray)
    _suite_outputs(result, json_out, report)


def _plan_summary(p: dict[str, Any]) -> str:
    """One line of a suite plan: cells, distinct runs and trials to simulate."""
    cells = sum(t["cells"] for t in p["tables"].values())
    return f"{cells} cells, {p['runs']} runs, {p['trials']} trials to simulate (the --trials are per cell)"


def _suite_outputs(result: dict[str, Any], json_out: bool, report: Path | None) -> None:
    from ..evaluation.suite_report import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        render_markdown,
        write_report,
    )

    if report is not None:
        files = write_report(result, report)
        (err_console if json_out else console).print(f"report: {files['report']} (raw JSON {files['json']})")
    if json_out:
        print_json(result)
    elif report is None:
        text = render_markdown(result)
        console.print(Markdown(text) if console.is_terminal else text, markup=False)


@app.command("suite-report")
@run_cli
def suite_report_cmd(
    suite_json: Annotated[Path, typer.Argument(help="A suite result: the suite.json of `dexmove eval suite "
                                                    "--report DIR`, or what `--json` printed.")],
    report: Annotated[Path, typer.Option(help="Directory for report.md, suite.json and the plots.")],
) -> None:
    """Render the suite report again from a saved suite result.

    Examples:
      dexmove eval suite-report runs/suite3/suite.json --report runs/suite3
    """


    try:
        result = json.loads(suite_json.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"{suite_json}: cannot read a suite result: {e}") from None
    if not isinstance(result, dict) or "cells" not in result or "tables" not in result:
        raise ConfigError(f"{suite_json}: not a suite result (expected the keys 'cells' and 'tables')")
    _suite_outputs(result, False, report)
