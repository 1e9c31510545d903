"""Hardware configs cannot switch a safety limit off: every number is a finite number in its field's range,
checked at load with file:line (`dexmove hw check` exits 2), and the safe arm keeps refusing far targets."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware.drivers.build import read_zero_offsets, safety_config
from hardware.drivers.config import (
    EXAMPLE_CONFIG,
    HardwareConfigError,
    load_hardware_config_text,
    read_pose_file,
)
from hardware.drivers.limits import FR3_REACH_M, MAX_WORKSPACE_REACH_M
from hardware.errors import ConfigError, SafetyError
from hardware.geometry import Pose3D
from hardware.safety import make_safe_rig
from hardware.scene import load_scene_text
from hardware.sim import build_sim

from .test_config import MINIMAL

runner = CliRunner()
SAFETY = "safety:\n  workspace_lower_m: [-0.6, -0.55, 0.0]\n  workspace_upper_m: [0.6, 0.55, 0.6]\n"
TEXT = MINIMAL.replace("CHANNEL", "can0") + SAFETY

# (old text, new text, field, fragment of the message)
CASES = {
    "workspace .inf": ("[0.6, 0.55, 0.6]", "[.inf, .inf, .inf]", "safety.workspace_upper_m[0]", "finite"),
    "workspace .nan": ("[0.6, 0.55, 0.6]", "[0.6, .nan, 0.6]", "safety.workspace_upper_m[1]", "finite"),
    "workspace 1000 m": ("[0.6, 0.55, 0.6]", "[1000, 0.55, 0.6]", "safety.workspace_upper_m",
                         f"at most {MAX_WORKSPACE_REACH_M} m"),
    "workspace true": ("[0.6, 0.55, 0.6]", "[true, 0.55, 0.6]", "safety.workspace_upper_m[0]", "expected a number"),
    "workspace '0.6'": ("[0.6, 0.55, 0.6]", "['0.6', 0.55, 0.6]", "safety.workspace_upper_m[0]", "expected a number"),
    "workspace below the table": ("[-0.6, -0.55, 0.0]", "[-0.6, -0.55, -0.5]", "safety.workspace_lower_m[2]",
                                  "below the table top"),
    "base pose nan": ("arm: {type: franka_fr3, address: 10.0.0.2}",
                      "arm: {type: franka_fr3, address: 10.0.0.2, base_in_table: {position_m: [.nan, 0, 0]}}",
                      "arm.base_in_table.position_m[0]", "finite"),
    "base pose far": ("arm: {type: franka_fr3, address: 10.0.0.2}",
                      "arm: {type: franka_fr3, address: 10.0.0.2, base_in_table: {position_m: [50, 0, 0]}}",
                      "arm.base_in_table.position_m", "at most 3 m"),
    "base rpy 1e9": ("arm: {type: franka_fr3, address: 10.0.0.2}",
                     "arm: {type: franka_fr3, address: 10.0.0.2, base_in_table: {rpy_deg: [0, 0, 1.0e9]}}",
                     "arm.base_in_table.rpy_deg[2]", "-360 .. 360"),
    "empty address": ("address: 10.0.0.2", "address: ''", "arm.address", "must not be empty"),
    "empty CAN channel": ("channel: can0", "channel: ''", "hand.channel", "must not be empty"),
    "blank CAN channel": ("channel: can0", "channel: '  '", "hand.channel", "String should match pattern"),
    "zero offsets nan": ("channel: can0}", "channel: can0, zero_offsets_deg: [.nan" + ", 0" * 15 + "]}",
                         "hand.zero_offsets_deg[0]", "finite"),
    "zero offsets 90 deg": ("channel: can0}", "channel: can0, zero_offsets_deg: [90" + ", 0" * 15 + "]}",
                            "hand.zero_offsets_deg[0]", "-30 .. 30 deg"),
    "kp nan": ("channel: can0}", "channel: can0, kp_pwm_per_rad: [.nan" + ", 4000" * 15 + "]}",
               "hand.kp_pwm_per_rad[0]", "finite"),
    "kp 1e12": ("channel: can0}", "channel: can0, kp_pwm_per_rad: [1.0e12" + ", 4000" * 15 + "]}",
                "hand.kp_pwm_per_rad[0]", "0 .. 10000"),
    "kd negative": ("channel: can0}", "channel: can0, kd_pwm_s_per_rad: [-1" + ", 150" * 15 + "]}",
                    "hand.kd_pwm_s_per_rad[0]", "0 .. 1000"),
    "device id true": ("channel: can0}", "channel: can0, device_id: true}", "hand.device_id", "expected a number"),
    "period 3.0": ("channel: can0}", "channel: can0, period_ms: 3.0}", "hand.period_ms", "expected a number"),
    "marker pose nan": ("position_m: [0, 0, 0.025]", "position_m: [0, .nan, 0.025]",
                        "tracker.objects[0] (block).markers[0].pose_in_object.position_m[1]", "finite"),
    "marker pose far": ("position_m: [0, 0, 0.025]", "position_m: [0, 40, 0.025]",
                        "tracker.objects[0] (block).markers[0].pose_in_object.position_m", "at most 1 m"),
    "marker id beyond the dictionary": ("{id: 0, size_m", "{id: 50, size_m",
                                        "tracker.objects[0] (block).markers[0].id", "DICT_4X4_50 has ids 0 .. 49"),
    "planar 'yes'": ("  cameras: [top]", "  cameras: [top]\n  planar: 'yes'", "tracker.planar", "boolean"),
    "rest height 1e308": ("rest_height_m: 0.025", "rest_height_m: 1.0e308",
                          "tracker.objects[0] (block).rest_height_m", "<= 1.0"),
    "camera far": ("position_m: [0, 0, 0.8]", "position_m: [0, 0, 800]", "cameras[0] (top).extrinsics.position_m",
                   "at most 5 m"),
    "speed .inf": (SAFETY, SAFETY + "  max_wrist_speed_m_s: .inf\n", "safety.max_wrist_speed_m_s", "finite"),
    "estop file ''": (SAFETY, SAFETY + "  estop_file: ''\n", "safety.estop_file", "must name a file"),
}


def _problems(text: str) -> list[str]:
    with pytest.raises(HardwareConfigError) as info:
        load_hardware_config_text(text, source="rig.yaml")
    return info.value.problems


def test_the_base_text_is_valid_and_so_is_the_example():
    cfg = load_hardware_config_text(TEXT, "rig.yaml")
    assert cfg.safety.workspace_upper_m == (0.6, 0.55, 0.6)
    assert load_hardware_config_text(EXAMPLE_CONFIG.read_text(), str(EXAMPLE_CONFIG)).name == "lab_rig"


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_each_number_is_checked_with_file_line_and_field(case):
    old, new, field, fragment = CASES[case]
    assert old in TEXT, case
    text = TEXT.replace(old, new, 1)
    problems = _problems(text)
    line = next(i + 1 for i, row in enumerate(text.splitlines()) if new.splitlines()[-1].strip() in row)
    hit = [p for p in problems if re.match(rf"rig\.yaml:\d+: {re.escape(field)}:", p)]
    assert hit, problems
    assert fragment in hit[0], hit[0]
    assert hit[0].startswith(f"rig.yaml:{line}: "), (hit[0], line)


def test_the_reach_bound_is_relative_to_the_base():
    """The same box is fine for an arm at the table's edge and refused for one 2 m away."""
    far = TEXT.replace("arm: {type: franka_fr3, address: 10.0.0.2}",
                       "arm: {type: franka_fr3, address: 10.0.0.2, base_in_table: {position_m: [-2.5, 0, 0]}}")
    (problem,) = [p for p in _problems(far) if "joint-2 axis" in p]
    assert f"the FR3 reaches {FR3_REACH_M} m" in problem and "[-2.5, 0.0, 0.333]" in problem


