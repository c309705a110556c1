"""Estimation: body pose, loaded feet, forces, torques and moves from telemetry (thesis ch. 7)."""
