"""Skill and goal-parser plugins through entry points: found without importing, loaded on first use, usable
with ``--skill`` / ``--parser`` and the API, and a broken one is one clear error that spares the others."""

from __future__ import annotations

import importlib
import json
import uuid
from pathlib import Path

import pytest
from typer.testing import CliRunner

import skills.base as skills_base
import tasks.parsing.base as parsing_base
from dexmove_app.cli.main import app
from hardware.errors import ConfigError, RegistryError
from skills import MoveGoal, Skill, available_skills, get_skill, load_skill_plugins
from skills.plugins import PARSER_GROUP, SKILL_GROUP, PluginError, entry_point_names
from tasks import ExecutorConfig, TaskExecutor, available_parsers, get_parser
from tasks.goals import GoalSet
from tasks.parsing import GoalParser, load_parser_plugins
from tasks.skill_choice import choose_skill

runner = CliRunner()
HERE = "tests.skills.test_plugins"


class RelayPush(Skill[MoveGoal]):
    """A move skill from a 'plugin': runs the single-contact pusher as its sub-skill."""

    goal_type = MoveGoal

    def execute(self, rig, goal, ctx):
        return ctx.run_skill("single_contact_push", goal, timeout_s=20.0)


class ForwardParser(GoalParser):
    """A goal parser from a 'plugin': whatever the text, the book 5 cm forward (+x)."""

    def parse(self, text, state, image=None):
        p = state.pose("book")
        return GoalSet(goals=[MoveGoal(object="book", x=p.x + 0.05, y=p.y, yaw=p.yaw)], text=text)


class NotASkill:
    pass


@pytest.fixture(autouse=True)
def forget_plugins():
    """Plugins registered by a test are forgotten after it (built-ins loaded meanwhile stay)."""
    skills0, parsers0 = set(skills_base._REGISTRY), set(parsing_base._REGISTRY)
    yield
    for name in set(skills_base._REGISTRY) - skills0 - set(skills_base.BUILTIN_SKILLS):
        del skills_base._REGISTRY[name]
    for name in set(parsing_base._REGISTRY) - parsers0 - set(parsing_base._BUILTIN_MODULES):
        del parsing_base._REGISTRY[name]


def install(site: Path, monkeypatch, entries: dict[str, dict[str, str]], modules: dict[str, str] | None = None,
            dist: str = "dexmove-test-plugins") -> None:
    """A distribution ``dist`` 0.1 in ``site`` (put on sys.path) with ``entries`` {group: {name: value}} and
    ``modules`` {module name: source}, as pip would leave it."""
    info = site / f"{dist.replace('-', '_')}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in names.items()) for group, names in entries.items()))
    for mod, source in (modules or {}).items():
        (site / f"{mod}.py").write_text(source)
    monkeypatch.syspath_prepend(str(site))
    importlib.invalidate_caches()


def test_a_plugin_skill_is_listed_without_import_and_loaded_on_first_use(tmp_path, monkeypatch) -> None:
    mod = f"plugin_{uuid.uuid4().hex[:8]}"
    source = ("from skills import MoveGoal, Skill, SkillResult\n\n"
              "class Hold(Skill[MoveGoal]):\n    goal_type = MoveGoal\n\n"
              "    def execute(self, rig, goal, ctx):\n        return SkillResult(True, 'held')\n")
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"hold_still": f"{mod}:Hold"}}, {mod: source})
    assert "hold_still" in available_skills() and "hold_still" in entry_point_names(SKILL_GROUP)
    import sys

    assert mod not in sys.modules  # listing imported nothing
    skill = get_skill("hold_still")
    assert type(skill).__name__ == "Hold" and skill.name == "hold_still" and mod in sys.modules
    assert choose_skill("hold_still").skill.name == "hold_still"  # what --skill NAME resolves through


def test_a_module_entry_point_that_registers_its_own_skill(tmp_path, monkeypatch) -> None:
    mod = f"plugin_{uuid.uuid4().hex[:8]}"
    source = ("from skills import MoveGoal, Skill, SkillResult, register_skill\n\n"
              "@register_skill('self_registered')\nclass Own(Skill[MoveGoal]):\n    goal_type = MoveGoal\n\n"
              "    def execute(self, rig, goal, ctx):\n        return SkillResult(True)\n")
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"self_registered": mod}}, {mod: source})
    assert type(get_skill("self_registered")).__name__ == "Own"


@pytest.mark.parametrize("value, source, cause", [
    ("{mod}:Skill", "import not_a_module_anywhere\n", "ModuleNotFoundError: No module named 'not_a_module_anywhere'"),
    ("{mod}:Skill", "def broken(:\n", "SyntaxError"),
    ("{mod}:Skill", "raise RuntimeError('no licence server')\n", "RuntimeError: no licence server"),
    ("{mod}:Missing", "x = 1\n", "AttributeError"),
    (f"{HERE}:NotASkill", None, f"points at {HERE}.NotASkill, which is not a Skill subclass"),
    ("{mod}", "x = 1\n", "loaded, but no skill named 'broken' was registered"),
])
def test_a_broken_plugin_is_one_clear_error_and_spares_the_others(tmp_path, monkeypatch, value, source,
                                                                  cause) -> None:
    mod = f"plugin_{uuid.uuid4().hex[:8]}"
    value = value.format(mod=mod)
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"broken": value, "relay_push": f"{HERE}:RelayPush"}},
            {mod: source} if source else None, dist="dexmove-broken")
    with pytest.raises(PluginError) as err:
        get_skill("broken")
    text = str(err.value)
    assert text.startswith("skill plugin 'broken' (entry point 'broken = ")
    assert f"= {value}' in group 'dexmove.skills' of the distribution dexmove-broken 0.1" in text
    assert cause in text and "Traceback" not in text
    assert isinstance(err.value, RegistryError)  # the CLI's exit 2
    assert get_skill("relay_push").name == "relay_push"  # the other plugin of the same package works
    assert get_skill("single_contact_push").name == "single_contact_push"  # and the built-ins
    assert {"broken", "relay_push", "single_contact_push"} <= set(available_skills())
    assert set(load_skill_plugins()) == {"broken"}


