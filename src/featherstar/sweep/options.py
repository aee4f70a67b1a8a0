"""How every design of a sweep is simulated: the options shared by the whole grid."""

from __future__ import annotations

import dataclasses
from typing import Any

from featherstar.design.parameters import PARAMETERS, feather_and_stroke
from featherstar.design.quantities import RANGES
from featherstar.errors import require_int_at_least
from featherstar.feather import FeatherParams, SimulationOptions
from featherstar.hydro import FlatPlateDrag, Medium, WATER
from featherstar.hydro.drag import DragModel
from featherstar.stroke import SHAPES, ServoModel, Stroke

#: Name of the default drag model (always defined).
DEFAULT_DRAG = "flat_plate"


@dataclasses.dataclass(frozen=True)
class SweepOptions:
    """Options shared by every design of a sweep.

    Attributes:
        cycles: stroke periods per design (10 in the source).
        medium: the fluid (water by default).
        drag: name of the drag model used when the grid does not sweep ``drag``.
        drags: drag models by name; always holds ``"flat_plate"`` (FlatPlateDrag).
        servo: the servo model between command and root, or None for an exact root.
        elements: chain elements when the grid does not sweep ``elements`` (10 in the source).
        added_mass: strip-theory added mass on (default) or off.
        shape: stroke ramp shape, "cosine" (default) or "linear".
        samples_per_cycle: output samples per period (also sets the time step's grid).
        model: a model file (``featherstar.model.Model``) applied to every design, or None; its
            values enter each design's key, so a calibrated sweep never reuses an uncalibrated row.
        inflow: stream speed against the thrust [m/s] (``SimulationOptions.inflow``): rank designs
            by their thrust at the robot's cruising speed instead of at rest (0, default).
    """

    cycles: int = 10
    medium: Medium = WATER
    drag: str = DEFAULT_DRAG
    drags: tuple[tuple[str, DragModel], ...] = ((DEFAULT_DRAG, FlatPlateDrag()),)
    servo: ServoModel | None = None
    elements: int = 10
    added_mass: bool = True
    shape: str = "cosine"
    samples_per_cycle: int = 100
    model: Any = None
    inflow: float = 0.0

    def __post_init__(self) -> None:
        RANGES["inflow_m_s"].check(self.inflow, "options.inflow_m_s")
        require_int_at_least("options.cycles", self.cycles, 1)
        require_int_at_least("options.elements", self.elements, 2)
        require_int_at_least("options.samples_per_cycle", self.samples_per_cycle, 4)
        if self.shape not in SHAPES:
            raise ValueError(f"options.shape must be one of {sorted(SHAPES)}, got {self.shape!r}")
        if DEFAULT_DRAG not in self.drag_models:
            object.__setattr__(self, "drags", ((DEFAULT_DRAG, FlatPlateDrag()),) + tuple(self.drags))
        self.drag_model(self.drag)

    @property
    def drag_models(self) -> dict[str, DragModel]:
        return dict(self.drags)

    def drag_model(self, name: str) -> DragModel:
        """The drag model called ``name``; ValueError naming it when undefined."""
        models = self.drag_models
        if name not in models:
            raise ValueError(f"drag model {name!r} is not defined; defined: {', '.join(models)}")
        return models[name]

    def simulation_options(self, drag: str | None = None) -> SimulationOptions:
        """The SimulationOptions of designs using drag model ``drag`` (default: ``self.drag``)."""
        return SimulationOptions(medium=self.medium, drag=self.drag_model(drag or self.drag), cycles=self.cycles,
                                 servo=self.servo, added_mass=self.added_mass,
                                 samples_per_cycle=self.samples_per_cycle, inflow=self.inflow)

    def defaults(self) -> dict[str, Any]:
        """Values (edge units) of every parameter the grid does not vary."""
        values = {name: p.default for name, p in PARAMETERS.items()}
        values["elements"] = self.elements
        values["drag"] = self.drag
        if self.model is not None:  # the model file's modulus and thickness show in the coordinates
            values.update({k: self.model.value(k) for k in ("modulus_gpa", "thickness_mm") if k in self.model.feather})
        return values


def design_objects(values: dict[str, Any], options: SweepOptions) -> tuple[FeatherParams, Stroke, SimulationOptions]:
    """(feather, stroke, simulation options) of one design given by edge-unit ``values``.

    ``values`` needs every key of PARAMETERS (use ``options.defaults() | swept``); the edge -> SI
    conversion is the design layer's (``featherstar.design.parameters.feather_and_stroke``).
    """
    feather, stroke = feather_and_stroke(values, options.shape)
    sim = options.simulation_options(values["drag"])
    if options.model is not None:
        return options.model.apply_feather(feather), stroke, options.model.apply_options(sim)
    return feather, stroke, sim


def with_cli_overrides(options: SweepOptions, cycles: int | None = None, elements: int | None = None,
                       servo: bool = False, inflow: float | None = None) -> SweepOptions:
    """``options`` with the command line's --cycles, --elements, --servo and --inflow-m-s applied
    (None/False: keep the file's or the default value)."""
    overrides: dict[str, Any] = {}
    if inflow is not None:
        overrides["inflow"] = inflow
    if cycles is not None:
        overrides["cycles"] = cycles
    if elements is not None:
        overrides["elements"] = elements
    if servo:
        overrides["servo"] = ServoModel()
    return dataclasses.replace(options, **overrides) if overrides else options
