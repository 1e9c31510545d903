"""Errors cross process boundaries (evaluation and benchmark workers) intact."""

from __future__ import annotations

import pickle

from hardware.errors import SceneError


def test_a_scene_error_survives_pickling_with_its_problems():
    err = SceneError("desk.yaml", ["objects[0].mass: must be > 0", "table.size: too large"])
    back = pickle.loads(pickle.dumps(err))
    assert isinstance(back, SceneError) and back.path == "desk.yaml" and back.problems == err.problems
    assert str(back) == str(err)


def test_the_other_errors_with_their_own_fields_survive_pickling_too():
    from hardware.drivers.config import HardwareConfigError
    from tasks.goals import ClarificationError
    from tasks.layout import LayoutError

    for err in (HardwareConfigError("rig.yaml", ["rig.yaml:3: arm.kp: must be finite"]),
                LayoutError("tidy.yaml", ["tidy.yaml:2: targets.piano: unknown object"])):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and back.problems == err.problems and str(back) == str(err)
    q = ClarificationError("which can?", "the can", ["large can", "small can"])
    back = pickle.loads(pickle.dumps(q))
    assert str(back) == "which can?" and back.phrase == "the can" and back.candidates == ["large can", "small can"]
