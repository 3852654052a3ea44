"""The gearbox file's schema: every key of every table, its type, unit and range.

One declaration per table (``docs/gearbox-format.md``'s key tables are generated
from it); :mod:`rattle_sweep.gearbox.reading` checks a file against it.
"""

from ..kernels.bearings import EXPONENT as BEARING_EXPONENT
from ..schema import Field, positive

# Harris' roller-bearing constant [N/mm^1.11 per mm^(8/9)]: 0.2453 * 7.86e4 / 2^1.11.
HARRIS_CONSTANT = 0.2453 * 7.86e4 / 2.0**1.11
MM_TO_SI = 1000.0**BEARING_EXPONENT  # N/mm^1.11 -> N/m^1.11

BODY_FIELDS = {
    "kind": Field(str, choices=("input", "wheel")),
    "shaft": Field(str, None),
    "inertia_kg_m2": positive("kg m^2", default=None),
}
SHAFT_FIELDS = {
    "kind": Field(str, "fixed", choices=("fixed", "lateral")),
    "angle_deg": Field(float, low=-360.0, high=360.0, unit="deg"),
    "centre_distance_mm": positive("mm"),
    "mass_kg": positive("kg", default=None),
}
MESH_FIELDS = {
    "driver": Field(str),
    "driven": Field(str),
    "teeth_driver": Field(int, low=5, high=500),
    "teeth_driven": Field(int, low=5, high=500),
    "normal_module_mm": positive("mm", default=None),
    "centre_distance_mm": positive("mm", default=None),
    "normal_pressure_angle_deg": Field(float, 20.0, low=10.0, high=35.0, unit="deg"),
    "helix_angle_deg": Field(float, 0.0, low=0.0, high=45.0, unit="deg"),
    "face_width_mm": positive("mm"),
    "addendum_coefficient": Field(float, 1.0, low=0.5, high=1.5),
    "profile_shift_driver": Field(float, 0.0, low=-1.0, high=1.0),
    "profile_shift_driven": Field(float, 0.0, low=-1.0, high=1.0),
    "backlash_um": positive("um"),
    "phase_um": Field(float, 0.0, unit="um"),
}
JOURNAL_FIELDS = {
    "radius_mm": positive("mm"),
    "length_mm": positive("mm"),
    "clearance_um": positive("um"),
    "extra_drag_torque_n_m": Field(float, 0.0, low=0.0, unit="N m"),
    "extra_drag_n_m_s": Field(float, 0.0, low=0.0, unit="N m s"),
}
BEARING_FIELDS = {
    "shaft": Field(str),
    "roller_length_mm": positive("mm"),
    "rollers": Field(int, low=1, high=200),
    "contact_angle_deg": Field(float, 0.0, low=0.0, high=90.0, open_high=True, unit="deg"),
    "radial_clearance_um": Field(float, 0.0, low=0.0, unit="um"),
    "damping_n_s_m": Field(float, 0.0, low=0.0, unit="N s/m"),
}
MODEL_FIELDS = {
    "far_flank": Field(str, "nearest", choices=("nearest", "both")),
    "friction": Field(str, "paper", choices=("paper", "signed")),
    "driver_friction_reaction": Field(bool, False),
    "roughness_um": Field(float, 0.5, low=0.0, unit="um"),
    "pressure_viscosity_per_pa": Field(float, 2e-8, low=0.0, unit="1/Pa"),
}
TOP_FIELDS = ("name", "description", "bodies", "shafts", "meshes", "journals", "bearings",
              "lubricant", "excitation", "model")
SECTIONS = {"bodies": BODY_FIELDS, "shafts": SHAFT_FIELDS, "meshes": MESH_FIELDS,
            "journals": JOURNAL_FIELDS, "bearings": BEARING_FIELDS}
INPUT = "input"



# --- Driveline and casing (MODEL.md §2 v3 driveline, §12 casing) -------------------
# Defaults: assumed passenger-car clutch disc (MODEL.md §2), documented as assumed
# in docs/gearbox-format.md; ``kind = "input"`` is the paper's prescribed input shaft.
DAMPER = "damper"
# Upper bounds: plausibility (a clutch disc, not a flywheel), not physics limits.
DRIVELINE_FIELDS = {
    "kind": Field(str, INPUT, choices=(INPUT, DAMPER)),
    "input_inertia_kg_m2": Field(float, 4e-3, low=0.0, high=1.0, open_low=True, unit="kg m^2"),
    "pre_damper_stiffness_n_m_deg": Field(float, 0.5, low=0.0, high=1e4, open_low=True,
                                          unit="N m/deg"),
    "pre_damper_angle_deg": Field(float, 4.0, low=0.0, high=45.0, unit="deg"),
    "main_stiffness_n_m_deg": Field(float, 15.0, low=0.0, high=1e4, open_low=True,
                                    unit="N m/deg"),
    "pre_damper_hysteresis_n_m": Field(float, 0.2, low=0.0, high=100.0, unit="N m"),
    "main_hysteresis_n_m": Field(float, 3.0, low=0.0, high=100.0, unit="N m"),
    "input_damping_n_m_s": Field(float, 1e-4, low=0.0, high=10.0, unit="N m s/rad"),
    "input_drag_n_m": Field(float, 0.0, low=0.0, high=100.0, unit="N m"),
    "friction_speed_rad_s": Field(float, 0.01, low=0.0, high=10.0, open_low=True,
                                  unit="rad/s"),
}
CASING_KINDS = ("modal", "frf")
CASING_FIELDS = {
    "kind": Field(str, "modal", choices=CASING_KINDS),
    "file": Field(str, None),  # kind = "frf": accelerance CSV, relative to the gearbox file
    "description": Field(str, ""),
}
CASING_MODE_FIELDS = {
    "freq_hz": Field(float, low=0.0, high=20_000.0, open_low=True, unit="Hz"),
    "damping_ratio": Field(float, 0.02, low=0.0, high=1.0, open_low=True),
}
TOP_FIELDS = (*TOP_FIELDS, "driveline", "casing")
