"""The USB tactile sensor driver, exercised through video files written with the synthetic renderer."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from dexmove.tactile import DepthLUT, Indenter, Press, SensorRenderer
from dexmove.tactile.samples import write_video
from hardware.allegro import FINGERS
from hardware.drivers.tactile_usb import (
    TactileCamera,
    TactileUSBConfig,
    USBTactileSensor,
    from_hardware_config,
    load_tactile_config,
)
from hardware.errors import ConfigError, DeviceError, StaleSensorError
from hardware.tactile_vision import BadFrameError, ProcessTactileBank

N_REF = 4


@pytest.fixture(scope="module")
def renderer():
    return SensorRenderer(seed=11)


@pytest.fixture(scope="module")
def sensor_dir(tmp_path_factory, renderer):
    """Four finger videos: N_REF unloaded frames then presses of finger-dependent depth; a LUT; a config."""
    d = tmp_path_factory.mktemp("tactile_usb")
    m = renderer.model
    for k, f in enumerate(FINGERS):
        frames = [renderer.render().image for _ in range(N_REF)]
        press = Press.at(m, 0.45, 0.5 + k, 4e-4 + 2e-4 * k, Indenter("flat"), (2e-4, 0))
        frames += [renderer.render([press]).image for _ in range(3)]
        write_video(d / f"{f}.avi", frames)
    x = np.linspace(0, 0.004, 200)
    DepthLUT(renderer.true_relative_difference(x), x).save(d / "lut.json")
    cfg = {"lut": "lut.json", "fingers": {f: {"device": f"{f}.avi"} for f in FINGERS},
           "reference_frames": N_REF, "stale_after_s": 0.5}
    (d / "tactile.yaml").write_text(yaml.safe_dump(cfg))
    return d


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_reads_four_fingers_from_video_files(sensor_dir):
    cfg, base = load_tactile_config(sensor_dir / "tactile.yaml")
    with USBTactileSensor(cfg, base_dir=base) as sensor:
        # by default one finger after another (the fastest on a 2-core machine, dexmove bench tactile)
        assert not isinstance(sensor.bank, ProcessTactileBank) and sensor.bank.threads == 1
        frame = sensor.read()
        assert len(frame.fingers) == 4 and frame.field.shape == (4, 33, 4)
        depth = frame.depth_m
        assert np.all(frame.in_contact)
        np.testing.assert_allclose(depth, [4e-4, 6e-4, 8e-4, 10e-4], atol=0.08e-3)  # FFV1 is lossless
        assert np.all(np.diff(depth) > 0)
        assert frame.stamp_s <= sensor._clock()
        assert all(r.marker_valid.all() for r in frame.fingers)


def test_worker_processes_read_what_the_driver_reads_on_its_own_thread(sensor_dir):
    cfg, base = load_tactile_config(sensor_dir / "tactile.yaml")
    readings = {}
    for parallel in ("threads", "processes"):
        with USBTactileSensor(cfg.model_copy(update={"parallel": parallel, "threads": 2}), base_dir=base) as sensor:
            readings[parallel] = sensor.read()
            assert sensor.bank.process([None] * 4) == [None] * 4
    a, b = readings["threads"], readings["processes"]
    np.testing.assert_array_equal(a.field, b.field)
    np.testing.assert_array_equal(a.depth_m, b.depth_m)
    with pytest.raises(ConfigError, match="parallel"):
        from_hardware_config({**yaml.safe_load((sensor_dir / "tactile.yaml").read_text()), "parallel": "fibres"},
                             sensor_dir)


def test_from_hardware_config_accepts_a_file_or_inline_options(sensor_dir):
    s = from_hardware_config({"config": "tactile.yaml"}, sensor_dir)
    assert isinstance(s, USBTactileSensor) and s.cameras[0].is_file
    inline = yaml.safe_load((sensor_dir / "tactile.yaml").read_text())
    s2 = from_hardware_config(inline, sensor_dir)
    assert s2.config.reference_frames == N_REF
    with pytest.raises(ConfigError, match="fingers.thumb"):
        from_hardware_config({**inline, "fingers": {**inline["fingers"], "thumb": {"device": 1, "x": 2}}}, sensor_dir)


def test_config_errors_name_the_field(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text(yaml.safe_dump({"lut": "l.json", "fingers": {"index": {"device": 0}}, "fourcc": "MJPEG"}))
    with pytest.raises(ConfigError) as e:
        load_tactile_config(p)
    msg = str(e.value)
    assert str(p) in msg and "fingers" in msg and "missing: ['middle', 'ring', 'thumb']" in msg
    assert "fourcc" in msg and "4 characters" in msg
    with pytest.raises(ConfigError, match="not found"):
        load_tactile_config(tmp_path / "none.yaml")


def test_a_frozen_camera_goes_stale(sensor_dir, renderer, tmp_path):
    img = renderer.render(noise=False).image  # the same bytes every frame
    for f in FINGERS:
        write_video(tmp_path / f"{f}.avi", [img] * 12)
    (tmp_path / "lut.json").write_bytes((sensor_dir / "lut.json").read_bytes())
    cfg = TactileUSBConfig(lut="lut.json", fingers={f: {"device": f"{f}.avi"} for f in FINGERS},
                           reference_frames=1, max_identical_frames=2, stale_after_s=0.1)
    clock = FakeClock()
    with USBTactileSensor(cfg, base_dir=tmp_path, clock=clock) as sensor:
        clock.t += 0.05
        assert sensor.read().stamp_s == clock.t  # one repeat is tolerated
        clock.t += 0.2  # from now on the repeats count as a frozen camera: nothing new arrives
        with pytest.raises(StaleSensorError, match="ms old"):
            sensor.read()


def test_end_of_video_is_an_error_unless_looping(sensor_dir):
    cfg, base = load_tactile_config(sensor_dir / "tactile.yaml")
    with USBTactileSensor(cfg, base_dir=base) as sensor:
        for _ in range(3):
            sensor.read()
        with pytest.raises(DeviceError, match="ended"):
            sensor.read()
    looping = cfg.model_copy(update={"loop_video": True})
    with USBTactileSensor(looping, base_dir=base) as sensor:
        for _ in range(6):
            sensor.read()


def test_wrong_size_frames_are_refused(tmp_path):
    write_video(tmp_path / "small.avi", [np.zeros((240, 320), np.uint8)] * 3)
    cam = TactileCamera(str(tmp_path / "small.avi"))
    cam.open()
    with pytest.raises(BadFrameError, match="320x240 px, expected 640x480"):
        cam.read()
    cam.release()


class RecordingCapture:
    """Stands in for cv2.VideoCapture on a V4L2 device: records the order of set() calls."""

    def __init__(self, index, backend, size=(640, 480)):
        self.calls, self.size = [], size

    def isOpened(self):
        return True

    def set(self, prop, value):
        self.calls.append(prop)
        return True

    def get(self, prop):
        import cv2

        return {cv2.CAP_PROP_FRAME_WIDTH: self.size[0], cv2.CAP_PROP_FRAME_HEIGHT: self.size[1]}.get(prop, 0)

    def release(self):
        pass


def test_fourcc_is_set_before_size_and_fps():
    import cv2

    made = []
    cam = TactileCamera(3, capture_factory=lambda *a: made.append(RecordingCapture(*a)) or made[-1])
    cam.open()
    assert made[0].calls == [cv2.CAP_PROP_FOURCC, cv2.CAP_PROP_FRAME_WIDTH, cv2.CAP_PROP_FRAME_HEIGHT,
                             cv2.CAP_PROP_FPS, cv2.CAP_PROP_BUFFERSIZE]


def test_a_camera_in_another_mode_is_refused():
    cam = TactileCamera("/dev/video9", capture_factory=lambda *a: RecordingCapture(*a, size=(1280, 800)))
    with pytest.raises(DeviceError, match="delivers 1280x800, expected 640x480 MJPG"):
        cam.open()


def test_read_before_connect_is_refused(sensor_dir):
    cfg, base = load_tactile_config(sensor_dir / "tactile.yaml")
    from hardware.errors import NotConnectedError

    with pytest.raises(NotConnectedError):
        USBTactileSensor(cfg, base_dir=base).read()
