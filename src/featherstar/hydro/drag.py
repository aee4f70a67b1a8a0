"""Drag-coefficient models of a feather element: normal C_n and longitudinal C_t.

An element of area A_e moving at velocity U relative to still fluid feels, per component c
(normal to the element, along it), F_c = -1/2 C_c rho A_e |U_c| U_c (SPEC part A). The source
fitted C_n and C_t to steady CFD over Re 10-1e4 and did not publish them, so the coefficient is
a pluggable model of the component's Reynolds number Re = |U_c| w / nu (w the feather width):

- ConstantDrag(cn, ct): fixed coefficients.
- FlatPlateDrag (the default): published flat-plate data, see its docstring.
- TableDrag: the user's own table (e.g. from their CFD), of Re or of velocity.

Each model reduces, for the compiled kernel, to ``coefficients_for(width, length, nu)``: either
the power law C = c0 + c1 / sqrt(Re) (exact for the constant and flat-plate models) or a table
of C against log10(Re) on a uniform grid (``featherstar.hydro.drag_kernel``, which also
evaluates them in compiled code).
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from featherstar.constants import WATER_KINEMATIC_VISCOSITY
from featherstar.errors import require_nonnegative, require_positive
from featherstar.hydro.drag_codes import KIND_POWER_LAW, KIND_TABLE, table_grid

# Hoerner, "Fluid-Dynamic Drag" (1965), ch. 3, fig. 22: normal-drag coefficient of rectangular
# flat plates at high Re against aspect ratio (span / chord); 1.17-1.18 for a square plate,
# rising to about 2.0 for the 2-D (infinite) plate. Tabulated against chord/span = 1/AR so that
# the 2-D limit is the point 0.
_HOERNER_INV_ASPECT = np.array([0.0, 0.05, 0.1, 0.2, 0.5, 1.0])
_HOERNER_CD = np.array([2.00, 1.50, 1.30, 1.20, 1.15, 1.17])

# Low-Reynolds-number rise of the normal-plate coefficient: C(Re) = C_inf (1 + a / sqrt(Re)) with
# a = 2.5, so that a 2-D plate (C_inf = 2.0) gives 2.50 at Re 100 and 2.41 at Re 150, the values
# of 2-D flow past a normal flat plate at those Reynolds numbers (2.4-2.5, SPEC part A; e.g.
# Saha, Phys. Fluids 19, 128110, 2007), and tends to C_inf at high Re (2.05 at Re 1e4).
_LOW_RE_FACTOR = 2.5

# Laminar skin friction of a flat plate in tangential flow, Blasius: C_f = 1.328 / sqrt(Re_L) per
# wetted side, Re_L on the plate's length along the flow (Schlichting, Boundary-Layer Theory).
_BLASIUS = 1.328


@dataclasses.dataclass(frozen=True)
class KernelDrag:
    """A drag model reduced for the kernel (one feather, one medium).

    kind KIND_POWER_LAW: C_n = cn0 + cn1 / sqrt(Re), C_t = ct0 + ct1 / sqrt(Re);
    kind KIND_TABLE: ``table`` (2, TABLE_POINTS) of [C_n, C_t] on the uniform log10(Re) grid.
    """

    kind: int
    cn0: float = 0.0
    cn1: float = 0.0
    ct0: float = 0.0
    ct1: float = 0.0
    table: np.ndarray | None = None


class DragModel:
    """Interface: ``coefficients(re_normal, re_tangential, width, length)`` and its kernel form."""

    def kernel_form(self, width: float, length: float) -> KernelDrag:  # pragma: no cover - interface
        raise NotImplementedError

    def coefficients(self, re_normal, re_tangential, width: float, length: float):
        """(C_n, C_t) at the given Reynolds numbers (arrays or scalars), as the kernel sees them."""
        k = self.kernel_form(width, length)
        re_n = np.maximum(np.asarray(re_normal, float), 1e-300)
        re_t = np.maximum(np.asarray(re_tangential, float), 1e-300)
        if k.kind == KIND_POWER_LAW:
            return k.cn0 + k.cn1 / np.sqrt(re_n), k.ct0 + k.ct1 / np.sqrt(re_t)
        if k.table is None:
            raise ValueError(f"{type(self).__name__}: its kernel form is a table (kind {k.kind}) but has no table")
        grid = table_grid()
        return (np.interp(np.log10(re_n), grid, k.table[0]), np.interp(np.log10(re_t), grid, k.table[1]))


@dataclasses.dataclass(frozen=True)
class ConstantDrag(DragModel):
    """Fixed normal and longitudinal coefficients (dimensionless, >= 0)."""

    cn: float = 2.0
    ct: float = 0.0

    def __post_init__(self) -> None:
        require_nonnegative("normal drag coefficient cn", self.cn)
        require_nonnegative("longitudinal drag coefficient ct", self.ct)

    def kernel_form(self, width: float, length: float) -> KernelDrag:
        return KernelDrag(KIND_POWER_LAW, cn0=self.cn, ct0=self.ct)


@dataclasses.dataclass(frozen=True)
class FlatPlateDrag(DragModel):
    """Reynolds-number-dependent flat-plate drag from published data (the default model).

    Normal: C_n = C_inf(AR) (1 + 2.5 / sqrt(Re_w)), with C_inf from Hoerner's aspect-ratio curve
    (AR = length / width of the whole feather; 1.17 square, 2.0 for a 2-D plate) and the low-Re
    rise fitted to 2-D normal-plate values (2.5 at Re 100, 2.41 at Re 150).
    Longitudinal: laminar skin friction on both faces, C_t = 2 * 1.328 / sqrt(Re_L), with
    Re_L = Re_w * length / width (Blasius), which makes the tangential force scale as U^1.5.
    Valid over the source's range Re 10-1e4; outside it the same law is extrapolated.
    """

    def kernel_form(self, width: float, length: float) -> KernelDrag:
        require_positive("feather width", width, "m")
        require_positive("feather length", length, "m")
        c_inf = float(np.interp(width / length, _HOERNER_INV_ASPECT, _HOERNER_CD)) if width <= length \
            else float(np.interp(length / width, _HOERNER_INV_ASPECT, _HOERNER_CD))
        return KernelDrag(
            KIND_POWER_LAW,
            cn0=c_inf,
            cn1=c_inf * _LOW_RE_FACTOR,
            ct0=0.0,
            ct1=2.0 * _BLASIUS * math.sqrt(width / length),
        )


@dataclasses.dataclass(frozen=True)
class TableDrag(DragModel):
    """A user table of drag coefficients, interpolated linearly in log10 of the abscissa.

    Attributes:
        abscissa: (K,) increasing Reynolds numbers (``by="re"``) or normal speeds [m/s]
            (``by="velocity"``, converted with Re = U w / nu of the simulated feather).
        cn: (K,) normal coefficients; ct: (K,) longitudinal coefficients.
        by: "re" or "velocity".
        kinematic_viscosity: [m^2/s] used to convert velocities to Re (water's by default).
    Outside the table the end values are held.
    """

    abscissa: tuple
    cn: tuple
    ct: tuple
    by: str = "re"
    kinematic_viscosity: float = WATER_KINEMATIC_VISCOSITY

    def __post_init__(self) -> None:
        x, cn, ct = (np.asarray(v, float) for v in (self.abscissa, self.cn, self.ct))
        if x.ndim != 1 or x.size < 2 or cn.shape != x.shape or ct.shape != x.shape:
            raise ValueError(
                f"drag table needs >= 2 rows of equal length, got {x.size} abscissae, {cn.size} cn, {ct.size} ct"
            )
        if not np.all(np.isfinite(x)) or np.any(x <= 0) or np.any(np.diff(x) <= 0):
            raise ValueError(f"drag table abscissa must be finite, > 0 and strictly increasing, got {x.tolist()}")
        for name, c in (("cn", cn), ("ct", ct)):
            if not np.all(np.isfinite(c)) or np.any(c < 0):
                raise ValueError(f"drag table {name} must be finite and >= 0, got {c.tolist()}")
        if self.by not in ("re", "velocity"):
            raise ValueError(f"drag table abscissa kind must be 're' or 'velocity', got {self.by!r}")

    @classmethod
    def from_csv(cls, path: str | Path, kinematic_viscosity: float = WATER_KINEMATIC_VISCOSITY) -> "TableDrag":
        """Read a CSV with a header: first column ``re`` or ``velocity_m_s``, then ``cn`` and ``ct``
        (``ct`` optional, 0 if absent)."""
        from featherstar.io import check_text_file

        path = Path(path)
        check_text_file(path, "drag table", "CSV in UTF-8 with columns re or velocity_m_s, cn[, ct]")
        try:
            with open(path, newline="", encoding="utf-8") as f:
                rows = list(csv.reader(f))
        except (UnicodeDecodeError, csv.Error) as exc:
            raise ValueError(f"drag table {str(path)!r} is not valid CSV in UTF-8 ({exc})") from None
        if not rows:
            raise ValueError(f"drag table {path} is empty")
        header = [h.strip().lower() for h in rows[0]]
        if header[0] in ("re", "reynolds"):
            by = "re"
        elif header[0] in ("velocity", "velocity_m_s", "normal_velocity_m_s", "u_m_s"):
            by = "velocity"
        else:
            raise ValueError(
                f"drag table {path}: first column must be 're' or 'velocity_m_s', got {rows[0][0]!r}"
            )
        if "cn" not in header:
            raise ValueError(f"drag table {path}: needs a 'cn' column, header is {rows[0]}")
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
        except ValueError as exc:
            raise ValueError(f"drag table {path}: non-numeric entry ({exc})") from None
        if data.ndim != 2 or data.shape[1] != len(header):
            raise ValueError(f"drag table {path}: every row needs {len(header)} values")
        ct = data[:, header.index("ct")] if "ct" in header else np.zeros(len(data))
        return cls(tuple(data[:, 0]), tuple(data[:, header.index("cn")]), tuple(ct), by, kinematic_viscosity)

    def kernel_form(self, width: float, length: float) -> KernelDrag:
        x = np.asarray(self.abscissa, float)
        re = x * width / self.kinematic_viscosity if self.by == "velocity" else x
        grid = table_grid()
        table = np.vstack([np.interp(grid, np.log10(re), np.asarray(self.cn, float)),
                           np.interp(grid, np.log10(re), np.asarray(self.ct, float))])
        return KernelDrag(KIND_TABLE, table=table)


def default_drag() -> DragModel:
    """The documented default drag model: FlatPlateDrag."""
    return FlatPlateDrag()
