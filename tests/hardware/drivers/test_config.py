"""Hardware configuration files: validation messages with file and line, the registry, building the rig."""

from __future__ import annotations

import math
import time
import uuid

import numpy as np
import pytest

from hardware.drivers import registry
from hardware.drivers.allegro_firmware_sim import AllegroFirmwareSim
from hardware.drivers.build import build_hardware_rig, safety_config
from hardware.drivers.config import (
    EXAMPLE_CONFIG,
    HardwareConfigError,
    load_hardware_config,
    load_hardware_config_text,
    read_pose_file,
    rpy_to_quat,
)
from hardware.drivers.registry import DriverEntry, resolve_driver
from hardware.drivers.standins.franky import make_franky
from hardware.drivers.standins.realsense import make_pyrealsense2
from hardware.errors import RegistryError, SafetyError
from hardware.geometry import Pose3D
from hardware.interfaces import TactileSensor
from hardware.tactile_layout import NUM_MARKERS
from hardware.types import TactileFrame, TactileReading

MINIMAL = """\
name: bench
arm: {type: franka_fr3, address: 10.0.0.2}
hand: {type: allegro_v4_can, interface: virtual, channel: CHANNEL}
cameras:
  - {name: top, type: realsense, serial: "111", extrinsics: {position_m: [0, 0, 0.8], rpy_deg: [180, 0, 0]}}
tactile: {type: tactile_usb}
tracker:
  type: aruco
  cameras: [top]
  objects:
    - name: block
      rest_height_m: 0.025
      markers: [{id: 0, size_m: 0.04, pose_in_object: {position_m: [0, 0, 0.025]}}]
"""


def problems(text: str) -> list[str]:
    with pytest.raises(HardwareConfigError) as e:
        load_hardware_config_text(text, source="rig.yaml")
    return e.value.problems


def test_example_config_loads_and_resolves_files():
    cfg = load_hardware_config(EXAMPLE_CONFIG)
    assert cfg.arm.address == "172.16.0.2" and cfg.hand.channel == "can0" and len(cfg.cameras) == 3
    left = cfg.cameras[1]
    pose = read_pose_file(cfg.resolve(left.extrinsics_file), "T_table_camera")
    assert np.allclose(pose.position, [0.05, 0.85, 0.55])
    s = safety_config(cfg)
    assert s.stale_after_s == 0.1 and s.max_wrist_angular_speed_rad_s == pytest.approx(math.radians(86))


def test_errors_name_file_line_field_and_allowed_values():
    text = MINIMAL.replace("type: franka_fr3", "type: ur5").replace("serial: \"111\"", "serial: \"111\", fps: 31")
    lines = problems(text)
    assert any(p.startswith("rig.yaml:2: arm.type:") and "'franka_fr3'" in p and "ur5" in p for p in lines)
    assert any(p.startswith("rig.yaml:5: cameras[0] (top).fps:") and "30" in p for p in lines)


def test_cross_field_problems():
    lines = problems(MINIMAL.replace("cameras: [top]", "cameras: [top, side]"))
    assert any(p.startswith("rig.yaml:9: tracker.cameras[1]") and "no camera named 'side'; cameras: top" in p
               for p in lines)
    lines = problems(MINIMAL.replace("pose_in_object: {position_m: [0, 0, 0.025]}}]",
                                     "pose_in_object: {position_m: [0, 0, 0.025]}}, {id: 0, size_m: 0.04}]"))
    assert any("markers[1].id" in p and "marker id 0 is already used by 'block'" in p for p in lines)
    lines = problems(MINIMAL.replace("extrinsics: {position_m: [0, 0, 0.8], rpy_deg: [180, 0, 0]}", "width: 640"))
    assert any("exactly one of extrinsics or extrinsics_file" in p for p in lines)
    lines = problems(MINIMAL + "bogus: 1\n")
    assert any(p.startswith("rig.yaml:14: bogus: unknown key") for p in lines)


def test_missing_file_points_at_the_example(tmp_path):
    with pytest.raises(HardwareConfigError, match="file not found.*example_rig.yaml"):
        load_hardware_config(tmp_path / "nope.yaml")


def test_rpy_is_fixed_axis_xyz():
    q = rpy_to_quat(np.radians([0.0, 0.0, 90.0]))
    assert np.allclose(Pose3D(np.zeros(3), q).rotation @ [1, 0, 0], [0, 1, 0])
    R = Pose3D(np.zeros(3), rpy_to_quat(np.radians([180.0, 0.0, 0.0]))).rotation
    assert np.allclose(R @ [0, 0, 1], [0, 0, -1])