def test_hw_check_exits_2_with_file_and_line(tmp_path):
    bad = tmp_path / "rig.yaml"
    bad.write_text(EXAMPLE_CONFIG.read_text().replace("workspace_upper_m: [0.6, 0.55, 0.6]",
                                                      "workspace_upper_m: [.inf, .inf, .inf]"))
    res = runner.invoke(app, ["hw", "check", str(bad)])
    assert res.exit_code == 2
    assert res.exception is None or isinstance(res.exception, SystemExit)
    line = next(i + 1 for i, row in enumerate(bad.read_text().splitlines()) if "workspace_upper_m" in row)
    assert f"{bad}:{line}: safety.workspace_upper_m[0]: must be a finite number" in " ".join(res.output.split())


def test_the_safe_arm_refuses_a_target_at_3_0_5_m():
    cfg = load_hardware_config_text(TEXT.replace("workspace_lower_m", "mode: refuse\n  workspace_lower_m"), "rig.yaml")
    scfg = safety_config(cfg)
    assert np.all(np.isfinite(scfg.workspace.upper_m))
    world, rig = build_sim(load_scene_text("name: s\ntable: {size: [1.0, 0.8]}\nobjects:\n  - {name: b, shape: box, "
                                           "size: [0.1, 0.1, 0.05], mass: 0.3, pose: [0, 0, 0]}\n"), cameras=False)
    safe = make_safe_rig(rig, scfg)
    with safe:
        before = world.wrist_target
        with pytest.raises(SafetyError, match="outside the workspace"):
            safe.arm.command_wrist_pose(Pose3D(np.array([3.0, 0.0, 5.0]), np.array([0.0, 1.0, 0.0, 0.0])))
        assert world.wrist_target == before
    with pytest.raises(HardwareConfigError, match="must be a finite number"):
        load_hardware_config_text(TEXT.replace("[0.6, 0.55, 0.6]", "[.inf, .inf, .inf]"), "rig.yaml")


