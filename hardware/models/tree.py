"""The body tree of a compiled MuJoCo model."""

from __future__ import annotations

import mujoco

__all__ = ["body_descendants"]


def body_descendants(model: mujoco.MjModel, root: int) -> set[int]:
    """Body ``root`` and every body below it (ids)."""
    out = {root}
    for b in range(model.nbody):  # parents come before children in a compiled model
        if b != 0 and int(model.body_parentid[b]) in out:
            out.add(b)
    return out
