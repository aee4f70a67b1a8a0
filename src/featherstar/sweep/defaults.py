"""The sweep's defaults that its command line shows, in a module that imports nothing heavy.

``featherstar sweep --help`` prints them without importing numpy (issue 14); the modules that use
them (``runner``, ``posterior``, ``suggest``) import them from here.
"""

#: Designs per ``simulate`` call at most: enough for the lock-step lanes
#: (``featherstar.feather.simulate.LANES``), which run a family's designs 8 to 32 abreast and so
#: need many of them per batch, and few enough to hold in memory (a chunk's samples, 10 cycles
#: of the paper grid: about 50 KiB a design). The paper grid runs as one chunk: in chunks of 256
#: and 128 the in-process sweep took 3.08-3.29 s, in one of 384 2.62-2.67 s (its kernel alone
#: 1.54 s). What bounds a chunk's time, and so what a kill loses, is CHUNK_COST_PER_THREAD.
DEFAULT_CHUNK_SIZE = 1024
#: A chunk's kernel work per thread that the runner aims at [``DesignPlan.sweep_cost``: RK4 steps x
#: elements, a ROS34PW2 step 1.5]: a window's designs are cut into as few chunks of equal work as
#: keep each near this times the kernel's threads. About 3 s of the kernel on this machine (the
#: paper grid is 2.6e7, 1.5 s on 2 threads), so a kill loses about that much.
CHUNK_COST_PER_THREAD = 25_000_000
#: ... but a chunk holds this many designs per thread at least (while the window has them, and
#: never more than the chunk size): fewer leave the lanes (two designs a lane, 8 lanes a thread)
#: and the threads short of work.
MIN_CHUNK_DESIGNS_PER_THREAD = 16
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
