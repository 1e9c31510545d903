"""Benchmark of the Allegro driver against the firmware simulator (``dexmove bench allegro``).

Streams a 1 Hz, 0.3 rad sine on every joint at 30 Hz for ``seconds`` and reports the joint-state rate,
dropped sets, the driver's reaction time from the last pose frame of a set to its last torque frame, and
the tracking error; ``goals`` says, for each of :data:`GOALS`, what was measured and whether it passed.
"""

from __future__ import annotations

import math
import time
import uuid

import numpy as np

from .. import allegro
from ..control import CONTROL_HZ
from .allegro_can import AllegroCanConfig, AllegroCanHand
from .allegro_firmware_sim import AllegroFirmwareSim

STATE_RATE_HZ = 333.0
"""The hand's joint-state rate (its 3 ms control period)."""
STATE_RATE_MIN_FRACTION = 0.95
"""The measured rate passes at this fraction of :data:`STATE_RATE_HZ` or more (timer jitter over a few s)."""
REACTION_P95_MAX_MS = 3.0
"""The reaction time's 95th percentile must stay below one period of the hand (ms)."""
GOALS = {
    "state_rate": f"joint state at the hand's {STATE_RATE_HZ:.0f} Hz (>= {STATE_RATE_MIN_FRACTION:.0%} of it)",
    "no_dropped_sets": "no dropped sets",
    "reaction_p95": f"reaction (last pose frame to last torque frame) p95 < {REACTION_P95_MAX_MS:g} ms",
}
"""The benchmark's goals on a 2-core CPU, by key."""


def judge(res: dict) -> dict[str, dict]:
    """Each goal of :data:`GOALS`: its statement, the measured value and whether it passed."""
    measured = {"state_rate": (res["state_rate_hz"], res["state_rate_hz"] >= STATE_RATE_MIN_FRACTION * STATE_RATE_HZ),
                "no_dropped_sets": (res["dropped_cycles"], res["dropped_cycles"] == 0),
                "reaction_p95": (res["reaction_ms_p95"], bool(res["reaction_ms_p95"] < REACTION_P95_MAX_MS))}
    return {k: {"goal": GOALS[k], "value": v, "ok": bool(ok)} for k, (v, ok) in measured.items()}


def bench_allegro(seconds: float = 3.0) -> dict:
    channel = f"bench-{uuid.uuid4().hex[:8]}"
    centre = allegro.clip_to_limits(allegro.HOME_POSE_RAD)
    amp = np.minimum(0.3, 0.45 * (allegro.JOINT_UPPER_RAD - allegro.JOINT_LOWER_RAD))
    errors = []
    with AllegroFirmwareSim(channel) as sim, AllegroCanHand(AllegroCanConfig(interface="virtual", channel=channel)) as hand:
        c0, t0 = hand.stats.cycles, time.monotonic()
        k = 0
        while (t := time.monotonic() - t0) < seconds:
            target = allegro.clip_to_limits(centre + amp * math.sin(2 * math.pi * t))
            hand.command_positions(target)
            if t > 1.0:  # after the first second (transient)
                errors.append(hand.read_state().positions_rad - target)
            k += 1
            time.sleep(max(0.0, t0 + k / CONTROL_HZ - time.monotonic()))
        elapsed = time.monotonic() - t0
        cycles = hand.stats.cycles - c0
        lat = np.array(sim.latencies_s) * 1e3
        stats = hand.stats
    err = np.abs(np.array(errors)) if errors else np.zeros((1, 16))
    res = {
        "seconds": elapsed,
        "state_rate_hz": cycles / elapsed,
        "dropped_cycles": stats.dropped_cycles,
        "faults": list(stats.faults),
        "reaction_ms_median": float(np.median(lat)) if lat.size else float("nan"),
        "reaction_ms_p95": float(np.percentile(lat, 95)) if lat.size else float("nan"),
        "reaction_ms_max": float(lat.max()) if lat.size else float("nan"),
        "tracking_error_rad_rms": float(np.sqrt(np.mean(err ** 2))),
        "tracking_error_rad_max": float(err.max()),
    }
    res["goals"] = judge(res)
    res["pass"] = all(g["ok"] for g in res["goals"].values())
    return res
