"""The feather simulation's integrator names, in a module that imports nothing heavy.

The command-line parsers need the choices and the default at build time (``featherstar feather
--help`` must not import numpy, issue 14); ``featherstar.feather.simulate`` imports them from here.
"""

#: Integrator names -> kernel codes (``featherstar.feather.kernel.METHOD_*``); "auto" picks one
#: per design (``featherstar.feather.plan.design_integrator``).
INTEGRATORS = {"rk4": 0, "rosw": 1}
INTEGRATOR_CHOICES = ("auto", *INTEGRATORS)
DEFAULT_INTEGRATOR = "auto"
