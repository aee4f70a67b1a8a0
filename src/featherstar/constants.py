"""Physical constants and material data: the one place each value is written.

Values with a reference; every other module imports them from here.
"""

#: Standard gravity [m/s^2] (CGPM 1901, exact by definition).
GRAVITY = 9.80665

#: Fresh water density at about 20 C [kg/m^3] (CRC Handbook: 998.2 at 20 C).
WATER_DENSITY = 998.2
#: Kinematic viscosity of fresh water at 20 C [m^2/s] (CRC Handbook: 1.004e-6).
WATER_KINEMATIC_VISCOSITY = 1.004e-6

#: Dry air at 20 C, 1 atm [kg/m^3] (CRC Handbook: 1.204).
AIR_DENSITY = 1.204
#: Kinematic viscosity of air at 20 C [m^2/s] (CRC Handbook: 1.516e-5).
AIR_KINEMATIC_VISCOSITY = 1.516e-5

#: Polypropylene density [kg/m^3]; SPEC part A gives "about 905" (handbook range 900-910).
POLYPROPYLENE_DENSITY = 905.0
#: Polypropylene tensile modulus [Pa]; handbooks give 1.1-1.55 GPa (SPEC part A). We take the
#: middle of that range; the source tuned E by eye and does not publish it.
POLYPROPYLENE_YOUNGS_MODULUS = 1.3e9
#: Feather sheet thickness of the source's feathers [m] (SPEC part A: 0.4 mm).
FEATHER_THICKNESS = 0.4e-3

#: The mechanism's maximum stroke amplitude [rad] (SPEC part A: 40 deg).
MAX_STROKE_AMPLITUDE_DEG = 40.0
#: Largest stream speed |U| [m/s] a feather run takes: the robot swims at mm/s to cm/s, and the
#: feather's time step is set by its stroke, not by a fast stream's drag.
MAX_INFLOW_M_S = 1.0
