"""The skill's object cloud follows the rig's perception: the cameras' fused cloud, or the scene model."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.sim import SimRigSettings, build_sim_rig


@pytest.mark.render
def test_the_skill_cloud_follows_the_rig_perception():
    from skills.observation import Observer
    from skills.perception_source import object_cloud

    clouds = {}
    for perception in ("camera", "model"):
        world, rig = build_sim_rig(SimRigSettings(perception=perception))
        with rig:
            world.advance(0.1)
            obs = Observer(rig, "book").read()
            clouds[perception] = object_cloud(rig, "book", obs, seed=1, num_points=256)
    cam, model = clouds["camera"], clouds["model"]
    assert cam.shape == model.shape == (256, 3)
    assert not np.allclose(cam, model)  # two sources ...
    assert np.allclose(cam.mean(axis=0)[:2], model.mean(axis=0)[:2], atol=0.02)  # ... of one book
    # the book's top (3 cm) in both, the cameras' within their depth noise
    assert abs(model[:, 2].max() - 0.03) < 1e-3 and abs(np.percentile(cam[:, 2], 90) - 0.03) < 0.008
