"""Object surface geometry for synthesis: re-exported from :mod:`hardware.scene.surface`, where the skill
layer can use it too (the object point cloud when a rig has no cameras)."""

from hardware.scene.surface import ObjectGeometry

__all__ = ["ObjectGeometry"]
