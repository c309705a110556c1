"""Statics of a walking robot standing on its feet (thesis ch. 2), batched over samples.

In: contact points and centre of mass in {W} (from :mod:`pipeline.robot.kinematics`), the
total weight, which feet are loaded (or how high each is lifted), the tire springs.
Out: contact forces (the ground's forces on the robot, {W}, N), sag, joint torques
tau = tau_grav - J^T F (N m) and torque ratios |tau / tau_max|.
"""
