"""Numbers in language commands are read whole and refused when they cannot be meant (nothing moves then)."""

from __future__ import annotations

import re
import warnings

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware.errors import ConfigError
from tasks import ClarificationError, parse_command
from tasks.parsing.numbers import NumberError, check_quantities, max_distance_m, prepare

runner = CliRunner()


def _goal(gs):
    (g,) = gs.goals
    return g.object, round(g.x, 4), round(g.y, 4), round(g.yaw_deg, 2)


# The book starts at (-0.15, -0.22), yaw 0; +x is forward.
@pytest.mark.parametrize("text, expected", [
    ("move the book 10,5 cm forward", ("book", -0.045, -0.22, 0.0)),       # decimal comma
    ("move the book 10.5 cm forward", ("book", -0.045, -0.22, 0.0)),
    ("move the book 1e-1 m forward", ("book", -0.05, -0.22, 0.0)),          # exponent
    ("move the book 10 CM forward", ("book", -0.05, -0.22, 0.0)),           # unit in any case
    ("move the book 0.1 Metres forward", ("book", -0.05, -0.22, 0.0)),
    ("move the book 100mm forward", ("book", -0.05, -0.22, 0.0)),            # attached unit
    ("move the book １０ cm forward", ("book", -0.05, -0.22, 0.0)),          # full-width digits
    ("move the book 5 forward", ("book", -0.1, -0.22, 0.0)),                 # no unit: cm, no longer dropped
    ("rotate the book by 45°", ("book", -0.15, -0.22, 45.0)),
    ("rotate the book by 1.5708 rad", ("book", -0.15, -0.22, 90.0)),
    ("rotate the book by -30 DEG", ("book", -0.15, -0.22, -30.0)),
    ("rotate the book to 360 degrees", ("book", -0.15, -0.22, 0.0)),        # one turn is allowed
])
def test_numbers_are_read_whole(desk_state, text, expected):
    got = _goal(parse_command(text, desk_state))
    assert got[0] == expected[0]
    assert got[1:] == pytest.approx(expected[1:], abs=1e-3)


@pytest.mark.parametrize("text", ["move the book -10 cm forward", "move the book minus 10 cm forward",
                                  "move the book - 10 cm forward"])
def test_a_negative_distance_is_the_opposite_direction_said_explicitly(desk_state, text):
    g = parse_command(text, desk_state).goals[0]
    assert (round(g.x, 4), round(g.y, 4)) == (-0.25, -0.22)  # 10 cm back, not 10 cm forward
    assert g.explanation.startswith("book 10 cm back (") and "-10 cm forward" in g.explanation
    assert "opposite direction" in g.explanation
    left = parse_command("move the book -5 cm right", desk_state).goals[0]
    assert round(left.y, 4) == -0.17 and left.explanation.startswith("book 5 cm left (")


@pytest.mark.parametrize("text, quoted", [
    ("move the book 1000 km forward", "'1000 km'"),
    ("move the book nan cm forward", "'nan'"),
    ("move the book NaN cm forward", "'nan'"),
    ("move the book inf cm forward", "'inf'"),
    ("move the book -infinity cm forward", "'-infinity'"),
    ("move the book 1e308 cm forward", "'1e308 cm'"),
    ("move the book 1e999 cm forward", "'1e999'"),
    ("move the book 2 m forward", "'2 m'"),                                  # longer than the table's diagonal
    ("move the book 1e308 forward", "'1e308 (cm)'"),                         # no unit, still checked
    ("move the book nan forward", "'nan'"),
    ("rotate the book by 1e20 degrees", "'1e20 degrees'"),
    ("rotate the book by -1e20 degrees", "'-1e20 degrees'"),
    ("rotate the book by 400 degrees", "'400 degrees'"),
    ("rotate the book to 720 degrees", "'720 degrees'"),
    ("rotate the book by 7 rad", "'7 rad'"),
    ("move the book " + "9" * 5000 + " cm forward", "(5000 characters)"),
    ("move the book to region " + "1" * 5000, "(5000 characters)"),
    ("move the book 1,500 mm forward", "'1,500' is ambiguous"),
    ("move the book 10.5.3 cm forward", "'10.5.3' is not a number"),
    ("move the book 5 ft forward", "'5 ft'"),
    ("move the book 10 µm forward", "'10 um'"),
    ("move the book 2x forward", "'2x'"),
    ("move the book a hundred cm forward", "'hundred cm'"),
    ("rotate the book by a few degrees", "'few degrees'"),
    ("move the book ½ cm forward", "FRACTION SLASH"),
    ("move the book 1/2 cm forward", "'1/2' looks like a fraction"),
    ("move the book 10-20 cm forward", "'10-20' is a range"),
    ("move the book ١٠ cm forward", "ARABIC-INDIC DIGIT ONE"),
])
def test_numbers_that_cannot_be_meant_are_refused_quoting_them(desk_state, text, quoted):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy overflow warning on the way
        with pytest.raises(NumberError) as info:
            parse_command(text, desk_state)
    assert isinstance(info.value, ConfigError)
    assert quoted in str(info.value)


