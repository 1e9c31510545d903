"""``dexmove tactile ...``: calibrate the depth table, look at a sensor, make sample data."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from hardware.errors import ConfigError, DeviceError

from ._common import console, err_console, print_json, run_cli

app = typer.Typer(help="Vision-based tactile fingertips: depth calibration, live view, sample data.",
                  no_args_is_help=True)


@app.command("calibrate")
@run_cli
def calibrate(
    images: Annotated[Path, typer.Option(help="Directory with reference*.png, press images and presses.json.")],
    out: Annotated[Path, typer.Option(help="Where to write the lookup table (JSON).")] = Path("tactile_lut.json"),
    json_out: Annotated[bool, typer.Option("--json", help="Print the table summary as JSON.")] = False,
) -> None:
    """Build the depth lookup table from presses of a 2 mm sphere of known depth (paper Appx. A.2).

    Examples:
      dexmove tactile calibrate --images calib/ --out lut.json
    """
    from dexmove.tactile.calibration import (
        calibrate_from_dir,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    lut = calibrate_from_dir(images)
    lut.save(out)
    info = {"out": str(out), "levels": len(lut.depth_m), "max_depth_mm": float(lut.depth_m[-1] * 1e3),
            "max_relative_difference": float(lut.relative_difference[-1])}
    if json_out:
        print_json(info)
    else:
        console.print(f"wrote {out}: {info['levels']} levels, 0 to {info['max_depth_mm']:.2f} mm")


@app.command("view")
@run_cli
def view(
    lut: Annotated[Path, typer.Option(help="Depth lookup table from `dexmove tactile calibrate`.")],
    device: Annotated[int | None, typer.Option(help="V4L2 camera index of one fingertip.")] = None,
    video: Annotated[Path | None, typer.Option(help="A recorded sensor video instead of a camera.")] = None,
    out: Annotated[Path | None, typer.Option(help="Write one PNG (arrows + depth) after --frames frames, "
                                                  "instead of opening a window.")] = None,
    frames: Annotated[int, typer.Option(help="Frames to process before writing --out.")] = 60,
    reference_frames: Annotated[int, typer.Option(help="Unloaded frames averaged into the reference.")] = 16,
) -> None:
    """Show marker displacement arrows and the indentation map of one fingertip (camera or video).

    The first --reference-frames frames must be unloaded (no touch).

    Examples:
      dexmove tactile view --video index.avi --lut lut.json --out view.png
      dexmove tactile view --device 0 --lut lut.json
    """
    import cv2  # lazy: only this command needs it (`dexmove --help` stays fast)

    from dexmove.tactile import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        DepthLUT,
        TactileProcessor,
    )
    from dexmove.tactile.viz import overlay  # lazy: only this command needs it (`dexmove --help` stays fast)
    from hardware.drivers.tactile_usb import (
        TactileCamera,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    if (device is None) == (video is None):
        raise ConfigError("tactile view: give exactly one of --device N or --video FILE")
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if out is None and not has_display:
        raise ConfigError("tactile view: no display here; pass --out FILE.png to write a picture instead")
    table = DepthLUT.load(lut)
    cam = TactileCamera(device if device is not None else str(video), loop_video=False)
    cam.open()
    try:
        proc = TactileProcessor(table)
        found = proc.set_reference([cam.read().copy() for _ in range(reference_frames)])
        err_console.print(f"reference: {int(found.sum())}/{len(found)} markers found")
        n = 0
        last = None
        while out is None or n < frames:
            try:
                frame = cam.read()
            except DeviceError:
                if last is None:
                    raise
                break  # end of the video
            last = (frame.copy(), proc.process(frame))
            n += 1
            if out is None:
                cv2.imshow("dexmove tactile view (q quits)", overlay(proc, *last))
                if cv2.waitKey(1) & 0xFF == ord("q"):
                    break
        if out is not None and last is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(out), overlay(proc, *last))
            r = last[1].reading
            console.print(f"wrote {out} after {n} frames: G {r.depth_m * 1e3:.3f} mm, "
                          f"{int(r.marker_valid.sum())} valid markers")
    finally:
        cam.release()


@app.command("synth")
@run_cli
def synth(
    directory: Annotated[Path, typer.Argument(help="Where to write the sample data.")],
    frames: Annotated[int, typer.Option(help="Frames per finger video.")] = 120,
    presses: Annotated[int, typer.Option(help="Calibration presses (2 mm sphere, 0.15-2 mm deep).")] = 24,
    seed: Annotated[int, typer.Option(help="Renderer noise seed.")] = 0,
) -> None:
    """Write synthetic sample data: calibration presses, one video per finger and a sensor config.

    Examples:
      dexmove tactile synth /tmp/tactile && dexmove tactile calibrate --images /tmp/tactile/calib --out /tmp/tactile/lut.json
    """
    from dexmove.tactile.samples import (
        write_sample_set,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    if frames < 8 or presses < 3:
        raise ConfigError(f"tactile synth: need --frames >= 8 and --presses >= 3, got {frames} and {presses}")
    write_sample_set(directory, frames, seed, presses)
    console.print(f"wrote {directory}/calib, {directory}/<finger>.avi and {directory}/tactile.yaml")
