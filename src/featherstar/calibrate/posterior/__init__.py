"""The calibration posterior: the ensemble sampler around a fit (``sampler``), its settings
(``settings``) and its command-line flags (``cli``)."""
