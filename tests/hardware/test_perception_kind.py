"""Where the skill's object cloud comes from: camera perception by default, the scene model only on request."""

from __future__ import annotations

import pytest

from hardware.errors import ConfigError
from hardware.rig import Rig
from hardware.sim import SimRigSettings, build_sim_rig


def test_sim_rig_perception_and_cameras():
    _, rig = build_sim_rig(SimRigSettings())
    assert rig.perception == "camera" and set(rig.cameras) == {"elbow", "left", "right"}
    _, fast = build_sim_rig(SimRigSettings(perception="model"))
    assert fast.perception == "model" and fast.cameras == {}
    _, filmed = build_sim_rig(SimRigSettings(perception="model", cameras=True))
    assert filmed.perception == "model" and len(filmed.cameras) == 3
    with pytest.raises(ConfigError, match="camera perception needs the depth cameras"):
        build_sim_rig(SimRigSettings(perception="camera", cameras=False))
    with pytest.raises(ConfigError, match=r"perception must be one of \['camera', 'model'\]"):
        build_sim_rig(SimRigSettings(perception="lidar"))  # type: ignore[arg-type]


def test_model_perception_is_refused_off_simulation():
    _, sim = build_sim_rig(SimRigSettings(perception="model"))
    with pytest.raises(ConfigError, match="only on a simulated rig with a scene; this rig is 'hardware'"):
        Rig(sim.arm, sim.hand, sim.tactile, sim.tracker, sim.clock, mode="hardware", scene=sim.scene, perception="model")
    with pytest.raises(ConfigError, match="without a scene"):
        Rig(sim.arm, sim.hand, sim.tactile, sim.tracker, sim.clock, perception="model")


@pytest.mark.render
def test_realistic_cameras_are_noisy_and_seeded_ideal_ones_exact():
    import numpy as np

    def elbow(sensors: str, seed: int = 0):
        world, rig = build_sim_rig(SimRigSettings(sensors=sensors, seed=seed))  # type: ignore[arg-type]
        with rig:
            return rig.cameras["elbow"].capture_geometry()

    ideal, real, again, other = elbow("ideal"), elbow("realistic"), elbow("realistic"), elbow("realistic", seed=1)
    assert np.array_equal(real.depth_m, again.depth_m) and not np.array_equal(real.depth_m, other.depth_m)
    near = (ideal.depth_m > 0.6) & (ideal.depth_m < 0.8) & (real.depth_m > 0)  # the table's near half
    err = real.depth_m[near] - ideal.depth_m[near]
    assert 0.001 < np.std(err) < 0.004 and (real.depth_m == 0).sum() > (ideal.depth_m == 0).sum()
    with pytest.raises(ConfigError, match=r"sensors must be one of \['realistic', 'ideal'\]"):
        build_sim_rig(SimRigSettings(sensors="perfect"))  # type: ignore[arg-type]


@pytest.mark.render
def test_one_render_pass_gives_what_the_public_two_passes_give():
    import numpy as np

    from hardware.sim.render import _two_passes, depth_and_segmentation

    world, rig = build_sim_rig(SimRigSettings(sensors="ideal"))
    with rig:
        world.advance(0.2)
        for cam in rig.cameras.values():
            cam._renderer.update_scene(world.data, cam._cam_id)
            one = depth_and_segmentation(cam._renderer, world.model)
            cam._renderer.update_scene(world.data, cam._cam_id)
            two = _two_passes(cam._renderer)
            assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])
            assert (one[1][..., 0] >= 0).mean() > 0.5  # the table and objects fill most of the view
        assert len({id(c._renderer) for c in rig.cameras.values()}) == 1
