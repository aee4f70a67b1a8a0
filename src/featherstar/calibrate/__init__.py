"""Calibration: fit the model's physical parameters to measurements, and set simulation beside
experiment.

Layout: ``data`` (measurements: rig netCDF with raw samples, CSV of mean thrust per design;
checked on load), ``parameters`` (what can be fitted, bounds, scan values), ``predict`` (the
model's prediction of every measurement for many parameter sets in one simulate batch), ``fit``
(coarse scan, least squares, covariance, identifiability), ``result`` (the fit's JSON and model
file), ``compare`` (simulation beside measurement: ratios, rank agreement), ``findings`` (the
source's published orderings and the search for where they hold), ``figures``, ``cli``.
"""
