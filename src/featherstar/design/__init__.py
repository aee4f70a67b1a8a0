"""Designs of one feather and its stroke: the named presets, the parameters with their units and
ranges, edge<->SI conversion and the design key. Used by sweep, optimize, the robot's layers,
the device twin and calibration.

Layout: ``presets`` (FeatherDesign and p*, SI), ``parameters`` (the edge names with units,
defaults and checks; ``feather_and_stroke`` and ``edge_values`` convert), ``key`` (the SHA-256
of a design and the model). Submodules are imported by name: ``presets`` needs nothing else.
"""
