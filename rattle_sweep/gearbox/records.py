"""The validated gearbox as frozen records, in SI (MODEL.md §1, §3, §10).

Built once by :func:`rattle_sweep.gearbox.reading.parse_gearbox`; everything
downstream (packing, metrics, reports) reads these.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..geometry import MeshGeometry
from ..lubricant import Lubricant
from .schema import HARRIS_CONSTANT, MM_TO_SI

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
    def centre(self):
        """Axis position in the global frame [m], shape (2,)."""
        return self.centre_distance * np.array([math.cos(self.angle), math.sin(self.angle)])

    @property
    def frame(self):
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
    def stiffness_mm(self):
        """``K = 8932.6 l^{8/9} m cos γ`` [N/mm^1.11], ``l`` in mm (Harris)."""
        return (HARRIS_CONSTANT * self.roller_length_mm ** (8.0 / 9.0) * self.rollers
                * math.cos(self.contact_angle))

    @property
    def stiffness(self):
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
    def from_table(cls, checked):
        """From a table checked against ``MODEL_FIELDS``."""
        return cls(checked["far_flank"], checked["friction"],
                   bool(checked["driver_friction_reaction"]), float(checked["roughness_um"]),
                   float(checked["pressure_viscosity_per_pa"]))


@dataclass(frozen=True)
class Gearbox:
    """A validated gearbox. ``wheels`` and ``meshes`` are in driver-first order."""

    name: str
    description: str
    wheels: tuple
    shafts: tuple
    meshes: tuple
    journals: dict
    bearings: tuple
    lubricant: Lubricant
    excitation: object  # excitation.Excitation (imported lazily: it needs this package)
    model: ModelOptions
    source: dict = field(repr=False, compare=False)  # the raw table, as read
    resolved: dict = field(repr=False, compare=False)  # canonical table, hashed into case ids
    base_dir: Path | None = field(default=None, compare=False)

    def shaft(self, name):
        """The shaft called ``name``."""
        return next(s for s in self.shafts if s.name == name)

    def wheel(self, name):
        """The wheel called ``name``."""
        return next(w for w in self.wheels if w.name == name)

    def mesh_driving(self, wheel):
        """The one mesh that drives ``wheel``."""
        return next(m for m in self.meshes if m.driven == wheel)

    def wheel_shaft_centre(self, body):
        """Axis position of a body [m]: the origin for the input."""
        return np.zeros(2) if body == INPUT else self.shaft(self.wheel(body).shaft).centre


