"""The robot's layout: layers (rings) of feather slots, each slot's position and thrust direction.

Positions are in the body frame of :mod:`featherstar.robot.body` (origin at the centre of
gravity, z the thrust axis). Slot order inside a layer is the user's numbering (the preset keeps
the source's non-sequential numbering), and is the order of the 0/1 characters of a
configuration string.

Layers and slots are numbered from 1 everywhere in the API, as in the source, the CLI and the
JSON; :meth:`Robot.layer_position`, :meth:`Robot.flat_index` and :attr:`Robot.slot_numbers` are
the one place that converts between numbers and array positions.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from featherstar.design.presets import P_STAR
from featherstar.errors import require_nonnegative, require_positive
from featherstar.robot.body import BodyParams
from featherstar.stroke import Stroke


@dataclasses.dataclass(frozen=True)
class Slot:
    """One feather holder.

    Attributes:
        angle: angle around the body axis from body x towards body y [rad].
        radius: distance from the body axis [m], >= 0.
        height: position along the body axis (z) relative to the centre of gravity [m].
        direction: (3,) unit vector of the thrust the feather gives, body frame (default +z).
    """

    angle: float
    radius: float
    height: float = 0.0
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        if not math.isfinite(float(self.angle)):
            raise ValueError(f"slot angle must be a finite number in rad, got {self.angle!r}")
        object.__setattr__(self, "angle", float(self.angle))
        object.__setattr__(self, "radius", require_nonnegative("slot radius", self.radius, "m"))
        if not math.isfinite(float(self.height)):
            raise ValueError(f"slot height must be a finite number in m, got {self.height!r}")
        object.__setattr__(self, "height", float(self.height))
        d = np.asarray(self.direction, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise ValueError(f"slot thrust direction must be 3 finite numbers, not all 0, got {self.direction!r}")
        object.__setattr__(self, "direction", tuple(float(v) for v in d / np.linalg.norm(d)))

    @property
    def position(self) -> np.ndarray:
        """(3,) feather root position in the body frame [m]."""
        return np.array([self.radius * math.cos(self.angle), self.radius * math.sin(self.angle), self.height])


@dataclasses.dataclass(frozen=True)
class Layer:
    """A ring of feathers driven by one servo.

    Attributes:
        slots: the feather holders, in the layer's numbering order.
        thrust: mean thrust T_j of one attached feather of this layer [N] (per unit layer
            thrust when the analysis only needs the shape of the wrench), >= 0.
        feather_width, feather_length: feather design [m] (> 0).
        stroke: the layer's servo stroke.
        feather_mass: mass that leaves the body when one feather is shed [kg], >= 0.
        name: label for output.
    """

    slots: tuple[Slot, ...]
    thrust: float = 1.0
    feather_width: float = P_STAR.width
    feather_length: float = P_STAR.length
    stroke: Stroke = dataclasses.field(default_factory=lambda: Stroke.from_deg(P_STAR.rise, P_STAR.fall, P_STAR.hold))
    feather_mass: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "slots", tuple(self.slots))
        if not self.slots:
            raise ValueError("a layer needs at least one slot, got 0")
        object.__setattr__(self, "thrust", require_nonnegative("layer thrust", self.thrust, "N"))
        object.__setattr__(self, "feather_width", require_positive("feather width", self.feather_width, "m"))
        object.__setattr__(self, "feather_length", require_positive("feather length", self.feather_length, "m"))
        object.__setattr__(self, "feather_mass", require_nonnegative("feather mass", self.feather_mass, "kg"))


@dataclasses.dataclass(frozen=True)
class Robot:
    """A robot: its body and its layers.

    Attributes:
        body: rigid-body parameters.
        layers: the rings, in layer numbering order (layer 1 first).
        name: label.
        reference_arm: length that makes torques comparable with forces in eq. 8 [m]; the
            preset's d. Default: the largest slot radius.
    """

    body: BodyParams
    layers: tuple[Layer, ...]
    name: str = "robot"
    reference_arm: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "layers", tuple(self.layers))
        if not self.layers:
            raise ValueError("a robot needs at least one layer, got 0")
        if self.reference_arm == 0.0:
            arm = max(s.radius for layer in self.layers for s in layer.slots)
            object.__setattr__(self, "reference_arm", arm if arm > 0 else 1.0)
        object.__setattr__(self, "reference_arm", require_positive("reference arm", self.reference_arm, "m"))

    @property
    def n_layers(self) -> int:
        """Number of layers (rings)."""
        return len(self.layers)

    @property
    def slots_per_layer(self) -> tuple[int, ...]:
        """(n_layers,) slot count of each layer."""
        return tuple(len(layer.slots) for layer in self.layers)

    @property
    def n_slots(self) -> int:
        """Total number of feather slots over all layers."""
        return sum(self.slots_per_layer)

    @property
    def slot_numbers(self) -> list[tuple[int, int]]:
        """(layer, slot) numbers, 1-based, of every flat slot index, layer-major order."""
        return [(j + 1, i + 1) for j, layer in enumerate(self.layers) for i in range(len(layer.slots))]

    @property
    def flat_slots(self) -> list[tuple[int, Layer, Slot]]:
        """(j, layer, slot) of every flat slot index, layer-major: j is the layer's position in
        ``layers`` (0-based), for indexing per-layer arrays."""
        return [(j, layer, slot) for j, layer in enumerate(self.layers) for slot in layer.slots]

    def layer_position(self, layer: int) -> int:
        """Position in ``layers`` (0-based) of layer number ``layer`` (1-based); ValueError if none."""
        if isinstance(layer, bool) or int(layer) != layer or not 1 <= layer <= self.n_layers:
            raise ValueError(f"unknown layer {layer!r}: robot {self.name!r} has no layer {layer!r} "
                             f"(layers 1-{self.n_layers})")
        return int(layer) - 1

    def flat_index(self, layer: int, slot: int) -> int:
        """Flat slot index (0-based, layer-major, the order of ``Configuration.attached``) of slot
        number ``slot`` of layer number ``layer`` (both 1-based); ValueError if none."""
        j = self.layer_position(layer)
        n = self.slots_per_layer[j]
        if isinstance(slot, bool) or int(slot) != slot or not 1 <= slot <= n:
            raise ValueError(f"unknown slot {slot!r}: robot {self.name!r} has no slot {slot!r} in layer {layer} "
                             f"(slots 1-{n})")
        return sum(self.slots_per_layer[:j]) + int(slot) - 1

    @property
    def layer_thrusts(self) -> np.ndarray:
        """(n_layers,) mean thrust per feather of each layer [N]."""
        return np.array([layer.thrust for layer in self.layers])

    def with_layer_thrusts(self, thrusts) -> "Robot":
        """A copy with the per-feather layer thrusts replaced: (n_layers,) [N]."""
        t = np.asarray(thrusts, dtype=float).ravel()
        if t.shape != (self.n_layers,):
            raise ValueError(f"need {self.n_layers} layer thrusts, got {list(np.atleast_1d(thrusts))!r}")
        layers = tuple(dataclasses.replace(layer, thrust=float(v)) for layer, v in zip(self.layers, t))
        return dataclasses.replace(self, layers=layers)
