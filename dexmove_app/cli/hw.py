"""``dexmove hw ...``: the real robot - check a hardware configuration, emergency stop."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from hardware.errors import ConfigError

from ._common import console, err_console, print_json, run_cli

app = typer.Typer(help="The real rig: hardware configuration checks and the emergency stop.", no_args_is_help=True)

ConfigArg = Annotated[Path, typer.Argument(help="Hardware configuration YAML (example: "
                                                "hardware/drivers/data/example_rig.yaml).")]
ConfigOpt = Annotated[Path | None, typer.Option("--config", "-c", help="Hardware configuration whose safety.estop_file "
                                                                       "to use.")]
LatchOpt = Annotated[Path | None, typer.Option("--estop-file", help="The latch file itself (overrides --config).")]


def _latch(config: Path | None, estop_file: Path | None) -> Path:
    from hardware.drivers.build import (
        safety_config,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )
    from hardware.drivers.config import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        DEFAULT_ESTOP_FILE,
        load_hardware_config,
    )

    if estop_file is not None:
        return estop_file
    if config is None:
        return DEFAULT_ESTOP_FILE
    path = safety_config(load_hardware_config(config)).estop_file
    if path is None:
        raise ConfigError(f"{config}: safety.estop_file is null: this rig has no e-stop latch file")
    return path


@app.command("check")
@run_cli
def check(
    config: ConfigArg,
    connect: Annotated[bool, typer.Option("--connect", help="Open each device, read it once, close it.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
) -> None:
    """Validate a hardware configuration; with --connect, check each device and say what is wrong.

    Without --connect, a device whose vendor library is not installed here shows "not installed" with the
    command that installs it (the configuration is still valid). Exit 0 when every device is fine, 1 when
    one failed, 2 for an invalid configuration file.

    Examples:
      dexmove hw check hardware/drivers/data/example_rig.yaml
      dexmove hw check rig.yaml --connect
    """
    from hardware.drivers.check import (
        check_hardware,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )
    from hardware.drivers.config import (
        load_hardware_config,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    results = check_hardware(load_hardware_config(config), connect=connect)
    if json_out:
        print_json(results)
    else:
        console.print(checks_table(results, f"hardware config {config}"))
    if not all(r.ok for r in results):
        raise typer.Exit(1)


def checks_table(results, title: str) -> Table:
    """The per-device results of ``hardware.drivers.check.check_hardware`` as a rich table (also for doctor)."""
    table = Table(title=title, title_justify="left")
    for col in ("role", "name", "driver", "ok", "detail"):
        table.add_column(col, overflow="fold")
    for r in results:
        if not r.ok:
            status = Text("no", style="red")
        elif not r.installed:
            status = Text("not installed", style="yellow")
        else:
            status = Text("yes", style="green")
        table.add_row(Text(r.role), Text(r.name), Text(r.type_name), status, Text(r.detail))
    return table


@app.command("stop")
def stop(
    config: ConfigOpt = None,
    estop_file: LatchOpt = None,
    reason: Annotated[str, typer.Option(help="Why (shown in the stopped rig's safety log).")] = "dexmove hw stop",
) -> None:
    """Emergency stop: set the latch every running DexMove rig on this machine watches (within 10 ms).

    The rig holds arm and hand and refuses commands until `dexmove hw clear` and rig.clear_stop().
    When the latch cannot be written (a directory, an unwritable folder, a file that is not a latch,
    an unreadable config) the machine-wide latch is set instead - every hardware rig watches it too -
    and the command exits 2 saying what went wrong. It never ends in a traceback.

    Examples:
      dexmove hw stop --config my_rig.yaml --reason "person in the workspace"
      dexmove hw stop --estop-file /tmp/dexmove.estop
    """
    outcome = stop_everywhere(config, estop_file, reason)
    if outcome.set_at is not None:
        console.print(Text.assemble(("emergency stop set", "bold red"), f": {outcome.set_at} ({reason})"))
    for problem in outcome.errors:
        err_console.print(Text.assemble(("error: ", "bold red"), problem), soft_wrap=True)
    if outcome.set_at is None:
        err_console.print(Text("NO LATCH COULD BE SET: stop the robot with its hardware emergency-stop button",
                               style="bold red"))
    elif outcome.errors:
        err_console.print(Text(f"the stop was set on {outcome.set_at}, the machine-wide latch every DexMove hardware "
                               f"rig on this machine watches; clear it with `dexmove hw clear --estop-file "
                               f"{outcome.set_at}`"))
    if not outcome.ok:
        raise typer.Exit(2)


def stop_everywhere(config: Path | None, estop_file: Path | None, reason: str):
    """Set the e-stop latch named by the options, else the machine-wide one (:func:`hardware.estop.emergency_stop`).

    Never raises (but for Ctrl-C): whatever goes wrong is in the outcome's ``errors``."""
    from hardware.estop import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        StopOutcome,
        emergency_stop,
    )

    path, problem = None, None
    try:
        path = _latch(config, estop_file)
    except Exception as exc:  # noqa: BLE001 - the stop must be set whatever the config holds
        problem = f"cannot tell which latch to set: {exc}"
    try:
        return emergency_stop(path, reason, problem=problem)
    except Exception as exc:  # noqa: BLE001 - the one command that must never crash
        return StopOutcome(None, (*(p for p in [problem] if p), f"setting the latch failed: {type(exc).__name__}: {exc}"))


@app.command("clear")
@run_cli
def clear(config: ConfigOpt = None, estop_file: LatchOpt = None) -> None:
    """Remove the emergency-stop latch (stopped rigs still need clear_stop() to move again).

    Examples:
      dexmove hw clear --config my_rig.yaml
    """
    from hardware.safety import clear_estop  # lazy: only this command needs it (`dexmove --help` stays fast)

    path = _latch(config, estop_file)
    console.print(f"emergency stop cleared: {path}" if clear_estop(path) else f"no emergency stop was set ({path})")


@app.command("status")
@run_cli
def status(config: ConfigOpt = None, estop_file: LatchOpt = None) -> None:
    """Show whether the emergency-stop latch is set; exit 1 when it is.

    Examples:
      dexmove hw status --config my_rig.yaml
    """
    from hardware.safety import read_estop  # lazy: only this command needs it (`dexmove --help` stays fast)

    path = _latch(config, estop_file)
    latch = read_estop(path)
    if latch is None:
        console.print(f"emergency stop: not set ({path})")
        return
    console.print(Text.assemble(("emergency stop: SET", "bold red"), f" ({latch.get('reason')}, {path})"))
    raise typer.Exit(1)
