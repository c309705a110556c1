"""Reports: measured vs predicted torque ratios as HTML and PDF.

Filled in by the report issue; the package exists so the layout is importable.
"""
