"""The shared YAML reader: bounded before any walk (alias bombs, recursion, depth, size, long integers),
duplicate keys found once, files that are not files named for what they are; every loader answers fast."""

from __future__ import annotations

import os
import time

import pytest
import yaml

from hardware.drivers.build import read_zero_offsets
from hardware.drivers.config import HardwareConfigError, load_hardware_config, read_pose_file
from hardware.drivers.tactile_usb import load_tactile_config
from hardware.errors import ConfigError, SceneError
from hardware.scene import load_scene, load_scene_text
from hardware.scene.yamlio import (
    MAX_YAML_BYTES,
    YamlFileError,
    duplicate_keys,
    parse_yaml_text,
    read_text_file,
    read_yaml_file,
)
from tasks import load_layout
from tasks.parse_bench import load_commands

BOMB = "".join(f"{a}: &{a} [" + ",".join([f"*{p}"] * 9 if p else ['"lol"'] * 9) + "]\n"
               for p, a in zip([None, *"abcdefgh"], "abcdefghi", strict=True))
"""The 'billion laughs': nine levels of nine aliases, 9^9 strings once expanded, under 400 bytes."""


def test_the_bomb_is_small_and_refused_at_once():
    assert len(BOMB) < 400
    t0 = time.perf_counter()
    with pytest.raises(YamlFileError, match=r"expands to more than 100000 values .*alias bomb"):
        parse_yaml_text(BOMB, "bomb.yaml")
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("text, message", [
    ("a: &a [*a]\n", "recursive alias"),
    ("a: &a {b: *a}\n", "recursive alias"),
    ("[" * 5000 + "]" * 5000, "nest more than 64 levels"),
    ("x: " + "{a: " * 3000 + "1" + "}" * 3000, "nest more than 64 levels"),
    ("- " * 3000 + "x\n", "nest"),
    ("x: " + "9" * 5000 + "\n", "an integer with 5000 digits"),
    ("x: !!python/object:os.system {}\n", "YAML value not allowed"),
    ("x: [1, 2\n", "YAML syntax error"),
    ("x: 1\x00\n", "YAML error"),
])
def test_hostile_documents_are_refused_quickly(text, message):
    t0 = time.perf_counter()
    with pytest.raises(YamlFileError, match=message):
        parse_yaml_text(text, "h.yaml")
    assert time.perf_counter() - t0 < 1.0


def test_one_parse_gives_nodes_data_and_duplicates():
    doc = parse_yaml_text("a: &x {b: 1, b: 2}\nc: *x\nd: 1e-3\ne: 1.5\n", "d.yaml")
    assert doc.data == {"a": {"b": 2}, "c": {"b": 2}, "d": 0.001, "e": 1.5}  # 1e-3 is a number (YAML 1.2)
    assert isinstance(doc.node, yaml.MappingNode)
    (dup,) = doc.duplicates  # the aliased mapping is looked at once
    assert (dup.loc, dup.line, dup.first_line) == (("a", "b"), 1, 1)
    assert doc.duplicate_problems() == ["d.yaml:1: a.b: duplicate key 'b' (first given on line 1); give each key once"]
    assert duplicate_keys(None) == []
    assert parse_yaml_text("", "e.yaml").data is None


