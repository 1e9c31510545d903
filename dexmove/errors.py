"""Errors of the DexMove stack (all under :class:`hardware.errors.DexMoveError`)."""

from __future__ import annotations

from hardware.errors import ConfigError

__all__ = ["CheckpointsAbsent"]


class CheckpointsAbsent(ConfigError):
    """No checkpoint of a method is installed at all (not one of its directories exists): a caller that was
    asked for the default may fall back to a skill that needs none, saying so. A checkpoint that exists but
    is damaged, or a set with some missing, is a plain ConfigError and never falls back."""
