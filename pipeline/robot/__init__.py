"""The robot model: URDF loading (Pinocchio), batched kinematics, leg inverse kinematics.

In: a URDF and a leg config (the default ATHLETE model ships in this package).
Out: an immutable :class:`~pipeline.robot.model.Robot` and free functions over it.
"""
