"""Reports: ``results.json`` in, the HTML and PDF report, tables and figures out.

This package reads one results document and renders it; it imports no stage (the main job
that builds the document is :mod:`pipeline.job`). Modules, one concept each:

* :mod:`reports.schema` -- the document's schema, validation, reading;
* :mod:`reports.compare` -- comparison tables (measured vs estimated vs predicted, sway's cut,
  thresholds, agreement); :mod:`reports.figures` -- matplotlib figures with their data;
* :mod:`reports.html` -- Jinja2 rendering (templates in ``reports/templates``, package data);
  :mod:`reports.pdf` -- WeasyPrint, deterministic; :mod:`reports.write` -- the files;
* :mod:`reports.errors` -- the package's typed errors.
"""
