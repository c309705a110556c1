"""Live watching of a log while a recorder writes it (``swaylab watch``).

In: a growing MCAP file, a ROS 2 bag directory whose MCAP storage file grows, or a directory
where a recorder starts new files. Out: per batch of new joint-state samples, their torque
ratios from the estimator (:mod:`pipeline.live.incremental`), warn / fail alarms with
hysteresis (:mod:`pipeline.live.alarms`), status and JSON lines (:mod:`pipeline.live.lines`)
and, at the end, the usual estimate outputs of everything read (:mod:`pipeline.live.final`).
Modules: ``follow`` (complete MCAP records as they appear), ``samples`` (decoded joint
states and IMU on the joint-state clock), ``incremental``, ``alarms``, ``lines``, ``final``
and ``session`` (the loop that ties them).
"""