def test_registry_lists_what_exists():
    with pytest.raises(RegistryError, match="unknown arm driver type 'ur5'; known arm drivers: franka_fr3"):
        resolve_driver("arm", "ur5")
    with pytest.raises(RegistryError, match="roles: arm, hand, camera, tactile, tracker"):
        resolve_driver("gripper", "x")
    assert resolve_driver("hand", "allegro_v4_can").__name__ == "AllegroCanHand"
    # the tactile driver is wired by module path; its class is discovered
    assert resolve_driver("tactile", "tactile_usb").__name__ == "USBTactileSensor"
    # every type the config schema accepts is registered
    from hardware.drivers.config import HardwareConfig
    for role, field in (("arm", "arm"), ("hand", "hand"), ("tactile", "tactile"), ("tracker", "tracker")):
        section = HardwareConfig.model_fields[field].annotation
        (type_name,) = section.model_fields["type"].annotation.__args__
        assert (role, type_name) in registry.DRIVERS


def test_registry_entry_whose_module_is_missing(monkeypatch):
    monkeypatch.setitem(registry.DRIVERS, ("arm", "ur5"), DriverEntry("arm", "ur5", "hardware.drivers.ur5:UR5", "x"))
    with pytest.raises(RegistryError, match="its module hardware.drivers.ur5 is not part of this installation"):
        resolve_driver("arm", "ur5")


def test_hand_gains_and_offsets_reach_the_driver(tmp_path):
    from hardware.calibration import write_zero_offsets
    from hardware.drivers.build import _hand

    write_zero_offsets(tmp_path / "zero.yaml", np.radians(np.arange(16.0)))
    text = MINIMAL.replace("channel: CHANNEL}", "channel: x, zero_offsets_file: zero.yaml, kp_pwm_per_rad: "
                           + str([3000.0] * 16) + "}")
    cfg = load_hardware_config_text(text, "rig.yaml", base_dir=tmp_path)
    hand = _hand(cfg)
    assert hand.config.kp_pwm_per_rad == (3000.0,) * 16
    assert np.allclose(hand.config.zero_offsets_rad, np.radians(np.arange(16.0)))
    lines = problems(MINIMAL.replace("channel: CHANNEL}", "channel: x, kd_pwm_s_per_rad: [1, 2]}"))
    assert any("hand.kd_pwm_s_per_rad: expected 16 values" in p for p in lines)


class BenchTactile(TactileSensor):
    """A tactile sensor with no contact (for building the rig without the fingertip cameras)."""

    def __init__(self):
        super().__init__("bench_tactile")

    def read(self) -> TactileFrame:
        r = TactileReading(np.zeros((NUM_MARKERS, 4)), 0.0, float("nan"), False, np.full(3, np.nan),
                           np.ones(NUM_MARKERS, bool))
        return TactileFrame(time.monotonic(), (r,) * 4)

    def reset_reference(self) -> None:
        pass


def test_build_the_rig_against_the_stand_ins(monkeypatch):
    monkeypatch.setitem(registry.DRIVERS, ("tactile", "tactile_usb"),
                        DriverEntry("tactile", "tactile_usb", f"{__name__}:BenchTactile", "test"))
    channel = f"rig-{uuid.uuid4().hex[:8]}"
    cfg = load_hardware_config_text(MINIMAL.replace("CHANNEL", channel), "rig.yaml")
    color = np.full((480, 640, 3), 255, np.uint8)
    rs = make_pyrealsense2({"111": lambda: (color, np.full((480, 640), 800, np.uint16))})
    rig = build_hardware_rig(cfg, modules={"franky": make_franky(), "pyrealsense2": rs})
    assert rig.mode == "hardware" and set(rig.cameras) == {"top"} and rig.monitor is not None
    with AllegroFirmwareSim(channel), rig:
        assert rig.monitor._thread.is_alive()
        assert rig.hand.read_state().positions_rad.shape == (16,)
        frame = rig.tracker.read()
        assert frame["block"].lost  # a blank image: no marker
        assert rig.cameras["top"].capture().depth_m[0, 0] == pytest.approx(0.8)
        p = rig.arm.read_state().wrist_pose
        applied = rig.arm.command_wrist_pose(Pose3D(p.position + [0.0, 0.0, 2.0], p.quat))
        assert applied.position[2] <= cfg.safety.workspace_upper_m[2]
        assert rig.monitor.log("clamped")
        rig.monitor.emergency_stop("test")
        with pytest.raises(SafetyError):
            rig.hand.command_positions(rig.hand.read_state().positions_rad)
    assert rig.monitor._thread is None and not rig.hand.is_connected
