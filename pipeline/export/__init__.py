"""Estimates exported to MCAP (issue 13): the log's own messages plus the estimate as topics.

In: a field log and the springs/payload to estimate with. Out: one MCAP (ROS 2 profile, CDR,
definitions embedded) that Foxglove, PlotJuggler, the ``mcap`` readers and rosbags read: the raw
topics as recorded and, one message per joint-state sample, body pose, contact force per foot,
joint torques and torque ratios (estimated and measured), loaded feet, and the moves.

Modules: ``raw`` (the log's topics as CDR), ``clock`` (log time of each sample), ``topics``
(estimate -> messages), ``write`` (the MCAP, atomic), ``api`` (:func:`export_mcap`), ``errors``.
"""

from pipeline.export.api import ExportResult, export_estimate, export_mcap

__all__ = ["ExportResult", "export_estimate", "export_mcap"]
