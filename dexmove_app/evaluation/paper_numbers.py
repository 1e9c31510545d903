"""The paper's reported numbers, copied from its text, for the suite report to print beside ours.

Source: *DexMove: Tactile-Guided Non-Prehensile Manipulation with Dexterous Hands* (anonymous authors,
manuscript under double-blind review: :data:`CITATION`), Sec. 5.1-5.4, Tables 1-4 and the markerless
paragraph of Sec. 5.3. All figures are real-robot results, 30 trials per cell. Success rates in percent,
times in seconds, Err-MSE as printed (the paper does not state its unit; it adds noise to the field
normalised to [-1, 1]). The uneven-surface results of Sec. 5.3 appear only in its Fig. 6, not in the
text, so there are none here.

Our methods map to the paper's rows by :data:`PAPER_ROWS`: ``single_contact_push`` stands in for the
single-contact gripper baselines DyWA and CORN (their code needs IsaacGym and a GPU), so it is compared
with both.
"""

from __future__ import annotations

__all__ = ["CITATION", "MARKERLESS", "PAPER_ROWS", "TABLE1", "TABLE2", "TABLE3", "TABLE4", "UNEVEN_NOTE"]

CITATION = ("DexMove: Tactile-Guided Non-Prehensile Manipulation with Dexterous Hands (anonymous authors, "
            "manuscript under double-blind review), Sec. 5, Tables 1-4; real-robot results, 30 trials per cell")
"""How reports cite the paper: by its title and sections, which every reader can look up (not a file path)."""

PAPER_ROWS: dict[str, tuple[str, ...]] = {
    "dexmove": ("DexMove",),
    "open_loop": ("Open-loop",),
    "single_contact_push": ("DyWA", "CORN"),
    "wrist_only": ("Wrist-Only",),
    "no_cross_finger": ("w/o Cross-Finger",),
    "no_shear": ("w/o Shear-Force",),
    "heuristic_force": ("w Heuristic Force",),
}
"""Our method -> the paper's row(s) it is compared with."""

# Table 1: success (%) by yaw change bin (deg) x friction.
TABLE1: dict[str, dict[tuple[str, str], float]] = {
    "Open-loop": {("A", "0-30"): 36.7, ("B", "0-30"): 10.0, ("A", "30-60"): 23.3, ("B", "30-60"): 0.0,
                  ("A", "60-90"): 3.3, ("B", "60-90"): 0.0},
    "DyWA": {("A", "0-30"): 50.0, ("B", "0-30"): 36.7, ("A", "30-60"): 46.7, ("B", "30-60"): 30.0,
             ("A", "60-90"): 50.0, ("B", "60-90"): 33.3},
    "CORN": {("A", "0-30"): 43.3, ("B", "0-30"): 36.7, ("A", "30-60"): 46.7, ("B", "30-60"): 40.0,
             ("A", "60-90"): 43.3, ("B", "60-90"): 43.3},
    "DexMove": {("A", "0-30"): 86.7, ("B", "0-30"): 86.7, ("A", "30-60"): 80.0, ("B", "30-60"): 83.3,
                ("A", "60-90"): 70.0, ("B", "60-90"): 60.0},
}

# Table 2: mean execution time (s) by pushing distance bin (cm).
TABLE2: dict[str, dict[str, float]] = {
    "DyWA": {"0-15": 36.1, "15-30": 52.2, "30-45": 60.6},
    "CORN": {"0-15": 41.4, "15-30": 54.5, "30-45": 62.1},
    "DexMove": {"0-15": 8.3, "15-30": 10.9, "30-45": 12.4},
}

# Table 3: success (%) per object for the ablations. (The teleoperated "Wrist-Only*" row has no
# simulated counterpart and is left out.)
TABLE3: dict[str, dict[str, float]] = {
    "Wrist-Only": {"lego": 13.3, "mouse": 0.0, "book": 33.3, "keyboard": 20.0, "large can": 0.0, "small can": 0.0},
    "w/o Cross-Finger": {"lego": 13.3, "mouse": 3.3, "book": 63.3, "keyboard": 50.0, "large can": 0.0,
                         "small can": 3.3},
    "w/o Shear-Force": {"lego": 70.0, "mouse": 66.7, "book": 33.3, "keyboard": 13.3, "large can": 0.0,
                        "small can": 0.0},
    "w Heuristic Force": {"lego": 36.7, "mouse": 43.3, "book": 66.7, "keyboard": 0.0, "large can": 0.0,
                          "small can": 0.0},
    "DexMove": {"lego": 66.7, "mouse": 86.7, "book": 90.0, "keyboard": 90.0, "large can": 63.3, "small can": 70.0},
}

# Table 4: tactile noise sigma -> (Err-MSE, SR %) for the book and the large can (DexMove).
TABLE4: dict[str, dict[float, tuple[float, float]]] = {
    "book": {0.0: (0.0112, 90.0), 0.05: (0.0108, 86.7), 0.1: (0.0415, 80.0), 0.2: (0.1721, 53.3), 0.4: (0.3219, 13.3)},
    "large can": {0.0: (0.0351, 63.3), 0.05: (0.0615, 56.7), 0.1: (0.1239, 43.3), 0.2: (0.3005, 20.0),
                  0.4: (0.5312, 3.3)},
}

# Sec. 5.3, markerless pose estimation (FoundationPose, one camera): success (%) per object, in Table 3's
# object order.
MARKERLESS: dict[str, float] = {"lego": 16.7, "mouse": 13.3, "book": 93.3, "keyboard": 96.7, "large can": 60.0,
                                "small can": 76.6}

UNEVEN_NOTE = ("the paper reports its uneven-surface results (book, large can, LEGO; with and without "
               "TaFo-Net fine-tuning) only in Fig. 6, without numbers in the text")
