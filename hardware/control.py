"""The control rate of the whole system: the paper's 30 Hz loop (Appx. A.3.1). Policies, skills, recording,
datasets and the simulator's control period all run at it; every other module takes the constant from here."""

CONTROL_HZ = 30.0
"""Control steps per second."""
CONTROL_PERIOD_S = 1.0 / CONTROL_HZ
"""One control step (s)."""

__all__ = ["CONTROL_HZ", "CONTROL_PERIOD_S"]
