"""Shared, module-cached synthetic sensor fixtures (rendering a frame takes ~10 ms)."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.tactile import DepthLUT, SensorModel, SensorRenderer


@pytest.fixture(scope="session")
def model() -> SensorModel:
    return SensorModel()


@pytest.fixture(scope="session")
def renderer(model) -> SensorRenderer:
    return SensorRenderer(model, seed=7)


@pytest.fixture(scope="session")
def true_lut(renderer) -> DepthLUT:
    """The renderer's exact brightness-to-depth relation as a table."""
    d = np.linspace(0.0, 0.004, 400)
    return DepthLUT(renderer.true_relative_difference(d), d, source="renderer truth")


@pytest.fixture(scope="session")
def reference_frames(renderer) -> list[np.ndarray]:
    return [renderer.render().image for _ in range(8)]


def off_marker(model: SensorModel, polar: float, azimuth: float, min_px: float = 16.0) -> bool:
    """The press centre (polar, azimuth) lies at least ``min_px`` from every marker."""
    from dexmove.tactile import Press

    c = model.project(Press.at(model, polar, azimuth, 0.001).direction)
    return bool(np.linalg.norm(model.marker_px - c, axis=1).min() >= min_px)
