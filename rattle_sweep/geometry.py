"""Involute helical mesh geometry and the tabulated line integrals (MODEL.md §3).

Everything here is SI (m, rad), in numpy: the kernel only interpolates the
tables built here. :meth:`MeshGeometry.table` comes from compiled code and is
cached per geometry (``rattle_sweep.tables``); :meth:`line_integrals` is the
numpy reference it matches bit for bit.

The integrals along each contact line are Gauss-Legendre on every part of the
line inside the active zone, split at the pitch point, because the friction
integrand ``|u_s|`` changes sign there (a midpoint rule is off by tens of %).
"""

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from .kernels.layout import TABLE_COLUMNS

GAUSS_POINTS = 8
# Nodes per base pitch. Linear interpolation errs by ~1e-8 of a column's range on
# smooth parts and up to ~5e-5 in the few cells holding a kink (a line end
# crossing a corner of the active zone or the pitch point), where it is first order.
TABLE_SIZE = 8192

# Column layout of a mesh table: one definition, read by the kernel too.
COLUMNS = TABLE_COLUMNS
N_COLUMNS = len(COLUMNS)


def involute(alpha: Any) -> Any:
    """``inv α = tan α − α``."""
    return np.tan(alpha) - alpha


@dataclass(frozen=True)
class MeshGeometry:
    """Derived geometry of one mesh. Inputs in SI; attributes documented with units.

    Parameters
    ----------
    teeth_driver, teeth_driven : int
    normal_module : float [m]
    normal_pressure_angle, helix_angle : float [rad]
    face_width : float [m]
    backlash : float [m]
        Total normal backlash ``C_b``.
    addendum_coefficient : float
    shift_driver, shift_driven : float
        Profile-shift coefficients (their sum must be 0).
    phase : float [m]
        ``φ_0``: offset of the drive-flank pairs along the line of action.
    """

    teeth_driver: int
    teeth_driven: int
    normal_module: float
    normal_pressure_angle: float
    helix_angle: float
    face_width: float
    backlash: float
    addendum_coefficient: float = 1.0
    shift_driver: float = 0.0
    shift_driven: float = 0.0
    phase: float = 0.0

    # --- radii and angles -------------------------------------------------------
    @cached_property
    def transverse_pressure_angle(self) -> float:
        """``α_t`` [rad]."""
        return float(np.arctan(np.tan(self.normal_pressure_angle) / np.cos(self.helix_angle)))

    @cached_property
    def base_helix_angle(self) -> float:
        """``β_b`` [rad], from ``sin β_b = sin β cos α_n``."""
        return float(np.arcsin(np.sin(self.helix_angle) * np.cos(self.normal_pressure_angle)))

    def _pitch_radius(self, teeth: int) -> float:
        return teeth * self.normal_module / (2.0 * np.cos(self.helix_angle))

    @cached_property
    def pitch_radius_driver(self) -> float:
        """``r_p`` [m]."""
        return float(self._pitch_radius(self.teeth_driver))

    @cached_property
    def pitch_radius_driven(self) -> float:
        """``r_w`` [m]."""
        return float(self._pitch_radius(self.teeth_driven))

    @cached_property
    def base_radius_driver(self) -> float:
        """``r_bp`` [m]."""
        return self.pitch_radius_driver * np.cos(self.transverse_pressure_angle)

    @cached_property
    def base_radius_driven(self) -> float:
        """``r_bw`` [m]."""
        return self.pitch_radius_driven * np.cos(self.transverse_pressure_angle)

    @cached_property
    def tip_radius_driver(self) -> float:
        """``r_ap`` [m]."""
        return self.pitch_radius_driver + (self.addendum_coefficient + self.shift_driver) * (
            self.normal_module
        )

    @cached_property
    def tip_radius_driven(self) -> float:
        """``r_aw`` [m]."""
        return self.pitch_radius_driven + (self.addendum_coefficient + self.shift_driven) * (
            self.normal_module
        )

    @cached_property
    def centre_distance(self) -> float:
        """``a = r_p + r_w`` [m] (profile shifts sum to zero)."""
        return self.pitch_radius_driver + self.pitch_radius_driven

    # --- line of action ---------------------------------------------------------
    @cached_property
    def loa_length(self) -> float:
        """``g = a sin α_t``: distance between the base tangent points T1, T2 [m]."""
        return self.centre_distance * np.sin(self.transverse_pressure_angle)

    @cached_property
    def xi_start(self) -> float:
        """``ξ_s``: start of the active zone, measured from T1 [m]."""
        return self.loa_length - np.sqrt(self.tip_radius_driven**2 - self.base_radius_driven**2)

    @cached_property
    def xi_end(self) -> float:
        """``ξ_e``: end of the active zone (driver tip) [m]."""
        return float(np.sqrt(self.tip_radius_driver**2 - self.base_radius_driver**2))

    @cached_property
    def xi_pitch(self) -> float:
        """``ξ_P = r_bp tan α_t``: the pitch point [m]."""
        return self.base_radius_driver * np.tan(self.transverse_pressure_angle)

    @cached_property
    def base_pitch(self) -> float:
        """Transverse base pitch ``p_bt = 2π r_bp / z_p`` [m]."""
        return 2.0 * np.pi * self.base_radius_driver / self.teeth_driver

    @cached_property
    def transverse_contact_ratio(self) -> float:
        """``ε_α = (ξ_e − ξ_s) / p_bt``."""
        return (self.xi_end - self.xi_start) / self.base_pitch

    @cached_property
    def overlap_ratio(self) -> float:
        """``ε_β = b sin β / (π m_n)``."""
        return self.face_width * np.sin(self.helix_angle) / (np.pi * self.normal_module)

    @cached_property
    def coast_phase(self) -> float:
        """``ψ_c``: phase of the coast-flank pairs on the coast LOA [m] (MODEL.md §3)."""
        alpha_t = self.transverse_pressure_angle
        cos_b = np.cos(self.base_helix_angle)
        thickness_pitch = (
            np.pi / 2 + 2 * self.shift_driver * np.tan(self.normal_pressure_angle)
        ) * self.normal_module / np.cos(self.helix_angle) - self.backlash / (
            2 * np.cos(alpha_t) * cos_b
        )
        rb = self.base_radius_driver
        thickness_base = rb * (thickness_pitch / self.pitch_radius_driver + 2 * involute(alpha_t))
        return thickness_base + 2 * rb * alpha_t - 2 * self.xi_start

    @cached_property
    def lead(self) -> float:
        """``b tan β_b``: advance of a contact line along ξ over the face width [m]."""
        return self.face_width * np.tan(self.base_helix_angle)

    @cached_property
    def r_eq_pitch(self) -> float:
        """Equivalent radius at the pitch point [m] (for the pressure monitor)."""
        return float(self.r_eq(np.array(self.xi_pitch)))

    def r_eq(self, xi: np.ndarray) -> np.ndarray:
        """Normal-plane equivalent radius ``ρ_p ρ_w / ((ρ_p + ρ_w) cos β_b)`` [m]."""
        rho_p = xi
        rho_w = self.loa_length - xi
        return rho_p * rho_w / ((rho_p + rho_w) * np.cos(self.base_helix_angle))

    # --- contact pairs ----------------------------------------------------------
    def drive_offset(self, phi_driver: Any) -> Any:
        """Offset ``mod(r_bp φ_p + φ_0, p_bt)`` of the drive pairs [m]."""
        return np.mod(self.base_radius_driver * phi_driver + self.phase, self.base_pitch)

    def coast_offset(self, drive_offset: Any) -> Any:
        """Offset of the coast pairs (their ``z = b`` end) from the drive offset [m]."""
        return np.mod(self.coast_phase - self.lead - drive_offset, self.base_pitch)

    def contact_positions(self, phi_driver: float, z: float, flank: str) -> np.ndarray:
        """Transverse contact positions ``ξ`` [m] in the section at axial ``z`` [m].

        ``flank`` is ``"drive"`` (ξ from T1) or ``"coast"`` (ξ from the driver's
        coast tangent point). Only positions inside ``[ξ_s, ξ_e]`` are returned.
        """
        t = np.tan(self.base_helix_angle)
        if flank == "drive":
            first = self.xi_start + np.mod(
                self.base_radius_driver * phi_driver + self.phase + z * t, self.base_pitch
            )
        elif flank == "coast":
            first = self.xi_start + np.mod(
                self.coast_phase - self.base_radius_driver * phi_driver - self.phase - z * t,
                self.base_pitch,
            )
        else:
            raise ValueError(f"flank must be 'drive' or 'coast', not {flank!r}")
        n = int(np.ceil((self.xi_end - self.xi_start) / self.base_pitch)) + 1
        xi = first + self.base_pitch * np.arange(n)
        return xi[xi <= self.xi_end]

    # --- integrals --------------------------------------------------------------
    def _integrands(self, xi: np.ndarray) -> np.ndarray:
        """The seven integrands at ``xi`` (any shape) -> shape ``(7, *xi.shape)``."""
        rho_p = xi
        rho_w = self.loa_length - xi
        r_eq = self.r_eq(xi)
        sq = np.sqrt(r_eq)
        return np.stack(
            [np.ones_like(xi), r_eq * rho_p, r_eq * rho_w, r_eq * sq,
             sq * rho_w * rho_p, sq * rho_w**2, sq * rho_p**2]
        )

    def line_integrals(self, offsets: np.ndarray) -> np.ndarray:
        """Line integrals of the pair set at each drive-style offset [SI].

        The lines are ``ξ = ξ_s + o + j p_bt + z tan β_b``, ``z ∈ [0, b]``, over every
        integer ``j``; each part inside ``[ξ_s, ξ_e]`` is integrated with
        Gauss-Legendre in ``z`` (``dl = dz / cos β_b``), split at ``ξ_P``.

        Parameters
        ----------
        offsets : ndarray (n,) [m]

        Returns
        -------
        ndarray (n, 10)
            Columns ``COLUMNS``: ``L`` [m], ``Σ∫ r_eq ρ_p``, ``Σ∫ r_eq ρ_w`` [m^3],
            ``Σ∫ r_eq^{3/2}`` [m^2.5], and ``a, b, c`` below and above the pitch
            point [m^2.5].
        """
        offsets = np.atleast_1d(np.asarray(offsets, dtype=float))
        t = np.tan(self.base_helix_angle)
        cos_b = np.cos(self.base_helix_angle)
        b = self.face_width
        nodes, weights = np.polynomial.legendre.leggauss(GAUSS_POINTS)
        j_max = int(np.ceil((self.xi_end - self.xi_start + self.lead) / self.base_pitch)) + 1
        out = np.zeros((offsets.size, N_COLUMNS))
        for j in range(-j_max, j_max + 1):
            xi0 = self.xi_start + offsets + j * self.base_pitch  # ξ at z = 0
            if self.lead > 1e-9 * self.base_pitch:  # helical (a near-zero tilt is spur)
                z_lo = np.clip((self.xi_start - xi0) / t, 0.0, b)
                z_hi = np.clip((self.xi_end - xi0) / t, 0.0, b)
                z_p = np.clip((self.xi_pitch - xi0) / t, z_lo, z_hi)
                parts = ((z_lo, z_p, "lo"), (z_p, z_hi, "hi"))
            else:  # spur: the whole line sits at one ξ
                inside = (xi0 >= self.xi_start) & (xi0 <= self.xi_end)
                below = xi0 < self.xi_pitch
                z_full = np.where(inside, b, 0.0)
                zero = np.zeros_like(xi0)
                parts = ((zero, np.where(below, z_full, 0.0), "lo"),
                         (zero, np.where(below, 0.0, z_full), "hi"))
            for z_a, z_b, side in parts:
                half = 0.5 * (z_b - z_a)
                z = (z_a + z_b)[:, None] * 0.5 + half[:, None] * nodes[None, :]
                # Empty parts have zero width; clip keeps their dummy points real.
                xi = np.clip(xi0[:, None] + z * t, self.xi_start, self.xi_end)
                vals = self._integrands(xi)  # (7, n, g)
                integral = (vals * weights).sum(axis=2) * (half / cos_b)  # (7, n)
                out[:, 0:4] += integral[0:4].T
                col = 4 if side == "lo" else 7
                out[:, col:col + 3] += integral[4:7].T
        return out

    def table(self, size: int = TABLE_SIZE) -> np.ndarray:
        """Line integrals at ``size`` equally spaced offsets over one base pitch.

        Returns
        -------
        ndarray (size, N_COLUMNS)
            Row ``k`` is at offset ``k p_bt / size``; the kernel interpolates it
            periodically. Built once per geometry (compiled, bit-identical to
            ``line_integrals`` at these offsets) and shared: read-only.
        """
        from .tables import mesh_table

        return mesh_table(self, size)
