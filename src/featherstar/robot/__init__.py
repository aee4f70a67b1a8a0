"""The robot body: layout of feather slots, configuration, wrench, rigid-body models, linearisation.

Frames and names are in :mod:`featherstar.robot.body`; the source's eq. 5-7 choices in
``docs/robot.md``.
"""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.robot.body import BodyParams
    from featherstar.robot.configuration import Configuration
    from featherstar.robot.description import (load_robot, paper_robot, presets, regular_robot, robot_from_dict,
                                               single_ring)
    from featherstar.robot.dynamics import MODELS, STATE_NAMES, dynamics, hover_thrust
    from featherstar.robot.layout import Layer, Robot, Slot
    from featherstar.robot.linearise import LinearModel, finite_difference_linearisation, hover_linearisation
    from featherstar.robot.wrench import Wrench, eq5_wrench, input_matrix, wrench, wrench_matrix

lazy_package(__name__, {
    "featherstar.robot.body": ("BodyParams",),
    "featherstar.robot.configuration": ("Configuration",),
    "featherstar.robot.description": ("load_robot", "paper_robot", "presets", "regular_robot", "robot_from_dict",
                                      "single_ring"),
    "featherstar.robot.dynamics": ("MODELS", "STATE_NAMES", "dynamics", "hover_thrust"),
    "featherstar.robot.layout": ("Layer", "Robot", "Slot"),
    "featherstar.robot.linearise": ("LinearModel", "finite_difference_linearisation", "hover_linearisation"),
    "featherstar.robot.wrench": ("Wrench", "eq5_wrench", "input_matrix", "wrench", "wrench_matrix"),
})

__all__ = ["BodyParams", "Configuration", "load_robot", "paper_robot", "presets", "regular_robot",
           "robot_from_dict", "single_ring", "MODELS", "STATE_NAMES", "dynamics", "hover_thrust", "Layer",
           "Robot", "Slot", "LinearModel", "finite_difference_linearisation", "hover_linearisation", "Wrench",
           "eq5_wrench", "input_matrix", "wrench", "wrench_matrix"]
