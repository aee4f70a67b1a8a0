"""The sweep's defaults that its command line shows, in a module that imports nothing heavy.

``featherstar sweep --help`` prints them without importing numpy (issue 14); the modules that use
them (``runner``, ``posterior``, ``suggest``) import them from here.
"""

#: Designs per ``simulate`` call at most: enough for the lock-step lanes
#: (``featherstar.feather.simulate.LANES``), which run a family's designs 8 to 32 abreast and so
#: need many of them per batch, and few enough to hold in memory (a chunk's samples, 10 cycles
#: of the paper grid: about 50 KiB a design). The paper grid runs as one chunk: in chunks of 256
#: and 128 the in-process sweep took 3.08-3.29 s, in one of 384 2.62-2.67 s (its kernel alone
#: 1.54 s). What bounds a chunk's time, and so what a kill loses, is DEFAULT_CHUNK_WORK.
DEFAULT_CHUNK_SIZE = 1024
#: A chunk's estimated work at most [ten-element steps, ``featherstar.work``]: a chunk closes
#: before a design would take it past this (it holds one design at least). The paper grid is
#: 2.1e6 of them, 1.5 s of the kernel on 2 cores, so a kill loses about 3 s of work at most.
DEFAULT_CHUNK_WORK = 4_000_000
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
