"""Designs of one feather and its stroke: the named presets, the parameters with their units and
ranges, edge<->SI conversion and the design key. Used by sweep, optimize, the robot's layers,
the device twin and calibration."""
