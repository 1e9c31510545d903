"""Demonstration recording (paper Sec. 3.2): the interface-level recorder and the simulated expert."""

from .expert import PushPlan, push_geometry, sample_push
from .recorder import DemoRecorder
from .sim_demos import SimDemoConfig, SimDemoSummary, record_push, record_sim_demos

__all__ = ["DemoRecorder", "PushPlan", "SimDemoConfig", "SimDemoSummary", "push_geometry", "record_push",
           "record_sim_demos", "sample_push"]
