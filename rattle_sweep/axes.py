"""The sweep axes: CLI name -> case keyword, unit and what it is (imports nothing heavy).

Read by the sweep planner, the CLI's commands and the report's labels.
"""

AXES = {
    "temperature": ("temperature_c", "°C", "oil temperature"),
    "clearance": ("journal_clearance_um", "µm", "journal radial clearance"),
    "backlash": ("backlash_um", "µm", "normal backlash"),
    "speed": ("idle_rpm", "rpm", "idle speed"),
    "viscosity": ("viscosity_pa_s", "Pa s", "viscosity"),
}
KEYWORDS = {kw: axis for axis, (kw, *_) in AXES.items()}
