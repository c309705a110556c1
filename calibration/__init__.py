"""Spring-constant calibration (thesis 2.5, 7.5.2): fits tire stiffness from calibration runs.

Filled in by the calibration issue; the package exists so the layout is importable.
"""
