"""The tracking commands' choices, in a module that imports nothing heavy: ``featherstar track
--help`` lists them without importing numpy or OpenCV (issue 14); ``detect`` and ``swim`` import
them from here."""

#: Marker dictionaries by the names the CLI takes.
DICTIONARIES = ("4x4_50", "4x4_100", "5x5_50", "5x5_100", "6x6_50", "6x6_250", "apriltag_36h11")

#: Detectors of ``track swim``: aruco (position + heading), blob (dark blob against the
#: background), auto (aruco if a marker is seen in the first seconds).
DETECTORS = ("auto", "aruco", "blob")
