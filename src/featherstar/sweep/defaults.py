"""The sweep's defaults that its command line shows, in a module that imports nothing heavy.

``featherstar sweep --help`` prints them without importing numpy (issue 14); the modules that use
them (``runner``, ``posterior``, ``suggest``) import them from here.
"""

#: Designs per ``simulate`` call: enough to keep both cores busy through the batched kernel,
#: few enough that a kill loses little and results reach the store often.
DEFAULT_CHUNK_SIZE = 32

#: Draws simulated by default. Each draw costs one whole grid; 32 draws give P(best) to a Monte-Carlo
#: standard error of at most sqrt(0.25 / 32) = 0.09 and the mean thrust to 0.18 of its spread, the
#: point beyond which halving the error costs four times the work (the paper grid: 12,288 simulations).
DEFAULT_DRAWS = 32
#: Seed of the draws' selection (``--posterior-seed``).
DEFAULT_SEED = 1

#: The source's experiments: six best controllers per geometry (and one poor one).
DEFAULT_CONTROLLERS = 6
