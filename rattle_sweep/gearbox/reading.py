"""Reading a gearbox: TOML text or table -> checked -> :class:`Gearbox` records.

Every problem in a file is reported at once with its dotted path; a problem is
never reported again as a consequence of another.
"""

import copy
import math
import tomllib
from collections.abc import Collection
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..geometry import MeshGeometry
from ..lubricant import lubricant_from_table
from ..readers import MAX_TOML_DEPTH, read_toml, table_depth
from ..schema import NAME_RULE, check_table, plain_name
from .records import (
    INPUT,
    Bearing,
    Driveline,
    Gearbox,
    Journal,
    Mesh,
    ModelOptions,
    Shaft,
    Wheel,
)
from .schema import DRIVELINE_FIELDS, MODEL_FIELDS, SECTIONS, TOP_FIELDS

if TYPE_CHECKING:
    from ..schema import Field
    from ..sound import Listener

Problems = list[tuple[str, str]]
Entries = dict[str, dict[str, Any]]  # a section's checked entries by name

MODULE_RANGE_MM = (0.3, 50.0)  # normal modules of power-transmission gears, with margin
MAX_CONTACT_RATIO = 20.0  # a car gear has 2 to 5; the mesh tables' cost grows with it


# ---------------------------------------------------------------------------- loading
def builtin_names() -> list[str]:
    """Names of the built-in gearboxes."""
    files = resources.files("rattle_sweep.gearboxes").iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """The TOML text of a built-in gearbox."""
    return resources.files("rattle_sweep.gearboxes").joinpath(f"{name}.toml").read_text()


def read_gearbox_table(name_or_path: str | Path) -> tuple[dict[str, Any], Path | None]:
    """Read a built-in name or a TOML path into ``(table, base_dir)``."""
    if name_or_path in builtin_names():
        return tomllib.loads(builtin_text(name_or_path)), None
    path = Path(name_or_path)
    if not path.is_file():
        raise InputError(("gearbox", f"{name_or_path!r} is neither a built-in ("
                          + ", ".join(builtin_names()) + ") nor a readable TOML file"))
    return read_toml(path, "gearbox"), path.resolve().parent


def load_gearbox(name_or_path: str | Path,
                 overrides: dict[str, Any] | None = None) -> Gearbox:
    """Load, deep-merge ``overrides`` into, and validate a gearbox."""
    table, base_dir = read_gearbox_table(name_or_path)
    if overrides:
        table = deep_merge(table, overrides)
    return parse_gearbox(table, base_dir)


