"""``dexmove sim ...`` and ``dexmove bench sim`` through Typer's CliRunner."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "scenes"


def test_sim_check_default_scene_is_sound():
    res = runner.invoke(app, ["sim", "check", "--json"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    assert report["sound"] and not report["nan_detected"]
    assert report["max_penetration_m"] < 0.002
    assert report["contact_summary"].get("book / table", 0) >= 3


def test_sim_check_example_scene_with_meshes(tmp_path):
    res = runner.invoke(app, ["sim", "check", str(EXAMPLES / "demo_desk.yaml")])
    assert res.exit_code == 0, res.output
    assert "sound" in res.stdout


def test_bad_scene_file_exits_2_without_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ntable: {size: [1, 0.8]}\nobjects:\n  - {name: a, shape: sphere, size: [1], mass: 1, pose: [0, 0, 0]}\n")
    res = runner.invoke(app, ["sim", "check", str(bad)])
    assert res.exit_code == 2
    assert "bad.yaml" in res.output and "shape" in res.output
    assert "Traceback" not in res.output


def test_missing_scene_file_exits_2(tmp_path):
    res = runner.invoke(app, ["sim", "dryrun", str(tmp_path / "nope.yaml")])
    assert res.exit_code == 2
    assert "nope.yaml" in res.output


def test_scripted_dryrun_json_reports_the_push():
    res = runner.invoke(app, ["sim", "dryrun", "--scripted", "--json", "--push-cm", "8"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["moved"] and out["object"] == "book"
    assert 0.05 < out["displacement_m"] < 0.11


def test_scripted_dryrun_unknown_object_exits_2():
    res = runner.invoke(app, ["sim", "dryrun", "--scripted", "--object", "teapot"])
    assert res.exit_code == 2
    assert "teapot" in res.output and "book" in res.output


def test_bench_sim_json_keys():
    res = runner.invoke(app, ["bench", "sim", "--json", "--seconds", "0.3", "--camera-frames", "0"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    for key in ("physics_steps_per_s", "realtime_factor", "realtime_factor_with_sensors", "camera_fps"):
        assert key in out
    assert out["physics_steps_per_s"] > 0 and out["realtime_factor"] > 0
    assert out["arm"]["arm_dof"] == 7 and out["arm"]["realtime_factor_with_sensors"] > 0


@pytest.mark.render
def test_sim_view_snapshot_writes_png(tmp_path):
    out = tmp_path / "view.png"
    res = runner.invoke(app, ["sim", "view", "--snapshot", str(out)])
    assert res.exit_code == 0, res.output
    from PIL import Image

    img = Image.open(out)
    assert img.size == (3 * 640, 3 * 480)
    assert len(np.unique(np.asarray(img.convert("L")))) > 20  # not a blank image


@pytest.mark.render
def test_scripted_dryrun_snapshots(tmp_path):
    res = runner.invoke(app, ["sim", "dryrun", "--scripted", "--snapshot-dir", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "dryrun_book_panel.png").exists()
    assert (tmp_path / "dryrun_book_elbow.png").exists()


@pytest.mark.render
def test_scripted_dryrun_video_is_written_and_does_not_change_the_run(tmp_path):
    plain = json.loads(runner.invoke(app, ["sim", "dryrun", "--scripted", "--json"]).stdout)
    video = tmp_path / "run.mp4"
    res = runner.invoke(app, ["sim", "dryrun", "--scripted", "--json", "--video", str(video), "--video-fps", "10"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["end_xy_yaw"] == plain["end_xy_yaw"]
    import cv2

    cap = cv2.VideoCapture(str(video))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert abs(frames - 10 * plain["duration_s"]) <= 2


def test_dryrun_video_bad_extension_exits_2(tmp_path):
    res = runner.invoke(app, ["sim", "dryrun", "--video", str(tmp_path / "run.gif")])
    assert res.exit_code == 2
    assert ".gif" in res.output


@pytest.mark.render
def test_dryrun_moves_the_objects_of_the_default_command_with_dexmove_and_films_it(tmp_path):
    pytest.importorskip("rerun")
    video, gif, rrd = tmp_path / "d.mp4", tmp_path / "d.gif", tmp_path / "d.rrd"
    res = runner.invoke(app, ["sim", "dryrun", "--json", "--video", str(video), "--gif", str(gif), "--rerun", str(rrd)])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["command"] == "move the large can to region 2 and the book next to it"
    assert [g["object"] for g in out["goals"]] == ["large can", "book"]
    assert out["skill"] == "move_object_to_pose" and out["success"] and out["status"] == "succeeded"
    goals = {o["object"]: o for o in out["objects"] if o["target"] is not None}
    assert set(goals) == {"large can", "book"} and all(o["reached"] for o in goals.values())
    assert goals["book"]["moved_m"] > 0.2  # the book went most of the way across the table
    assert goals["book"]["final"] != goals["book"]["start"]
    import cv2
    from PIL import Image

    cap = cv2.VideoCapture(str(video))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert abs(frames - 15 * out["sim_s"]) <= 3  # 15 frames per simulated second
    assert 0 < gif.stat().st_size < 1_000_000 and Image.open(gif).n_frames > 20
    from dexmove_app.viz.replay import summarize_recording

    summary = summarize_recording(rrd)
    assert "/world/objects/book" in summary.rows and "/forces/thumb/planned" in summary.rows
    assert summary.sim_end_s == pytest.approx(out["sim_s"], abs=0.2)


def test_dryrun_command_that_cannot_be_planned_exits_2_before_moving():
    res = runner.invoke(app, ["sim", "dryrun", "--no-video", "--command", "move the teapot to region 1"])
    assert res.exit_code == 2
    assert "teapot" in res.output


@pytest.mark.render
def test_bench_perception_reports_milliseconds_per_call():
    res = runner.invoke(app, ["bench", "perception", "--json", "--objects", "book", "--repeats", "1"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    book = out["objects"]["book"]
    assert book["whole_frames_ms"] >= 1e3 * (book["capture_s"] + book["cloud_s"]) - 1.0
    assert 0 < book["perception_ms"] and out["perception_ms"] == book["perception_ms"]  # the call the skill makes
    assert book["points_before_sampling"] > 0
