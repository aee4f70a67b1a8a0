"""Ramp shapes of a stroke and their integer codes in the compiled kernels (no heavy imports, so
command-line parsers can offer them as choices)."""

#: Ramp shape name -> kernel code: "cosine" (half-cosine, continuous rate) or "linear".
SHAPES = {"cosine": 0, "linear": 1}
