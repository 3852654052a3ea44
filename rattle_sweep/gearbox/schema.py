"""The gearbox file's schema: every key of every table, its type, unit and range.

One declaration per table (``docs/gearbox-format.md``'s key tables are generated
from it); :mod:`rattle_sweep.gearbox.reading` checks a file against it.
"""

from ..kernels.bearings import EXPONENT as BEARING_EXPONENT
from ..schema import Field

# Harris' roller-bearing constant [N/mm^1.11 per mm^(8/9)]: 0.2453 * 7.86e4 / 2^1.11.
HARRIS_CONSTANT = 0.2453 * 7.86e4 / 2.0**BEARING_EXPONENT
MM_TO_SI = 1000.0**BEARING_EXPONENT  # N/mm^1.11 -> N/m^1.11

# Plausibility bounds (issue 13): far beyond any transaxle, but finite, so that
# nothing a file can say overflows, allocates without end or loops for ever.
WHY_SIZE = "a passenger-car transaxle's parts are well inside it; loop counts grow with it"
WHY_GAP = ("films and gaps of a lubricated gear are microns to a fraction of a millimetre; "
           "below 1 um a film is thinner than the teeth's roughness")
WHY_INERTIA = ("a loose wheel's polar inertia; below 1e-7 its film modes outrun any "
               "practical time step")
WHY_MASS = "a shaft with what it carries"
WHY_DRAG = "synchroniser and churning drag of a loose wheel are far below it"

BODY_FIELDS = {
    "kind": Field(str, choices=("input", "wheel")),
    "shaft": Field(str, None),
    "inertia_kg_m2": Field(float, None, low=1e-7, high=1.0, unit="kg m^2",
                           why=WHY_INERTIA),
}
SHAFT_FIELDS = {
    "kind": Field(str, "fixed", choices=("fixed", "lateral")),
    "angle_deg": Field(float, low=-360.0, high=360.0, unit="deg"),
    "centre_distance_mm": Field(float, low=1.0, high=1000.0, unit="mm", why=WHY_SIZE),
    "mass_kg": Field(float, None, low=0.01, high=500.0, unit="kg", why=WHY_MASS),
}
MESH_FIELDS = {
    "driver": Field(str),
    "driven": Field(str),
    "teeth_driver": Field(int, low=5, high=500),
    "teeth_driven": Field(int, low=5, high=500),
    "normal_module_mm": Field(float, None, low=0.3, high=50.0, unit="mm", why=WHY_SIZE),
    "centre_distance_mm": Field(float, None, low=1.0, high=1000.0, unit="mm", why=WHY_SIZE),
    "normal_pressure_angle_deg": Field(float, 20.0, low=10.0, high=35.0, unit="deg"),
    "helix_angle_deg": Field(float, 0.0, low=0.0, high=45.0, unit="deg"),
    "face_width_mm": Field(float, low=1.0, high=500.0, unit="mm", why=WHY_SIZE),
    "addendum_coefficient": Field(float, 1.0, low=0.5, high=1.5),
    "profile_shift_driver": Field(float, 0.0, low=-1.0, high=1.0),
    "profile_shift_driven": Field(float, 0.0, low=-1.0, high=1.0),
    "backlash_um": Field(float, low=1.0, high=2000.0, unit="um", why=WHY_GAP),
    "phase_um": Field(float, 0.0, low=-1e5, high=1e5, unit="um",
                      why="beyond a few base pitches a phase only repeats itself"),
}
JOURNAL_FIELDS = {
    "radius_mm": Field(float, low=1.0, high=500.0, unit="mm", why=WHY_SIZE),
    "length_mm": Field(float, low=1.0, high=500.0, unit="mm", why=WHY_SIZE),
    "clearance_um": Field(float, low=1.0, high=2000.0, unit="um", why=WHY_GAP),
    "extra_drag_torque_n_m": Field(float, 0.0, low=0.0, high=100.0, unit="N m", why=WHY_DRAG),
    "extra_drag_n_m_s": Field(float, 0.0, low=0.0, high=10.0, unit="N m s", why=WHY_DRAG),
}
BEARING_FIELDS = {
    "shaft": Field(str),
    "roller_length_mm": Field(float, low=1.0, high=500.0, unit="mm", why=WHY_SIZE),
    "rollers": Field(int, low=1, high=200),
    "contact_angle_deg": Field(float, 0.0, low=0.0, high=90.0, open_high=True, unit="deg"),
    "radial_clearance_um": Field(float, 0.0, low=0.0, high=2000.0, unit="um", why=WHY_GAP),
    "damping_n_s_m": Field(float, 0.0, low=0.0, high=1e7, unit="N s/m",
                           why="above it the damping, not the bearing, sets the shaft's motion"),
}
MODEL_FIELDS = {
    "far_flank": Field(str, "nearest", choices=("nearest", "both")),
    "friction": Field(str, "paper", choices=("paper", "signed")),
    "driver_friction_reaction": Field(bool, False),
    "roughness_um": Field(float, 0.5, low=0.0, high=100.0, unit="um", why=WHY_GAP),
    "pressure_viscosity_per_pa": Field(float, 2e-8, low=0.0, high=1e-7, unit="1/Pa",
                                       why="mineral oils have 1e-8 to 3e-8 per Pa"),
}
TOP_FIELDS = ("name", "description", "bodies", "shafts", "meshes", "journals", "bearings",
              "lubricant", "excitation", "model", "driveline", "casing", "sound")
SECTIONS = {"bodies": BODY_FIELDS, "shafts": SHAFT_FIELDS, "meshes": MESH_FIELDS,
            "journals": JOURNAL_FIELDS, "bearings": BEARING_FIELDS}
INPUT = "input"



# --- Driveline and casing (MODEL.md §2 v3 driveline, §12 casing) -------------------
# Defaults: assumed passenger-car clutch disc (MODEL.md §2), documented as assumed
# in docs/gearbox-format.md; ``kind = "input"`` is the paper's prescribed input shaft.
DAMPER = "damper"
# Upper bounds: plausibility (a clutch disc, not a flywheel), not physics limits.
WHY_DAMPER = "car clutch dampers are 0.1 to 50 N m/deg; 1e4 is all but rigid"
DRIVELINE_FIELDS = {
    "kind": Field(str, INPUT, choices=(INPUT, DAMPER)),
    "input_inertia_kg_m2": Field(float, 4e-3, low=1e-5, high=1.0, unit="kg m^2",
                                 why="an input shaft with its pinions and the clutch hub"),
    "pre_damper_stiffness_n_m_deg": Field(float, 0.5, low=0.01, high=1e4, unit="N m/deg",
                                          why=WHY_DAMPER),
    "pre_damper_angle_deg": Field(float, 4.0, low=0.0, high=45.0, unit="deg"),
    "main_stiffness_n_m_deg": Field(float, 15.0, low=0.01, high=1e4, unit="N m/deg",
                                    why=WHY_DAMPER),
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
