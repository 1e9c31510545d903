"""Will a push tip the object over? A quasi-static test of one push direction, from the object's shape.

Pushed along ``u`` at height ``h`` while it slides, an object feels the push ``F = mu m g`` (``mu`` the
object-table friction) against the friction at its base; with its weight, the resultant meets the table
at ``P = c + mu h u`` (``c`` the centre of mass, seen from above). The object stays flat while ``P`` lies
inside what it stands on (its support polygon) and pivots on that polygon's edge once ``P`` leaves it. A
box or a can pushed at the fingertip's height never comes close; a stack of bricks whose upper bricks
overhang does, twice over: the fingertip (and the straight finger above it) meets an overhanging brick
high up, and the stack's centre of mass sits near the edge of the bottom brick.

:class:`TipModel` works in the object frame from what a robot knows of the object - its shape, uniform
density assumed (the real centre of mass is hidden); the friction is an assumed upper bound, as the
real one is unknown too. Non-compound shapes stand on their whole footprint and are met at the push
height.

A push whose line passes off the centre of mass turns the object as well as sliding it, and moves it
with less force: ``F = mu m g / sqrt(1 + (l / rho)^2)`` for a lever ``l`` (the ellipsoidal approximation
of the limit surface; ``rho`` the support area's mean distance from the centre of mass). A rotation
push at a corner of the bottom brick tips a stack that a push through its centre would.
"""

from __future__ import annotations

import numpy as np

from hardware.scene.polygon import convex_hull_2d, edge_lines, polygon_centroid
from hardware.scene.schema import CompoundObject, ObjectBase

__all__ = ["ASSUMED_FRICTION", "TOUCH_BAND_M", "TipModel"]

ASSUMED_FRICTION = 0.7
"""Object-table friction the tipping tests assume (the real one is unknown; 0.45-0.7 on the random desks)."""

TOUCH_BAND_M = 0.004
"""Parts whose outline reaches within this of the outermost one along the push meet the finger too (m): the
index finger above the fingertip is bent a few degrees, so it leans a few millimetres towards the object."""
PIVOT_GRID = 40
"""Grid cells per side over the support polygon's bounding box for :attr:`TipModel.pivot_radius_m`."""
GROUND_TOL_M = 1e-3
"""Parts whose bottom is within this of the object's lowest point stand on the table (m)."""


class TipModel:
    """The tipping test of one object (object frame, m): its support outline, centre of mass and, for a
    compound object, each part's outline and the height the finger meets it at."""

    def __init__(self, obj: ObjectBase, push_height_m: float):
        self.push_height_m = float(push_height_m)
        floor_z = float(obj.local_bounds()[0][2])
        if isinstance(obj, CompoundObject):
            corners = [p.corners() for p in obj.parts]
            volumes = np.array([float(np.prod(p.size)) for p in obj.parts])
            centres = np.array([np.asarray(p.pos, float) for p in obj.parts])
            self.com = (volumes @ centres[:, :2]) / volumes.sum()
            self.parts = [c[:, :2] for c in corners]
            bottoms = np.array([c[:, 2].min() for c in corners])
            self.heights = np.maximum(self.push_height_m, (bottoms + np.array([c[:, 2].max() for c in corners])) / 2
                                      - floor_z)
            """Height (m above the table) at which the finger meets each part: its mid-height (the push
            height for the bottom part)."""
            self.support = convex_hull_2d(np.concatenate([c for c, b in zip(self.parts, bottoms, strict=True)
                                                          if b - floor_z <= GROUND_TOL_M]))
        else:
            outline = np.asarray(obj.local_footprint(), float)
            self.com = polygon_centroid(outline)
            self.parts = [outline]
            self.heights = np.array([self.push_height_m])
            self.support = convex_hull_2d(outline)
        self._normals, self._offsets = edge_lines(self.support)
        self._pivot_radius_m: float | None = None

    def contact_height(self, u_local: np.ndarray) -> float:
        """Height (m) at which a finger pushing along ``u_local`` (2,) meets the object: the highest of the
        parts that reach, against the push, within :data:`TOUCH_BAND_M` of the outermost one."""
        reach = np.array([float(np.max(-(p - self.com) @ u_local)) for p in self.parts])
        return float(np.max(self.heights[reach >= reach.max() - TOUCH_BAND_M]))

    @property
    def pivot_radius_m(self) -> float:
        """Mean distance (m) of the support area from the centre of mass: the lever of the base friction when
        the object turns about it (uniform pressure), computed once on a grid."""
        if self._pivot_radius_m is None:
            lo, hi = self.support.min(axis=0), self.support.max(axis=0)
            cells = (np.arange(PIVOT_GRID) + 0.5) / PIVOT_GRID  # cell centres
            g = np.stack(np.meshgrid(*(a + (b - a) * cells for a, b in zip(lo, hi, strict=True))), -1)
            pts = g.reshape(-1, 2)
            inside = pts[np.all(pts @ self._normals.T <= self._offsets + 1e-12, axis=1)]
            self._pivot_radius_m = float(np.mean(np.linalg.norm(inside - self.com, axis=1))) if len(inside) else 0.0
        return self._pivot_radius_m

    def push_fraction(self, lever_m: float) -> float:
        """The push force that moves the object, as a fraction of the force that slides it without turning
        (``friction * m g``), for a push whose line passes ``lever_m`` (m) from the centre of mass: the
        ellipsoidal approximation of the limit surface, ``1 / sqrt(1 + (lever / rho)^2)`` (rho:
        :attr:`pivot_radius_m`). A push far off the centre turns the object with less force."""
        rho = self.pivot_radius_m
        return 1.0 if rho <= 0.0 else 1.0 / float(np.hypot(1.0, lever_m / rho))

    def margin_m(self, u_local: np.ndarray, friction: float, lever_m: float = 0.0) -> float:
        """How far (m) a push along ``u_local`` (2,) is from tipping with object-table ``friction``: the
        distance of ``P = c + f * h * u`` inside the support polygon (negative outside: it tips), where ``f``
        is ``friction`` times :meth:`push_fraction` of the push's ``lever_m`` (m; 0 for a push through the
        centre)."""
        u = np.asarray(u_local, float)
        u = u / max(float(np.linalg.norm(u)), 1e-12)
        p = self.com + friction * self.push_fraction(lever_m) * self.contact_height(u) * u
        return float(np.min(self._offsets - self._normals @ p))

    def tip_height_m(self, friction: float = ASSUMED_FRICTION) -> float:
        """The lowest height (m above the table) at which a sliding push in the worst direction tips the
        object: its centre of mass's distance to the nearest support edge over ``friction``."""
        return max(0.0, float(np.min(self._offsets - self._normals @ self.com))) / friction
