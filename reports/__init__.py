"""Reports: the main job (``swaylab run``) and its HTML and PDF report.

In: the stages' outputs (Telemetry metadata, Calibration, Estimate, the walk predictions).
Out: ``results.json`` and, from it alone, the report directory. Modules, one concept each:

* :mod:`reports.run` -- the orchestration above the stages (ingest -> calibrate -> estimate ->
  predict), failures recorded per stage; :mod:`reports.footfalls` -- a walk's estimate as the
  planner's footfalls (commanded, pre-sag body pose); :mod:`reports.samples` -- where the
  shipped sample logs are;
* :mod:`reports.build` -- the results document from the stage outputs;
  :mod:`reports.schema` -- its schema, validation, reading;
* :mod:`reports.compare` -- comparison tables (measured vs estimated vs predicted, sway's cut,
  thresholds, agreement); :mod:`reports.figures` -- matplotlib figures with their data;
* :mod:`reports.html` -- Jinja2 rendering (templates in ``reports/templates``, package data);
  :mod:`reports.pdf` -- WeasyPrint, deterministic; :mod:`reports.write` -- the files;
* :mod:`reports.errors` -- the package's typed errors.
"""
