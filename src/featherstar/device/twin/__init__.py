"""A pure-Python twin of the featherstar board: the firmware's state machine behind ``sim://``.

It decodes the same frames, answers with the same replies and error codes, runs the same
stroke, detach, cool-down and watchdog logic on a simulated clock, and (``rig=1``) streams
load-cell samples at 80 per second: by default the thrust of the feather simulator for the
running stroke plus noise, converted to HX711 counts. Like the simavr harness it can write a
pin log (``E cycle pin level`` / ``H cycle n value`` / ``U cycle byte`` lines, 16 MHz cycles) so
the same tests run against both.

One module per job: ``board`` (the state machine and its clock-driven work), ``commands`` (one
handler per request), ``wire`` (framing, replies, the repeat cache), ``clock`` (the periodic
jobs), ``settings`` (stroke and servo in the board's integer units), ``loadcell`` (HX711 and
tare), ``thrust`` (the feather simulator's thrust), ``pinlog``, ``eeprom`` and ``options`` (the URL's).

URL: ``sim://[?rig=0|1][&seed=0][&speed=1][&log=PATH][&hx711=model|pattern][&width_mm=40]
[&length_mm=120][&noise_n=0.002][&counts_per_newton=...][&eeprom=FILE|off]``, each option checked
when the port opens (``options``). The detached set survives a reopen, like the board's EEPROM;
by default only within this process (a fresh board per run), ``eeprom=FILE`` keeps it in a JSON
file across processes, ``off`` keeps none (``eeprom``). ``speed`` (0-100) runs the board clock
faster than the wall clock (then heartbeats must come more often than the watchdog time /
speed). The rig's feather is simulated when SET_STROKE arrives, off the board's clock, so no
stroke waits for it.
"""

from featherstar.device.twin.board import TwinBoard
from featherstar.device.twin.thrust import FeatherThrust

__all__ = ["FeatherThrust", "TwinBoard"]
