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


def axis_keyword(name: str, option: str = "axis") -> str:
    """The case keyword of an axis name (InputError naming ``option`` if none).

    A named axis (``temperature``), its keyword (``temperature_c``) or a dotted
    gearbox path (``meshes.5th.backlash_um``) as it is. A path is only checked
    for its form here; ``fields.expand`` checks it against the gearbox when the
    cases are resolved.
    """
    from .errors import InputError

    if name in AXES:
        return AXES[name][0]
    if name in KEYWORDS or ("." in name and all(name.split("."))):
        return name
    raise InputError((option, f"unknown axis {name!r}; accepted: {', '.join(AXES)}, "
                      f"{', '.join(KEYWORDS)} or a gearbox field path such as "
                      "meshes.5th.backlash_um, journals.*.clearance_um, excitation.scale"))