def test_cli_reports_a_broken_plugin_in_one_line_and_lists_skills_for_a_typo(tmp_path, monkeypatch) -> None:
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"broken": "plugin_nowhere_at_all:Skill",
                                                  "relay_push": f"{HERE}:RelayPush"}})
    res = runner.invoke(app, ["run", "move the book 5 cm forward", "--skill", "broken"])
    assert res.exit_code == 2, res.output
    text = " ".join(res.output.split())
    assert "skill plugin 'broken' (entry point 'broken = plugin_nowhere_at_all:Skill'" in text
    assert "No module named 'plugin_nowhere_at_all'" in text and "Traceback" not in res.output
    res = runner.invoke(app, ["run", "move the book 5 cm forward", "--skill", "relay_pusj"])
    assert res.exit_code == 2
    assert "unknown skill 'relay_pusj'; registered skills:" in " ".join(res.output.split())
    assert "'relay_push'" in res.output


def test_doctor_lists_each_plugin_and_names_the_broken_one(tmp_path, monkeypatch) -> None:
    from rich.console import Console

    from dexmove_app.cli.doctor import _plugins_table
    from dexmove_app.doctor import _plugins_report

    install(tmp_path, monkeypatch, {SKILL_GROUP: {"broken": "plugin_nowhere_at_all:Skill",
                                                  "relay_push": f"{HERE}:RelayPush"}})
    report = _plugins_report()
    skills = report["skills"]
    assert skills["relay_push"] == {"ok": True, "problem": None}
    assert not skills["broken"]["ok"] and "No module named 'plugin_nowhere_at_all'" in skills["broken"]["problem"]
    console = Console(width=200, record=True)
    console.print(_plugins_table({"plugins": report}))
    text = console.export_text()
    assert "relay_push" in text and "broken" in text and "plugin_nowhere_at_all" in text


def test_a_plugin_move_skill_runs_with_skill_name_in_the_cli(tmp_path, monkeypatch) -> None:
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"relay_push": f"{HERE}:RelayPush"}})
    res = runner.invoke(app, ["run", "move the book 5 cm forward", "--skill", "relay_push", "--max-attempts", "1",
                              "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["skill"] == "relay_push" and out["success"] is True
    assert out["perception"] == "camera"  # the simulated run perceives by camera unless told otherwise


def test_executor_events_of_a_plugin_nest_its_sub_skill(tmp_path, monkeypatch, sim) -> None:
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"relay_push": f"{HERE}:RelayPush"}})
    world, rig = sim
    start = world.object_pose("book").to_pose2d()
    events = []
    report = TaskExecutor(rig, ExecutorConfig(skill="relay_push", max_attempts=1), events.append).run(
        [MoveGoal(object="book", x=start.x + 0.05, y=start.y, yaw=start.yaw)])
    assert report.success
    names = {e.skill_event.skill for e in events if e.skill_event is not None}
    assert names == {"relay_push", "relay_push/single_contact_push"}
    assert world.object_pose("book").to_pose2d().x > start.x + 0.04


def test_a_skill_whose_goal_is_not_a_pose_is_refused_by_the_task_layer(tmp_path, monkeypatch) -> None:
    mod = f"plugin_{uuid.uuid4().hex[:8]}"
    source = ("from skills import Skill, SkillGoal, SkillResult\n\nclass Wave(SkillGoal):\n    times: int\n\n"
              "class Waver(Skill[Wave]):\n    goal_type = Wave\n\n"
              "    def execute(self, rig, goal, ctx):\n        return SkillResult(True)\n")
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"wave": f"{mod}:Waver"}}, {mod: source})
    with pytest.raises(ConfigError, match="skill 'wave' takes Wave goals, but tasks move objects to poses"):
        choose_skill("wave")


def test_a_builtin_name_cannot_be_taken_over(tmp_path, monkeypatch) -> None:
    install(tmp_path, monkeypatch, {SKILL_GROUP: {"single_contact_push": f"{HERE}:RelayPush"}})
    assert type(get_skill("single_contact_push")).__name__ == "SingleContactPush"
    problems = load_skill_plugins()
    assert "'single_contact_push' is built in" in problems["single_contact_push"]


def test_goal_parser_plugins(tmp_path, monkeypatch) -> None:
    install(tmp_path, monkeypatch, {PARSER_GROUP: {"forward": f"{HERE}:ForwardParser",
                                                   "broken_parser": "plugin_nowhere_at_all:Parser"}})
    assert {"forward", "broken_parser", "offline", "llm"} <= set(available_parsers())
    parser = get_parser("forward")
    assert isinstance(parser, ForwardParser) and parser.name == "forward"
    with pytest.raises(PluginError, match=r"goal parser plugin 'broken_parser' \(entry point 'broken_parser = "
                                          r"plugin_nowhere_at_all:Parser' in group 'dexmove.parsers'"):
        get_parser("broken_parser")
    assert set(load_parser_plugins()) == {"broken_parser"}
    res = runner.invoke(app, ["parse", "anything at all", "--parser", "forward", "--json"])
    assert res.exit_code == 0, res.output
    (goal,) = json.loads(res.stdout)["goals"]
    assert goal["object"] == "book"
