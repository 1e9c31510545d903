"""Watching runs (dexmove_app.viz): recordings render the world apart from the skill and change nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from dexmove_app.dryrun import run_language_dryrun
from dexmove_app.viz import RunObserver, RunState, Watch, make_watch
from hardware.geometry import Pose2D
from hardware.sim import SimRigSettings, build_sim_rig

COMMAND = "move the book 10 cm forward"


def _dryrun(tmp_path=None):
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    files = {} if tmp_path is None else {"video": tmp_path / "v.mp4", "gif": tmp_path / "v.gif",
                                         "rerun": tmp_path / "v.rrd"}
    watch = make_watch(world, world.scene, **files)
    with rig, watch.attached(rig):
        result = run_language_dryrun(rig, COMMAND, events=watch.task_event)
    return world.data.qpos.copy(), result, files


@pytest.mark.render
def test_a_recorded_run_ends_exactly_where_the_unrecorded_one_does_and_reads_back(tmp_path):
    pytest.importorskip("rerun")
    plain_qpos, plain, _ = _dryrun()
    qpos, recorded, files = _dryrun(tmp_path)
    assert plain.success and recorded.success
    assert np.array_equal(qpos, plain_qpos)  # every body, bit for bit
    assert [o.final for o in recorded.objects] == [o.final for o in plain.objects]
    from dexmove_app.viz.replay import summarize_recording

    summary = summarize_recording(files["rerun"])
    for entity in ("/world/objects/book", "/world/hand/boxes", "/world/targets/book",
                   "/world/cloud/book", "/world/chunk", "/tactile/index/image", "/tactile/index/shear",
                   "/forces/index/measured", "/forces/index/planned", "/phase", "/world/regions/region\\ 1"):
        assert summary.rows.get(entity, 0) > 0, entity
    assert summary.sim_start_s == pytest.approx(0.0, abs=0.05)
    assert summary.sim_end_s == pytest.approx(recorded.sim_s, abs=0.1)
    assert files["video"].stat().st_size > 10_000 and files["gif"].stat().st_size > 1_000


@pytest.mark.render
def test_run_with_video_and_rerun_reports_what_it_reports_without(tmp_path):
    pytest.importorskip("rerun")
    runner = CliRunner()
    plain = runner.invoke(app, ["run", COMMAND, "--json"])
    watched = runner.invoke(app, ["run", COMMAND, "--json", "--video", str(tmp_path / "r.mp4"),
                                  "--rerun", str(tmp_path / "r.rrd")])
    assert plain.exit_code == 0 and watched.exit_code == 0, watched.output
    a, b = json.loads(plain.stdout), json.loads(watched.stdout)
    assert a["results"] == b["results"] and a["skill"] == b["skill"] == "move_object_to_pose"
    assert (tmp_path / "r.mp4").exists() and (tmp_path / "r.rrd").exists()


class Ticks(RunObserver):
    def __init__(self):
        self.times, self.phases = [], []

    def on_tick(self, now_s, state):
        self.times.append(now_s)

    def on_skill(self, e, state):
        self.phases.append(state.phase)


def test_the_watch_sees_every_sleep_and_gives_the_clock_back(sim):
    world, rig = sim
    original = rig.clock
    ticks = Ticks()
    watch = Watch([ticks])
    with watch.attached(rig):
        assert rig.clock is not original
        rig.clock.sleep(0.1)
        rig.clock.sleep(0.05)
    assert rig.clock is original
    assert ticks.times == pytest.approx([0.0, 0.1, 0.15], abs=world.timestep_s)


def test_the_state_follows_plan_phase_and_step_events():
    from skills import SkillEvent
    from tasks.executor import TaskEvent

    state = RunState()
    state.update_task(TaskEvent("plan", 0.0, {"moves": [{"object": "book", "x": 0.1, "y": 0.2, "yaw_deg": 90.0,
                                                          "kind": "place"}]}))
    state.update_skill(SkillEvent("s", "phase", 0.1, {"phase": "push"}))
    state.update_skill(SkillEvent("s", "step", 0.2, {"force_mm": [1, 2, 0, 0], "in_contact": [True, True, False, False],
                                                     "planned_force_mm": [1.5, 1.5, 0, 0]}))
    assert state.targets["book"].yaw == pytest.approx(np.pi / 2) and state.phase == "push"
    assert state.force_mm.tolist() == [1, 2, 0, 0] and state.planned_force_mm.tolist() == [1.5, 1.5, 0, 0]
    state.update_skill(SkillEvent("s", "done", 0.3, {"result": {}}))
    assert state.phase == "" and state.planned_force_mm is None


@pytest.mark.render
def test_the_overlay_outlines_the_target_and_fills_the_force_bars():
    from dexmove_app.viz.overlay import FORCE_FULL_SCALE_MM, draw_overlay
    from hardware.sim import ViewCamera

    world, _ = build_sim_rig(SimRigSettings(perception="model"))
    state = RunState(targets={"book": Pose2D(0.2, -0.2, 0.0)}, active="book", phase="push",
                     force_mm=np.array([FORCE_FULL_SCALE_MM, 0.0, 0.0, 0.0]),
                     in_contact=np.array([True, False, False, False]))
    with ViewCamera(world, "elbow") as view:
        blank = np.zeros((view.height, view.width, 3), np.uint8)
        frame = draw_overlay(blank.copy(), view, world.scene, state, 1.0)
        corner = world.scene.object("book").footprint(Pose2D(0.2, -0.2, 0.0))[0]
        uv, _ = view.project(np.array([[*corner, 0.002]]))
    u, v = uv[0]
    patch = frame[int(v) - 3:int(v) + 4, int(u) - 3:int(u) + 4]
    assert patch[..., 1].max() > 150  # the green outline passes through the target's corner
    h = frame.shape[0]
    index_bar = frame[h - 28 - 80:h - 30, :, 1]  # rows inside a full bar
    assert (index_bar > 150).any(axis=0).sum() >= 10  # a full green bar, at least 10 px wide


def test_the_tactile_image_shows_where_the_gel_is_pressed_and_arrows_run_along_the_rings():
    pytest.importorskip("rerun")
    from dexmove_app.viz.rerun_log import TACTILE_IMAGE_PX, tactile_arrows, tactile_image
    from hardware.tactile_layout import marker_layout

    field = np.zeros((33, 4))
    field[0, 3] = 1.0  # the pole pressed
    img = tactile_image(field)
    assert img.shape == (TACTILE_IMAGE_PX, TACTILE_IMAGE_PX)
    r, c = np.unravel_index(np.argmax(img), img.shape)
    assert abs(r - TACTILE_IMAGE_PX / 2) <= 1 and abs(c - TACTILE_IMAGE_PX / 2) <= 1
    field[:, 0], field[:, 2] = 1.0, 1.0  # shear along e1 (the rings' direction) everywhere
    origins, vectors = tactile_arrows(field)
    ring = marker_layout().polar_rad > 0
    radial = origins[ring] - TACTILE_IMAGE_PX / 2
    cos = np.einsum("ij,ij->i", radial, vectors[ring]) / (np.linalg.norm(radial, axis=1) * np.linalg.norm(vectors[ring], axis=1))
    assert np.abs(cos).max() < 1e-6


def test_replay_says_what_a_recording_holds_and_how_to_open_it_without_a_display(tmp_path, monkeypatch):
    pytest.importorskip("rerun")
    from dexmove_app.viz.rerun_log import RerunLog
    from skills import SkillEvent

    world, _ = build_sim_rig(SimRigSettings(perception="model"))
    path = tmp_path / "r.rrd"
    log = RerunLog(path, world.scene, world=None)  # as on the real robot: no world
    state = RunState()
    for k in range(3):
        e = SkillEvent("s", "step", k / 30, {"force_mm": [k, 0, 0, 0], "wrist_pos": [0.0, 0.0, 0.2],
                                             "obj": [0.1, 0.0, 0.0], "tactile": np.zeros((4, 33, 4))})
        log.on_skill(e, state)
    log.close()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    res = CliRunner().invoke(app, ["replay", str(path), "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["rows"]["/forces/index/measured"] == 3 and "/world/table/top" in out["entities"]
    assert out["sim_end_s"] == pytest.approx(2 / 30, abs=1e-6)
    res = CliRunner().invoke(app, ["replay", str(path)])
    assert res.exit_code == 0 and "no display here" in res.output and "rerun" in res.output
    res = CliRunner().invoke(app, ["replay", str(tmp_path / "missing.rrd")])
    assert res.exit_code == 2 and "missing.rrd" in res.output


def test_run_and_tidy_refuse_recording_files_of_the_wrong_kind_before_anything_moves(tmp_path):
    pytest.importorskip("rerun")
    runner = CliRunner()
    res = runner.invoke(app, ["run", COMMAND, "--video", str(tmp_path / "r.gif")])
    assert res.exit_code == 2 and ".gif" in res.output
    layout = Path(__file__).resolve().parents[2] / "tasks" / "data" / "desk_tidy.yaml"
    res = runner.invoke(app, ["tidy", str(layout), "--rerun", str(tmp_path / "t.txt")])
    assert res.exit_code == 2 and "must end in .rrd" in res.output
    assert not list(tmp_path.iterdir())
