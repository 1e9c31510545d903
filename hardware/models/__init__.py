"""MuJoCo models of the robot's hardware, built in code with MjSpec from the kinematic facts: used by the
simulated world (:mod:`hardware.sim`) and by model-based code that runs on the real robot too (the hand's
kinematics and collision checks in :mod:`dexmove.hand_model`). Building a model needs MuJoCo, not the
simulator."""