def test_a_number_the_target_did_not_take_is_not_dropped(desk_state):
    with pytest.raises(ClarificationError, match=re.escape("what does '25' mean in 'the book 25'?")):
        parse_command("move the book 25 to region 1", desk_state)


def test_prepare_and_check_directly():
    assert prepare("10,5 cm, then 0.35, 0.15") == "10.5 cm, then 0.35, 0.15"
    assert prepare("minus 3 cm") == "-3 cm"
    assert prepare("45°") == "45 degrees "
    limit = max_distance_m((1.0, 0.8))
    assert limit == pytest.approx(1.2806, abs=1e-4)
    check_quantities("move the 3d printer 10 cm forward", limit, frozenset({"3d", "printer"}))  # a name, not a unit
    with pytest.raises(NumberError, match="'3d'"):
        check_quantities("move the 3d printer 10 cm forward", limit)
    with pytest.raises(NumberError, match="at most 1.28 m"):
        check_quantities("1.3 m", limit)


@pytest.mark.parametrize("text, code, fragment", [
    ("move the book nan cm forward", 2, "'nan' is not a finite number"),
    ("rotate the book by 1e20 degrees", 2, "'1e20 degrees'"),
    ("move the book 1000 km forward", 2, "'1000 km'"),
    ("move the book " + "7" * 5000 + " cm forward", 2, "5000 characters"),
    ("move the book 10,5 cm forward", 0, "+10.5 cm forward"),
])
def test_dexmove_parse_exits_2_quoting_the_number(text, code, fragment):
    res = runner.invoke(app, ["parse", text] if code else ["parse", text, "--json"])
    assert res.exit_code == code, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)  # no traceback
    if code:
        assert fragment in " ".join(res.output.split())
    else:
        assert '"x": -0.045' in res.output and "book 10.5 cm forward" in res.output


def test_dexmove_run_refuses_before_anything_moves(monkeypatch):
    """A refused number ends `dexmove run` with exit 2 before the executor starts; simulated time stays 0."""
    import hardware.sim as rig_module
    from tasks.executor import TaskExecutor

    worlds = []
    build = rig_module.build_sim_rig

    def spy(*args, **kwargs):
        world, rig = build(*args, **kwargs)
        worlds.append(world)
        return world, rig

    def no_motion(self, goals):
        raise AssertionError(f"the executor was asked to move {goals}")

    monkeypatch.setattr(rig_module, "build_sim_rig", spy)
    monkeypatch.setattr(TaskExecutor, "run", no_motion)
    res = runner.invoke(app, ["run", "move the book -1e400 cm forward"])
    assert res.exit_code == 2, res.output
    assert "not finite" in " ".join(res.output.split()) or "too large" in res.output
    assert len(worlds) == 1 and worlds[0].time == 0.0


@pytest.mark.parametrize("text, fragment", [
    ("hand the small can to the 7 cm person", "'7 cm' does not fit a handover"),
    ("move the large can -10 mm to the second region", "'-10 mm' does not fit a region"),
    ("move the book 10 cm to the left of the keyboard", "'10 cm' does not fit a place beside or between objects"),
    ("rotate the lego to 0 degrees 5 cm", "'5 cm' does not fit a turn to an absolute angle"),
    ("turn the book to face the person by 30 degrees", "'30 degrees' does not fit turning to face something"),
])
def test_a_quantity_the_target_does_not_use_is_refused(desk_state, text, fragment):
    with pytest.raises(ClarificationError, match=re.escape(fragment)):
        parse_command(text, desk_state)


@pytest.mark.parametrize("text, fragment", [
    ("move the book 10 cm forward 5 cm left", "2 distances in one move ('10', '5')"),
    ("rotate the book by 10 degrees by 20 degrees", "2 angles in one move ('10 degrees', '20 degrees')"),
    ("rotate the book by 10 degrees " * 300, "300 angles in one move ('10 degrees', '10 degrees', '10 degrees', ...)"),
])
def test_a_second_quantity_in_one_move_is_not_dropped(desk_state, text, fragment):
    with pytest.raises(ClarificationError, match=re.escape(fragment)):
        parse_command(text, desk_state)


def test_a_very_long_command_is_refused():
    from tasks.parsing.base import MAX_COMMAND_CHARS

    res = runner.invoke(app, ["parse", "move the book and " * 1000])
    assert len("move the book and " * 1000) > MAX_COMMAND_CHARS
    assert res.exit_code == 2 and "at most 10000 are read" in " ".join(res.output.split())
