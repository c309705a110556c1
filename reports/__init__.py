"""Reports: measured vs predicted torque ratios as HTML and PDF.

Comparisons of the estimated and predicted costs, figures, and the HTML/PDF rendering;
the report reads only a results directory, never a log.
"""
