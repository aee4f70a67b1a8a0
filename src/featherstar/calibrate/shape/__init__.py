"""Feather shapes from video as calibration data: the series files (``data``) and their figures
(``figures``)."""
