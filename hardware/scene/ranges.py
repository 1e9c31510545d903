"""Physically sensible ranges of scene-file numbers, and the annotated float types that check them.

A value outside its range is a typo or a hostile file, never a scene DexMove can push in: the simulator
goes NaN (a 1e308 kg book), a contact solver divides by zero (1e-300 kg), a yaw of 1e20 degrees is a
rounding accident. Every number is checked at load and reported with its file and line.

=====================  =================  ===========================================================
field                  range              why
=====================  =================  ===========================================================
object ``mass``        1 g .. 100 kg      a paper clip .. an anvil (tests press on a 50 kg block)
object sizes           2 mm .. 2 m        box sides, cylinder radius and height, compound parts, the
                                          extents of a scaled mesh
table ``size``         0.1 m .. 5 m       a tray .. a workbench
region/patch ``size``  2 mm .. 5 m        at most a whole table
``friction``           0.01 .. 3          ice on steel (~0.02) .. rubber on rubber (~1-2) with margin
yaw (degrees)          -3600 .. 3600      ten turns either way
positions (m)          -10 .. 10          centres, poses, people, landmarks, part offsets: near the table
mesh ``scale``         1e-4 .. 1e4        unit conversions (mm -> m is 0.001)
=====================  =================  ===========================================================

Lists are bounded too (the pairwise overlap checks grow with the square of the object count): at most
:data:`MAX_OBJECTS` objects, :data:`MAX_LIST` regions, people, friction patches, compound parts,
landmarks and aliases each.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BeforeValidator, Field

__all__ = [
    "AREA_SIZE_RANGE_M",
    "FRICTION_RANGE",
    "MASS_RANGE_KG",
    "MAX_LIST",
    "MAX_OBJECTS",
    "MAX_POSITION_M",
    "MAX_YAW_DEG",
    "MESH_SCALE_RANGE",
    "OBJECT_SIZE_RANGE_M",
    "TABLE_SIZE_RANGE_M",
    "AreaSide",
    "Coordinate",
    "Finite",
    "FrictionCoefficient",
    "Length",
    "Mass",
    "MeshScale",
    "TableSide",
    "YawDeg",
    "number",
]

MASS_RANGE_KG = (0.001, 100.0)
OBJECT_SIZE_RANGE_M = (0.002, 2.0)
TABLE_SIZE_RANGE_M = (0.1, 5.0)
AREA_SIZE_RANGE_M = (0.002, 5.0)
FRICTION_RANGE = (0.01, 3.0)
MAX_YAW_DEG = 3600.0
MAX_POSITION_M = 10.0
MESH_SCALE_RANGE = (1e-4, 1e4)
MAX_OBJECTS = 100
"""Most objects in one scene (a cluttered desk holds tens; the pairwise checks of 100 take about a second)."""
MAX_LIST = 100
"""Most regions, people, patches, parts of one compound, landmarks or aliases of one object."""


def number(value: Any) -> Any:
    """Reject what lax float parsing would accept but a scene file never means: booleans and text."""
    if isinstance(value, bool | str):
        raise ValueError(f"expected a number, got {value!r}")
    return value


def _within(lo: float, hi: float, unit: str) -> AfterValidator:
    suffix = f" {unit}" if unit else ""

    def check(value: float) -> float:
        if not lo <= value <= hi:
            raise ValueError(f"must be in {lo:g} .. {hi:g}{suffix}, a physically sensible range "
                             f"(got {value:g})")
        return value

    return AfterValidator(check)


_Num = Annotated[float, BeforeValidator(number), Field(allow_inf_nan=False)]
_Pos = Annotated[float, BeforeValidator(number), Field(gt=0, allow_inf_nan=False)]

Finite = _Num
"""Any finite number."""
Mass = Annotated[_Pos, _within(*MASS_RANGE_KG, "kg")]
Length = Annotated[_Pos, _within(*OBJECT_SIZE_RANGE_M, "m")]
TableSide = Annotated[_Pos, _within(*TABLE_SIZE_RANGE_M, "m")]
AreaSide = Annotated[_Pos, _within(*AREA_SIZE_RANGE_M, "m")]
FrictionCoefficient = Annotated[_Pos, _within(*FRICTION_RANGE, "")]
MeshScale = Annotated[_Pos, _within(*MESH_SCALE_RANGE, "")]
YawDeg = Annotated[_Num, _within(-MAX_YAW_DEG, MAX_YAW_DEG, "deg")]
Coordinate = Annotated[_Num, _within(-MAX_POSITION_M, MAX_POSITION_M, "m")]