def test_files_that_are_not_files(tmp_path):
    (tmp_path / "dir.yaml").mkdir()
    os.symlink(tmp_path / "b.yaml", tmp_path / "a.yaml")
    os.symlink(tmp_path / "a.yaml", tmp_path / "b.yaml")
    big = tmp_path / "big.yaml"
    big.write_text("x: 1\n" * (MAX_YAML_BYTES // 5 + 1))
    (tmp_path / "latin1.yaml").write_bytes(b"name: caf\xe9\n")
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    cases = {"dir.yaml": "is a directory", "a.yaml": "symbolic link loop", "big.yaml": f"at most {MAX_YAML_BYTES} bytes",
             "latin1.yaml": "not UTF-8", "fifo.yaml": "not a regular file", "nope.yaml": "not found"}
    for name, message in cases.items():
        with pytest.raises(YamlFileError, match=message):
            read_text_file(tmp_path / name, YamlFileError)
    (tmp_path / "ok.yaml").write_text("name: café\n")
    assert read_yaml_file(tmp_path / "ok.yaml").data == {"name": "café"}


def _bomb_file(tmp_path, name, prefix=""):
    path = tmp_path / name
    path.write_text(prefix + BOMB)
    return path


def test_every_loader_refuses_the_bomb_within_a_second(tmp_path):
    inline = tmp_path / "inline.yaml"  # a layout whose inline scene is the bomb
    inline.write_text("scene:\n  " + BOMB.replace("\n", "\n  ") + "\ntargets:\n  book: [0, 0, 0]\n")
    loaders = [
        (load_scene, _bomb_file(tmp_path, "scene.yaml"), SceneError),
        (load_hardware_config, _bomb_file(tmp_path, "rig.yaml"), HardwareConfigError),
        (load_tactile_config, _bomb_file(tmp_path, "tactile.yaml"), ConfigError),
        (load_layout, _bomb_file(tmp_path, "layout.yaml"), ConfigError),
        (load_layout, inline, ConfigError),
        (lambda p: read_pose_file(p, "T_table_camera"), _bomb_file(tmp_path, "pose.yaml"), ConfigError),
        (read_zero_offsets, _bomb_file(tmp_path, "zero.yaml"), ConfigError),
        (load_commands, _bomb_file(tmp_path, "commands.yaml"), ConfigError),
    ]
    for load, path, error in loaders:
        t0 = time.perf_counter()
        with pytest.raises(error, match="alias bomb"):
            load(path)
        assert time.perf_counter() - t0 < 1.0, load


def test_duplicate_keys_are_refused_by_every_loader(tmp_path):
    (tmp_path / "pose.yaml").write_text("T_table_camera: {position_m: [0, 0, 1], quat_wxyz: [1, 0, 0, 0]}\n"
                                        "T_table_camera: {position_m: [0, 0, 2], quat_wxyz: [1, 0, 0, 0]}\n")
    with pytest.raises(ConfigError, match=r"pose.yaml:2: T_table_camera: duplicate key"):
        read_pose_file(tmp_path / "pose.yaml", "T_table_camera")
    (tmp_path / "zero.yaml").write_text("zero_offsets_deg: [0]\nzero_offsets_deg: [" + ", ".join(["0"] * 16) + "]\n")
    with pytest.raises(ConfigError, match="zero.yaml:2: zero_offsets_deg: duplicate key"):
        read_zero_offsets(tmp_path / "zero.yaml")
    (tmp_path / "c.yaml").write_text("commands: []\ncommands: []\n")
    with pytest.raises(ConfigError, match="c.yaml:2: commands: duplicate key"):
        load_commands(tmp_path / "c.yaml")
    (tmp_path / "t.yaml").write_text("lut: a.json\nlut: b.json\n")
    with pytest.raises(ConfigError, match="t.yaml:2: lut: duplicate key"):
        load_tactile_config(tmp_path / "t.yaml")


def test_scene_text_too_large_is_refused():
    with pytest.raises(SceneError, match=f"at most {MAX_YAML_BYTES} bytes"):
        load_scene_text("#" * (MAX_YAML_BYTES + 1), "s.yaml")


def test_many_plain_values_are_not_called_an_alias_bomb():
    text = "x: [" + ",".join(["0"] * 100_001) + "]\n"
    with pytest.raises(YamlFileError, match="has more than 100000 values; split it") as info:
        parse_yaml_text(text, "many.yaml")
    assert "alias" not in str(info.value)


def test_a_scene_holds_at_most_100_objects():
    objects = "".join(f"  - {{name: o{i}, shape: box, size: [0.01, 0.01, 0.01], mass: 0.01, pose: [0, 0, 0]}}\n"
                      for i in range(101))
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match="objects: List should have at most 100 items"):
        load_scene_text("name: many\ntable: {size: [1.0, 0.8]}\nobjects:\n" + objects, "many.yaml")
    assert time.perf_counter() - t0 < 2.0
