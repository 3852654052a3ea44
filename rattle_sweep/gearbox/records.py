"""The validated gearbox as frozen records, in SI (MODEL.md §1, §3, §10).

Built once by :func:`rattle_sweep.gearbox.reading.parse_gearbox`; everything
downstream (packing, metrics, reports) reads these.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..geometry import MeshGeometry
from ..lubricant import Lubricant
from .schema import HARRIS_CONSTANT, MM_TO_SI

if TYPE_CHECKING:  # they import this package
    from ..casing import Casing
    from ..excitation import Excitation
    from ..sound import Listener

INPUT = "input"


@dataclass(frozen=True)
class Shaft:
    """An output shaft: its axis position and, if lateral, its mass."""

    name: str
    lateral: bool
    angle: float  # [rad] position angle of the axis about the input axis
    centre_distance: float  # [m] from the input axis
    mass: float  # [kg], 0 for a fixed shaft

    @property
    def centre(self) -> np.ndarray:
        """Axis position in the global frame [m], shape (2,)."""
        return self.centre_distance * np.array([math.cos(self.angle), math.sin(self.angle)])

    @property
    def frame(self) -> np.ndarray:
        """Rows ``x, y`` of the shaft frame: ``x`` from the input axis to this axis."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, s], [-s, c]])


@dataclass(frozen=True)
class Wheel:
    """A loose wheel: one torsional DOF on a journal of its shaft."""

    name: str
    shaft: str
    inertia: float  # [kg m^2]


@dataclass(frozen=True)
class Mesh:
    """A mesh from ``driver`` (``input`` or a wheel) to the loose wheel ``driven``."""

    name: str
    driver: str
    driven: str
    geometry: MeshGeometry


@dataclass(frozen=True)
class Journal:
    """A wheel's journal: Petrov drag (eq. 5) and optional extra drag."""

    wheel: str
    radius: float  # [m]
    length: float  # [m]
    clearance: float  # [m] radial
    extra_torque: float  # [N m]  T_0
    extra_viscous: float  # [N m s] c_1


@dataclass(frozen=True)
class Bearing:
    """A rolling bearing of a lateral shaft (eqs. 10-15)."""

    name: str
    shaft: str
    roller_length_mm: float
    rollers: int
    contact_angle: float  # [rad]
    clearance: float  # [m]
    damping: float  # [N s/m]

    @property
    def stiffness_mm(self) -> float:
        """``K = 8932.6 l^{8/9} m cos γ`` [N/mm^1.11], ``l`` in mm (Harris)."""
        return (HARRIS_CONSTANT * self.roller_length_mm ** (8.0 / 9.0) * self.rollers
                * math.cos(self.contact_angle))

    @property
    def stiffness(self) -> float:
        """``K`` in SI [N/m^1.11]."""
        return self.stiffness_mm * MM_TO_SI


@dataclass(frozen=True)
class ModelOptions:
    """The ``[model]`` options (docs/gearbox-format.md), checked."""

    far_flank: str  # "nearest" (the paper's eq. 3) or "both"
    friction: str  # "paper" (always resisting) or "signed"
    driver_friction_reaction: bool  # friction reaction on a driving loose wheel
    roughness_um: float  # composite RMS roughness σ [µm], for the h < 3σ monitor
    pressure_viscosity_per_pa: float  # α [1/Pa], for the iso-viscous monitor

    @classmethod
    def from_table(cls, checked: dict[str, Any]) -> "ModelOptions":
        """From a table checked against ``MODEL_FIELDS``."""
        return cls(checked["far_flank"], checked["friction"],
                   bool(checked["driver_friction_reaction"]), float(checked["roughness_um"]),
                   float(checked["pressure_viscosity_per_pa"]))


@dataclass(frozen=True)
class Driveline:
    """Flywheel -> clutch damper -> input shaft (MODEL.md §2 v3), in SI."""

    input_inertia: float  # I_in [kg m^2]
    k1: float  # pre-damper stiffness [N m/rad]
    theta1: float  # pre-damper travel [rad]
    k2: float  # main-stage stiffness [N m/rad]
    hysteresis1: float  # pre-damper friction torque [N m]
    hysteresis2: float  # main-stage friction torque [N m]
    damping: float  # c_in [N m s/rad]
    drag: float  # T_0,in [N m]
    friction_speed: float  # ω_ε [rad/s]

    @classmethod
    def from_table(cls, checked: dict[str, Any]) -> "Driveline":
        """From a table checked against ``DRIVELINE_FIELDS`` (user units)."""
        per_deg = 180.0 / math.pi
        return cls(checked["input_inertia_kg_m2"],
                   checked["pre_damper_stiffness_n_m_deg"] * per_deg,
                   math.radians(checked["pre_damper_angle_deg"]),
                   checked["main_stiffness_n_m_deg"] * per_deg,
                   checked["pre_damper_hysteresis_n_m"], checked["main_hysteresis_n_m"],
                   checked["input_damping_n_m_s"], checked["input_drag_n_m"],
                   checked["friction_speed_rad_s"])

    @property
    def params(self) -> np.ndarray:
        """The kernel's ``Params.driveline`` array (``layout.DRIVELINE_PARAMS`` order)."""
        return np.array([self.input_inertia, self.k1, self.theta1, self.k2, self.hysteresis1,
                         self.hysteresis2, self.damping, self.drag, self.friction_speed])

    @property
    def pre_damper_hz(self) -> float:
        """Pre-damper resonance ``√(k_1/I_in)/2π`` [Hz] (input shaft on the flywheel)."""
        return math.sqrt(self.k1 / self.input_inertia) / (2.0 * math.pi)


@dataclass(frozen=True)
class Gearbox:
    """A validated gearbox. ``wheels`` and ``meshes`` are in driver-first order."""

    name: str
    description: str
    wheels: tuple[Wheel, ...]
    shafts: tuple[Shaft, ...]
    meshes: tuple[Mesh, ...]
    journals: dict[str, Journal]  # by wheel
    bearings: tuple[Bearing, ...]
    lubricant: Lubricant
    excitation: "Excitation"  # imported lazily: it needs this package
    model: ModelOptions
    source: dict[str, Any] = field(repr=False, compare=False)  # the raw table, as read
    # canonical table, hashed into case ids
    resolved: dict[str, Any] = field(repr=False, compare=False)
    base_dir: Path | None = field(default=None, compare=False)
    driveline: "Driveline | None" = None  # None: the paper's prescribed input shaft
    casing: "Casing | None" = field(default=None, compare=False)  # §12
    listener: "Listener | None" = field(default=None, compare=False)  # §14

    def shaft(self, name: str) -> Shaft:
        """The shaft called ``name``."""
        return next(s for s in self.shafts if s.name == name)

    def wheel(self, name: str) -> Wheel:
        """The wheel called ``name``."""
        return next(w for w in self.wheels if w.name == name)

    def mesh_driving(self, wheel: str) -> Mesh:
        """The one mesh that drives ``wheel``."""
        return next(m for m in self.meshes if m.driven == wheel)

    def wheel_shaft_centre(self, body: str) -> np.ndarray:
        """Axis position of a body [m]: the origin for the input."""
        return np.zeros(2) if body == INPUT else self.shaft(self.wheel(body).shaft).centre