def test_calibration_files_are_checked(tmp_path):
    zero = tmp_path / "zero.yaml"
    zero.write_text("zero_offsets_deg: [.nan" + ", 0" * 15 + "]\n")
    with pytest.raises(ConfigError, match=r"zero_offsets_deg\[0\] \(ff_j0\) must be a number in -30 .. 30 deg"):
        read_zero_offsets(zero)
    zero.write_text("zero_offsets_deg: [true" + ", 0" * 15 + "]\n")
    with pytest.raises(ConfigError, match="got True"):
        read_zero_offsets(zero)
    pose = tmp_path / "pose.yaml"
    pose.write_text("T_table_camera: {position_m: [0, .nan, 1], quat_wxyz: [1, 0, 0, 0]}\n")
    with pytest.raises(ConfigError, match=r"pose.yaml:1: position_m\[1\]: must be a finite number"):
        read_pose_file(pose, "T_table_camera")
    pose.write_text("T_table_camera: {position_m: [0, 0, 1.0e9], quat_wxyz: [1, 0, 0, 0]}\n")
    with pytest.raises(ConfigError, match="at most 5 m"):
        read_pose_file(pose, "T_table_camera")


def test_the_driver_configs_refuse_out_of_range_values_too():
    from hardware.drivers.allegro_can import AllegroCanConfig

    with pytest.raises(ConfigError, match="kp_pwm_per_rad"):
        AllegroCanConfig(kp_pwm_per_rad=(1e12,) * 16)
    with pytest.raises(ConfigError, match="zero_offsets_rad"):
        AllegroCanConfig(zero_offsets_rad=(float("nan"),) * 16)
    with pytest.raises(ConfigError, match="channel"):
        AllegroCanConfig(channel=" ")
    with pytest.raises(ConfigError, match="stale_after_s"):
        AllegroCanConfig(stale_after_s=float("inf"))
