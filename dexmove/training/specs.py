"""What each network reads from the episode stores, and the dataset fingerprint kept in checkpoints."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hardware.errors import ConfigError

from ..data.store import EpisodeStore
from ..data.windows import WindowSpec
from ..nets.configs import NetConfig
from ..nets.features import POLICY_ARRAYS, POLICY_PLAN_ARRAYS, TAFO_ARRAYS

POLICY_LABELS = (("a_hand_plan", "a_hand_label"), ("wrist_pos_plan", "wrist_pos_label"),
                 ("wrist_rot6d_plan", "wrist_rot6d_label"), ("p_hand", "p_hand_label"), ("force", "force_label"))
"""DAgger: in ``relabel`` episodes DexMove-Policy's future commands, hand anchors and force input G are
the expert's plan for the visited state (``dexmove.data.windows``)."""


def window_spec(network: str, cfg: NetConfig) -> WindowSpec:
    """The windows (or episodes) network ``network`` trains on."""
    if network == "contact":
        return WindowSpec(0, 0, (), ("point_cloud", "obj_init", "target", "contact_hand"), kinds=("synthesis",))
    if network == "policy":
        if getattr(cfg, "future_source", "measured") == "plan":
            return WindowSpec(cfg.t_p, cfg.t_f, POLICY_ARRAYS + POLICY_PLAN_ARRAYS, ("target",),
                              kinds=("synthesis", "rollout", "relabel"), labels=POLICY_LABELS)
        return WindowSpec(cfg.t_p, cfg.t_f, POLICY_ARRAYS, ("target",), kinds=("synthesis", "sim_demo"))
    if network == "tafonet":
        return WindowSpec(cfg.t_p, cfg.t_f, TAFO_ARRAYS, ("target",))
    raise ConfigError(f"unknown network {network!r}")


def dataset_fingerprint(paths: list[str | Path]) -> dict[str, Any]:
    """Identifies the training data: per store its path, producer config hash, episode and frame counts
    and episode kinds."""
    out = []
    for p in paths:
        s = EpisodeStore.open(p)
        kinds: dict[str, int] = {}
        for m in s.metas:
            kinds[m.get("kind", "?")] = kinds.get(m.get("kind", "?"), 0) + 1
        out.append({"path": str(Path(p).resolve()), "config_hash": s.attrs.get("config_hash"),
                    "schema_version": s.attrs.get("schema_version"), "episodes": s.num_episodes,
                    "frames": s.num_frames, "kinds": kinds})
    return {"stores": out}
