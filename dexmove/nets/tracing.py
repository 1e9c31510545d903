"""TorchScript traces of the inference paths, built on first use and cached per input shape.

At batch 1 on a CPU the networks are small enough that Python's per-operation overhead dominates;
a trace (``torch.jit.trace``) runs the same operations without it, typically 2-3x faster. A trace shares
the module's parameter tensors, so loading weights in place (``load_state_dict``) is seen by it; the
cache is also cleared whenever :meth:`TraceCache.clear` is called (the networks do so on
``load_state_dict`` and ``train()``). Traces are used only by ``predict`` (eval mode, inference mode).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Hashable

import torch
from torch import nn


class TraceCache:
    """Traced modules keyed by (shape, options)."""

    def __init__(self):
        self._traces: dict[Hashable, torch.jit.ScriptModule] = {}

    def get(self, key: Hashable, build: Callable[[], nn.Module], example: tuple[torch.Tensor, ...]):
        if key not in self._traces:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", torch.jit.TracerWarning)
                warnings.simplefilter("ignore", DeprecationWarning)  # jit.trace is deprecated but still the
                # lightest way to drop Python overhead on CPU (torch.compile needs a compiler and minutes)
                self._traces[key] = torch.jit.trace(build().eval(), example, check_trace=False)
        return self._traces[key]

    def clear(self) -> None:
        self._traces.clear()

    def __len__(self) -> int:
        return len(self._traces)


class Traceable(nn.Module):
    """Mixin: a module with a :class:`TraceCache` that is dropped when weights or mode change."""

    @property
    def traces(self) -> TraceCache:
        cache = self.__dict__.get("_trace_cache")
        if cache is None:
            cache = self.__dict__["_trace_cache"] = TraceCache()
        return cache

    def load_state_dict(self, *args, **kwargs):
        self.traces.clear()
        return super().load_state_dict(*args, **kwargs)

    def train(self, mode: bool = True):
        self.traces.clear()
        return super().train(mode)
