"""The sweep's defaults that its command line shows, in a module that imports nothing heavy.

``featherstar sweep --help`` prints them without importing numpy (issue 14); the modules that use
them (``runner``, ``posterior``, ``suggest``) import them from here.
"""

#: Designs per ``simulate`` call on this machine: enough for the lock-step lanes
#: (``featherstar.feather.simulate.LANES``), which run a family's designs 8 to 32 abreast and so
#: need many of them per batch (the paper grid, no figures: 8.8-9.0 s in chunks of 32, 6.8-7.2 s
#: in 128, 5.5-7.0 s in one of 384), few enough that a kill loses little: 256 paper-grid designs
#: are about 1.5 s of the kernel's work.
DEFAULT_CHUNK_SIZE = 256
#: ... and per task on a Dask cluster (``--scheduler``), where a chunk is the unit that workers
#: share: smaller, so that a grid of hundreds of designs still spreads over many workers.
DISTRIBUTED_CHUNK_SIZE = 32

#: Draws simulated by default. Each draw costs one whole grid; 32 draws give P(best) to a Monte-Carlo
#: standard error of at most sqrt(0.25 / 32) = 0.09 and the mean thrust to 0.18 of its spread, the
#: point beyond which halving the error costs four times the work (the paper grid: 12,288 simulations).
DEFAULT_DRAWS = 32
#: Seed of the draws' selection (``--posterior-seed``).
DEFAULT_SEED = 1

#: The source's experiments: six best controllers per geometry (and one poor one).
DEFAULT_CONTROLLERS = 6
