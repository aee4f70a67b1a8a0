"""The load cell's HX711 converter, as the host sees it: counts per newton.

The default is an example for a 1 kg bar load cell (1.0 mV/V, 5 V excitation) on an HX711 at
gain 128 (full scale +-20 mV = +-2^23 counts): 2^23 / 20 mV x 5 mV/kg / 9.80665 N/kg, about
2.14e5 counts/N. Calibrate a real cell with known weights and pass the measured value. The twin
(featherstar.device.twin) and the rig (featherstar.rig) both use it.
"""

from featherstar.constants import GRAVITY

#: Example HX711 counts per newton (see the module docstring).
DEFAULT_COUNTS_PER_NEWTON = (2 ** 23) / 20e-3 * 5e-3 / GRAVITY
