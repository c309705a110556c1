"""The main job (``swaylab run``): orchestration above the stages.

In: the logs of a calibration run and walks (or a springs file), a rig, a payload and a
robot. Out: the results document (:mod:`reports.schema`), which :mod:`reports` renders.
Modules, one concept each:

* :mod:`pipeline.job.run` -- ingest -> calibrate -> estimate -> predict, failures recorded
  per stage;
* :mod:`pipeline.job.footfalls` -- a walk's estimate as the planner's footfalls (commanded,
  pre-sag body pose);
* :mod:`pipeline.job.results` -- the results document from the stage outputs;
* :mod:`pipeline.job.samples` -- where the shipped sample logs are;
* :mod:`pipeline.job.errors` -- the job's typed errors.
"""