def deep_merge(base: Any, extra: Any) -> Any:
    """Return ``base`` with ``extra`` merged into it, tables recursively."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# ------------------------------------------------------------------------- validation
def parse_gearbox(table: dict[str, Any], base_dir: Path | None = None) -> Gearbox:
    """Validate a gearbox table and build the :class:`Gearbox` (raises InputError)."""
    from ..excitation import Excitation, check_excitation_table

    if not isinstance(table, dict):
        raise InputError(("gearbox", f"expected a table, got {type(table).__name__}"))
    if table_depth(table) > MAX_TOML_DEPTH:
        raise InputError(("gearbox", f"nested deeper than {MAX_TOML_DEPTH} levels"))
    problems = []
    for key in table:
        if key not in TOP_FIELDS:
            problems.append((key, "unknown key; accepted: " + ", ".join(TOP_FIELDS)))
    name = table.get("name", "gearbox")
    if not plain_name(name):
        problems.append(("name", f"got {name!r}; expected {NAME_RULE}"))
        name = "gearbox"
    sections = {}
    for section, fields in SECTIONS.items():
        raw = table.get(section, {})
        if not isinstance(raw, dict):
            problems.append((section, "expected a table of named entries"))
            raw = {}
        for key in raw:
            if not plain_name(key):
                problems.append((f"{section}.{key}", f"bad name {key!r}; expected {NAME_RULE}"))
        sections[section] = {key: check_table(value, fields, f"{section}.{key}", problems)
                             for key, value in raw.items()}
    model = check_table(table.get("model", {}), MODEL_FIELDS, "model", problems)
    try:
        lubricant = lubricant_from_table(table.get("lubricant", {}), "lubricant")
    except InputError as err:
        problems.extend(err.problems)
        lubricant = None
    excitation = check_excitation_table(table.get("excitation"), "excitation", problems,
                                        base_dir)

    # Names declared in the file, valid or not: a reference to a declared but
    # rejected entry is not reported again (one bad value, one message).
    raw = {k: (table.get(k) if isinstance(table.get(k), dict) else {}) for k in SECTIONS}
    declared_wheels = {n for n, e in raw["bodies"].items()
                       if not (isinstance(e, dict) and e.get("kind") == "input")}
    shafts = _build_shafts(sections["shafts"], raw["shafts"], problems)
    wheels = _build_wheels(sections["bodies"], raw["bodies"], shafts, set(raw["shafts"]),
                           problems)
    meshes = _build_meshes(sections["meshes"], wheels, declared_wheels, shafts, problems)
    journals = _build_journals(sections["journals"], wheels, declared_wheels, problems)
    bearings = _build_bearings(sections["bearings"], shafts, set(raw["shafts"]), problems)
    order = _driver_order(meshes, raw["meshes"], wheels, problems)
    driveline, driveline_resolved = _check_driveline(table.get("driveline"), problems)
    from ..casing import check_casing_table

    casing, casing_resolved = check_casing_table(table.get("casing"), list(raw["bearings"]),
                                                 base_dir, problems)
    if casing is not None:  # its loads come from the lateral shafts' balance (casing.py)
        fixed = sorted({w.shaft for w in wheels.values() if not shafts[w.shaft].lateral})
        if fixed:
            problems.append(("casing", f"needs every wheel on a lateral shaft (a fixed shaft "
                             f"has no bearing loads); fixed: {', '.join(fixed)}"))
    listener = _check_sound(table.get("sound"), list(raw["bearings"]), base_dir, problems)
    if problems:
        raise InputError(problems)
    assert lubricant is not None and excitation is not None  # else a problem above
    resolved = _resolved_table(name, sections, model, table.get("lubricant", {}), excitation)
    # Only a damper or a casing enters the canonical table: a gearbox without them
    # (or with kind = "input") keeps the case ids it had before they existed.
    if driveline_resolved:
        resolved["driveline"] = driveline_resolved
    if casing_resolved:
        resolved["casing"] = casing_resolved
    if listener is not None:  # like the casing: only a given [sound] table enters the id
        resolved["sound"] = {k: v for k, v in vars(listener).items() if v is not None}
    return Gearbox(
        name=name,
        description=str(table.get("description", "")),
        wheels=tuple(wheels[w] for w in order),
        shafts=tuple(shafts.values()),
        meshes=tuple(next(m for m in meshes.values() if m.driven == w) for w in order),
        journals=journals,
        bearings=tuple(bearings.values()),
        lubricant=lubricant,
        excitation=Excitation.of(excitation),
        model=ModelOptions.from_table(model),
        source=copy.deepcopy(table),
        resolved=resolved,
        base_dir=base_dir,
        driveline=driveline,
        casing=casing,
        listener=listener,
    )


def _check_sound(raw: Any, bearing_names: list[str], base_dir: Path | None,
                 problems: Problems) -> "Listener | None":
    """A ``[sound]`` table (MODEL.md §14) as a ``sound.Listener``, or None when absent."""
    if raw is None:
        return None
    from ..sound import check_listener

    if not isinstance(raw, dict):
        problems.append(("sound", f"got {raw!r}; expected a table (radiating_area_m2, "
                         "distance_m, ntf_file)"))
        return None
    try:
        listener = check_listener(raw)
    except InputError as err:
        problems.extend(err.problems)
        return None
    if listener.ntf_file is not None:
        file = Path(listener.ntf_file)
        if not file.is_absolute() and base_dir is not None:
            file = Path(base_dir) / file
        listener = replace(listener, ntf_file=str(file))
        from ..sound import check_ntf

        try:
            check_ntf(str(file), bearing_names)
        except InputError as err:
            problems.extend(err.problems)
            return None
    return listener


def _check_driveline(raw: Any,
                     problems: Problems) -> tuple[Driveline | None, dict[str, Any] | None]:
    """A ``[driveline]`` table: ``(Driveline or None, resolved table or None)``.

    ``kind = "input"`` (the default) is the paper's prescribed input shaft: the
    damper's keys are then not used, and saying them is an error.
    """
    if raw is None:
        return None, None
    checked = check_table(raw, DRIVELINE_FIELDS, "driveline", problems)
    if checked["kind"] == INPUT:
        for key in raw:
            if key != "kind":
                problems.append((f"driveline.{key}", "not used with kind = 'input' (the "
                                 "prescribed input shaft); set kind = 'damper'"))
        return None, None
    if any(v is None for v in checked.values()):
        return None, None
    return Driveline.from_table(checked), {k: (float(v) if k != "kind" else v)
                                           for k, v in checked.items()}


def _resolved_table(name: str, sections: dict[str, Entries], model: dict[str, Any],
                    lubricant: dict[str, Any], excitation: dict[str, Any]) -> dict[str, Any]:
    """The gearbox as a canonical table: every key checked, defaults written out.

    It is what a case id hashes (so an explicit default and an omitted one are
    the same case) and what the result files' metadata hold; it parses back
    into the same gearbox. Keys without a value (``None``: not given, no
    default) are left out; the description is not part of the model.
    """
    from ..lubricant import LUBRICANT_FIELDS
    from ..schema import REQUIRED

    def present(entry: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in entry.items() if v is not None}

    def number(field: "Field", value: Any) -> Any:  # 25 and 25.0 are the same value
        if field.kind is float:
            return float(value)
        return [float(v) for v in value] if field.kind is list else value

    lub = {k: number(f, lubricant[k]) for k, f in LUBRICANT_FIELDS.items() if k in lubricant}
    lub |= {k: f.default for k, f in LUBRICANT_FIELDS.items()
            if k not in lub and f.default is not None and f.default is not REQUIRED}
    return {"name": name,
            **{section: {key: present(entry) for key, entry in entries.items()}
               for section, entries in sections.items()},
            "lubricant": lub, "excitation": present(excitation), "model": present(model)}


def _complete(entry: dict[str, Any]) -> bool:
    return all(v is not None for k, v in entry.items() if k not in ("shaft", "inertia_kg_m2",
                                                                    "mass_kg", "normal_module_mm",
                                                                    "centre_distance_mm"))


def _build_shafts(entries: Entries, raw: Entries, problems: Problems) -> dict[str, Shaft]:
    shafts = {}
    for name, e in entries.items():
        path = f"shafts.{name}"
        if not _complete(e) or e["centre_distance_mm"] is None:  # reported already
            continue
        lateral = e["kind"] == "lateral"
        if lateral and e["mass_kg"] is None:
            if "mass_kg" in raw[name]:  # present but bad: already reported
                continue
            problems.append((f"{path}.mass_kg", "required for a lateral shaft; expected a "
                             "positive mass in kg"))
            continue
        shafts[name] = Shaft(name, lateral, math.radians(e["angle_deg"]),
                             e["centre_distance_mm"] * 1e-3, (e["mass_kg"] or 0.0))
    return shafts


def _build_wheels(entries: Entries, raw: Entries, shafts: dict[str, Shaft],
                  declared_shafts: Collection[str], problems: Problems) -> dict[str, Wheel]:
    wheels = {}
    inputs = [n for n, e in entries.items() if e["kind"] == "input"]
    if inputs != [INPUT]:
        problems.append(("bodies", f"exactly one body must be the input, named {INPUT!r} "
                         f"(kind = 'input'); found {inputs}"))
    for name, e in entries.items():
        path = f"bodies.{name}"
        if e["kind"] != "wheel":
            for key in ("shaft", "inertia_kg_m2"):
                if e[key] is not None:
                    problems.append((f"{path}.{key}", "not used for the input body"))
            continue
        if e["inertia_kg_m2"] is None and "inertia_kg_m2" not in raw[name]:
            problems.append((f"{path}.inertia_kg_m2", "required for a wheel; expected a "
                             "positive number in kg m^2"))
        if e["shaft"] is None and "shaft" not in raw[name]:
            problems.append((f"{path}.shaft", "required for a wheel; expected a shaft name"))
        elif e["shaft"] not in shafts:
            if e["shaft"] not in declared_shafts:
                problems.append((f"{path}.shaft", f"{e['shaft']!r} is not a defined shaft; "
                                 f"defined: {sorted(declared_shafts)}"))
        elif e["inertia_kg_m2"] is not None:
            wheels[name] = Wheel(name, e["shaft"], e["inertia_kg_m2"])
    if not wheels and not problems:
        problems.append(("bodies", "no loose wheel defined"))
    return wheels


def _body_centre(body: str, wheels: dict[str, Wheel], shafts: dict[str, Shaft]) -> np.ndarray:
    return np.zeros(2) if body == INPUT else shafts[wheels[body].shaft].centre


def _build_meshes(entries: Entries, wheels: dict[str, Wheel], declared_wheels: Collection[str],
                  shafts: dict[str, Shaft], problems: Problems) -> dict[str, Mesh]:
    meshes = {}
    for name, e in entries.items():
        path = f"meshes.{name}"
        if not _complete(e):
            continue
        ok = True
        if e["driver"] != INPUT and e["driver"] not in wheels:
            if e["driver"] not in declared_wheels:
                problems.append((f"{path}.driver", f"{e['driver']!r} is not the input or a "
                                 f"defined wheel; wheels: {sorted(declared_wheels)}"))
            ok = False
        if e["driven"] not in wheels:
            if e["driven"] not in declared_wheels:
                problems.append((f"{path}.driven", f"{e['driven']!r} is not a defined wheel; "
                                 f"wheels: {sorted(declared_wheels)}"))
            ok = False
        if not ok:
            continue
        if e["driver"] == e["driven"]:
            problems.append((f"{path}.driven", "a wheel cannot drive itself"))
            continue
        if abs(e["profile_shift_driver"] + e["profile_shift_driven"]) > 1e-12:
            problems.append((f"{path}.profile_shift_driven", "only profile shifts with "
                             "profile_shift_driver + profile_shift_driven = 0 are supported"))
            continue
        axes = np.linalg.norm(_body_centre(e["driven"], wheels, shafts)
                              - _body_centre(e["driver"], wheels, shafts))
        if axes < 1e-6:
            problems.append((f"{path}.driven", "driver and driven sit on the same axis"))
            continue
        beta = math.radians(e["helix_angle_deg"])
        z_sum = e["teeth_driver"] + e["teeth_driven"]
        module = 2.0 * axes * math.cos(beta) / z_sum
        if not MODULE_RANGE_MM[0] <= module * 1e3 <= MODULE_RANGE_MM[1]:
            problems.append((f"{path}.teeth_driven", f"the shafts' {axes * 1e3:.4g} mm centre "
                             f"distance and {z_sum} teeth give a normal module of "
                             f"{module * 1e3:.4g} mm; expected {MODULE_RANGE_MM[0]:g} to "
                             f"{MODULE_RANGE_MM[1]:g} mm"))
            continue
        for key, given in (("centre_distance_mm", e["centre_distance_mm"]),
                           ("normal_module_mm",
                            None if e["normal_module_mm"] is None
                            else e["normal_module_mm"] * z_sum / (2 * math.cos(beta)))):
            if given is not None and abs(given * 1e-3 - axes) > 1e-6:
                problems.append((f"{path}.{key}", f"gives a centre distance of {given:.4f} mm "
                                 f"but the shafts are {axes * 1e3:.4f} mm apart"))
                ok = False
        if not ok:
            continue
        geom = MeshGeometry(
            teeth_driver=e["teeth_driver"], teeth_driven=e["teeth_driven"],
            normal_module=module,
            normal_pressure_angle=math.radians(e["normal_pressure_angle_deg"]),
            helix_angle=beta, face_width=e["face_width_mm"] * 1e-3,
            backlash=e["backlash_um"] * 1e-6, addendum_coefficient=e["addendum_coefficient"],
            shift_driver=e["profile_shift_driver"], shift_driven=e["profile_shift_driven"],
            phase=e["phase_um"] * 1e-6,
        )
        if _check_geometry(geom, path, e, problems):
            meshes[name] = Mesh(name, e["driver"], e["driven"], geom)
    return meshes


def practical_min_shift(teeth: int, geom: MeshGeometry) -> float:
    """Smallest profile shift without harmful undercut (practical limit, 5/6 of z_min)."""
    z_min = 2.0 * geom.addendum_coefficient * math.cos(geom.helix_angle) / math.sin(
        geom.transverse_pressure_angle) ** 2
    return geom.addendum_coefficient * (1.0 - teeth / (5.0 / 6.0 * z_min))


def _check_geometry(geom: MeshGeometry, path: str, e: dict[str, Any], problems: Problems) -> bool:
    ok = True
    for who, teeth, shift in (("driver", geom.teeth_driver, geom.shift_driver),
                              ("driven", geom.teeth_driven, geom.shift_driven)):
        x_min = practical_min_shift(teeth, geom)
        if shift < x_min - 1e-12:
            problems.append((f"{path}.profile_shift_{who}", f"{teeth} teeth undercut beyond the "
                             f"practical limit; expected a profile shift >= {x_min:.3f}"))
            ok = False
    if not ok:
        return False
    if geom.xi_start <= 0.0 or geom.xi_end >= geom.loa_length:
        problems.append((f"{path}.addendum_coefficient", "tip radii interfere with the mating "
                         "root (active zone leaves the line of action between the base "
                         "tangent points); reduce the addendum or the profile shift"))
        return False
    total = geom.transverse_contact_ratio + geom.overlap_ratio
    if not 1.0 <= total <= MAX_CONTACT_RATIO:
        problems.append((f"{path}.face_width_mm", f"total contact ratio eps_alpha + eps_beta "
                         f"= {total:.4g}; expected 1 to {MAX_CONTACT_RATIO:g} (a wider face "
                         "only multiplies the tooth pairs in contact, and their cost)"))
        return False
    if e["backlash_um"] * 1e-6 >= geom.base_pitch * 0.5:
        problems.append((f"{path}.backlash_um", f"expected below half the base pitch "
                         f"({geom.base_pitch * 5e5:.0f} um)"))
        return False
    return True


def _build_journals(entries: Entries, wheels: dict[str, Wheel], declared_wheels: Collection[str],
                    problems: Problems) -> dict[str, Journal]:
    journals = {}
    for name, e in entries.items():
        if name not in wheels:
            if name not in declared_wheels:
                problems.append((f"journals.{name}", f"{name!r} is not a defined wheel; "
                                 f"wheels: {sorted(declared_wheels)}"))
            continue
        if _complete(e):
            journals[name] = Journal(name, e["radius_mm"] * 1e-3, e["length_mm"] * 1e-3,
                                     e["clearance_um"] * 1e-6, e["extra_drag_torque_n_m"],
                                     e["extra_drag_n_m_s"])
    for name in wheels:
        if name not in entries:
            problems.append((f"journals.{name}", "missing; every wheel needs a journal "
                             "(radius_mm, length_mm, clearance_um)"))
    return journals


def _build_bearings(entries: Entries, shafts: dict[str, Shaft], declared_shafts: Collection[str],
                    problems: Problems) -> dict[str, Bearing]:
    bearings = {}
    for name, e in entries.items():
        path = f"bearings.{name}"
        if not _complete(e):
            continue
        shaft = shafts.get(e["shaft"])
        if shaft is None:
            if e["shaft"] not in declared_shafts:
                problems.append((f"{path}.shaft", f"{e['shaft']!r} is not a defined shaft"))
            continue
        if not shaft.lateral:
            problems.append((f"{path}.shaft", f"{e['shaft']!r} is fixed; bearings belong to "
                             "lateral shafts"))
            continue
        bearings[name] = Bearing(name, e["shaft"], e["roller_length_mm"], e["rollers"],
                                 math.radians(e["contact_angle_deg"]),
                                 e["radial_clearance_um"] * 1e-6, e["damping_n_s_m"])
    for shaft in shafts.values():
        if shaft.lateral and not any(e["shaft"] == shaft.name for e in entries.values()):
            problems.append((f"shafts.{shaft.name}", "a lateral shaft needs at least one "
                             "bearing"))
    return bearings


def _driver_order(meshes: dict[str, Mesh], raw_meshes: Entries, wheels: dict[str, Wheel],
                  problems: Problems) -> list[str]:
    """Wheels ordered so that every driver comes before what it drives.

    The count of driving meshes uses every declared mesh, valid or not, so a
    rejected mesh does not also make its wheel 'driven by none'.
    """
    driven_by: dict[str, Any] = {}
    for name, entry in raw_meshes.items():
        if isinstance(entry, dict) and isinstance(entry.get("driven"), str):
            driven_by.setdefault(entry["driven"], []).append(name)
    for wheel in wheels:
        names = driven_by.get(wheel, [])
        if len(names) != 1:
            problems.append((f"bodies.{wheel}", f"a loose wheel must be driven by exactly one "
                             f"mesh; driven by {len(names)} ({', '.join(names) or 'none'})"))
    if problems:
        return []
    driver_of = {m.driven: m.driver for m in meshes.values()}
    order: list[str] = []
    for wheel in wheels:
        chain: list[str] = []
        body = wheel
        while body != INPUT and body not in order:
            if body in chain:
                problems.append(("meshes", f"driver cycle: {' -> '.join(chain + [body])}"))
                return []
            chain.append(body)
            body = driver_of[body]
        order.extend(reversed(chain))
    return order
