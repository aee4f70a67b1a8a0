"""The body's drag from tracked swims: the trajectories (``data``), the scales fitted
(``parameters``), the fit (``fit``), its figures and the command (``cli``)."""
