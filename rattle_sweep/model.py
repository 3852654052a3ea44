"""One case: a gearbox with its overrides and solver settings, packed for the kernel.

``resolve_case`` turns a gearbox (name, path or table) and keyword overrides
into a :class:`Case` whose ``parameters`` dict is the case's full, canonical
description (it is what the case id hashes and what the Parquet metadata
holds). ``pack`` builds the kernel's :class:`~rattle_sweep.kernels.newmark.Params`.
"""

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .budget import check_case
from .errors import InputError
from .excitation import IDLE_RPM, HarmonicSeries, build_series
from .gearbox import INPUT, Gearbox, deep_merge, load_gearbox, parse_gearbox, read_gearbox_table
from .gearbox.schema import JOURNAL_FIELDS, MESH_FIELDS
from .kernels.layout import DRIVELINE_PARAMS
from .kernels.newmark import Params
from .lubricant import LUBRICANT_FIELDS
from .reference import DEFAULT_TEMPERATURE_C
from .schema import check_value

if TYPE_CHECKING:
    from .budget import Budget
    from .gearbox.records import Mesh

# Bump when the physics or a stored output changes: it is part of every case id, so a rerun
# never mixes older results in. 2: load-based impacts and the flank loads (MODEL.md v4 §13),
# settling judged on every DOF. 3: damper stage changes located inside the step.
MODEL_VERSION = 3
MIN_STORE_RATE_HZ = 48_000.0
STORE_INTERVAL_S = 20e-6  # stored samples every 20 µs (50 kHz) whatever the step
MAX_DT_US = 20.0  # validity bound of the fixed step (docs/numerics.md)
MIN_DT_US = 0.01  # below it the time's rounding error outgrows the step's error


@dataclass(frozen=True)
class Solver:
    """Solver settings (MODEL.md §7). Times in s, the step in µs."""

    dt_us: float = 2.0  # convergence study: docs/numerics.md
    beta: float = 1.0 / 6.0
    gamma: float = 0.5
    tolerance: float = 1e-6
    max_iterations: int = 20
    settle_s: float = 0.6
    duration_s: float = 1.2
    # 0: the paper's fixed step. > 0: a step whose predictor-corrector film change
    # exceeds this fraction of the thinnest loaded film is redone in halves, down to
    # dt / 2^MAX_HALVINGS (docs/numerics.md, "Step control").
    step_error_tol: float = 0.0

    def replaced(self, **settings: float | int | None) -> "Solver":
        """A copy with the given settings; ``None`` leaves a setting as it is."""
        given = {k: v for k, v in settings.items() if v is not None}
        return Solver(**{**self.__dict__, **given})

    def check(self) -> "Solver":
        """Raise InputError naming every out-of-range setting."""
        problems: list[tuple[str, str]] = []
        checks = (
            ("dt_us", MIN_DT_US <= self.dt_us <= MAX_DT_US, f"expected a step in "
             f"[{MIN_DT_US:g}, {MAX_DT_US:g}] µs (the integrator's validity bound, "
             "docs/numerics.md)"),
            ("beta", 0.0 < self.beta <= 0.5, "expected Newmark beta in (0, 0.5]"),
            ("gamma", 0.5 <= self.gamma <= 1.0, "expected Newmark gamma in [0.5, 1]"),
            ("tolerance", 0.0 < self.tolerance < 1e-2, "expected a relative tolerance in (0, "
             "0.01)"),
            ("max_iterations", 1 <= self.max_iterations <= 1000, "expected 1 to 1000"),
            ("settle_s", 0.6 <= self.settle_s <= 60.0, "expected 0.6 to 60 s (at least 8 crank "
             "revolutions at 800 rpm are discarded)"),
            ("duration_s", 0.05 <= self.duration_s <= 600.0, "expected 0.05 to 600 s"),
            ("step_error_tol", 0.0 <= self.step_error_tol <= 0.1, "expected 0 (fixed step) or "
             "a relative film error per step in (0, 0.1]"),
        )
        for name, ok, msg in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                problems.append((name, f"got {value!r}; {msg}"))
        if problems:
            raise InputError(problems)
        return self


def steps_for(solver: Solver, idle_rpm: float) -> tuple[float, int, int, int]:
    """``(dt, n_settle, n_window, block)`` in steps (the window: whole revolutions)."""
    dt = solver.dt_us * 1e-6
    # Samples every STORE_INTERVAL_S whatever the step, so runs at different dt
    # line up; never slower than MIN_STORE_RATE_HZ.
    block = max(1, round(STORE_INTERVAL_S / dt))
    if block * dt > 1.0 / MIN_STORE_RATE_HZ:
        block = max(1, int(math.floor(1.0 / (MIN_STORE_RATE_HZ * dt))))
    rev = 60.0 / idle_rpm
    revs = max(1, round(solver.duration_s / rev))
    n_settle = int(math.ceil(solver.settle_s / dt / block)) * block
    n_window = int(round(revs * rev / dt / block)) * block
    return dt, n_settle, n_window, block


@dataclass(frozen=True)
class Case:
    """A fully resolved case."""

    gearbox: Gearbox
    temperature_c: float
    viscosity_pa_s: float
    idle_rpm: float
    solver: Solver
    parameters: dict[str, Any]  # canonical description, hashed into case_id
    swept: dict[str, float]  # the overridden values, with units in the names
    series: HarmonicSeries = field(repr=False, compare=False)  # the input motion, built once

    @property
    def case_id(self) -> str:
        """Content hash of the parameters, the model and the code version (16 hex digits).

        The code version is in it too, so that a release that changes metrics or
        spectra without touching the physics does not resume onto stale rows.
        """
        from . import __version__

        text = json.dumps({"model_version": MODEL_VERSION, "code_version": __version__,
                           **self.parameters}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# Overrides of resolve_case, checked by the same schema as the gearbox file's keys.
OVERRIDE_FIELDS = {"journal_clearance_um": JOURNAL_FIELDS["clearance_um"],
                   "backlash_um": MESH_FIELDS["backlash_um"], "idle_rpm": IDLE_RPM,
                   "viscosity_pa_s": LUBRICANT_FIELDS["viscosity_pa_s"]}


def _check_number(name: str, value: object) -> Any:
    """A checked override (None when not given); InputError naming it if bad."""
    if value is None:
        return None
    problems: list[tuple[str, str]] = []
    checked = check_value(OVERRIDE_FIELDS[name], value, name, problems)
    if problems:
        raise InputError(problems)
    return checked


def resolve_case(gearbox: str | Path | dict[str, Any] = "pair", *,
                 temperature_c: float | None = None, viscosity_pa_s: float | None = None,
                 journal_clearance_um: float | None = None, backlash_um: float | None = None,
                 idle_rpm: float | None = None, journal: str | None = None,
                 mesh: str | None = None, solver: Solver | None = None,
                 gearbox_overrides: Mapping[str, Any] | None = None,
                 gearbox_name: str | None = None,
                 field_values: Mapping[str, float] | None = None,
                 budget: "Budget | None" = None) -> Case:
    """Resolve a gearbox (name, path or table) and overrides into a :class:`Case`.

    ``journal`` / ``mesh`` restrict the clearance / backlash override to one
    journal or mesh (default: all). ``temperature_c`` defaults to 39.4 °C.
    ``field_values`` sets gearbox fields by dotted path (``{"meshes.5th.backlash_um":
    90.0}``, :mod:`rattle_sweep.fields`), after the named overrides: merged into
    the table and checked by ``parse_gearbox`` like a file. The case must resolve
    its fastest line and fit ``budget`` (:func:`rattle_sweep.budget.check_case`),
    or InputError.
    """
    solver = (solver or Solver()).check()
    if isinstance(gearbox, dict):
        table, base_dir = gearbox, None
    else:
        table, base_dir = read_gearbox_table(str(gearbox))
    table = deep_merge(table, gearbox_overrides or {})
    swept: dict[str, float] = {}
    for option, name, section in (("journal", journal, "journals"), ("mesh", mesh, "meshes")):
        known = sorted(table.get(section, {}))
        if name is not None and name not in known:
            raise InputError((option, f"{name!r} is not in this gearbox's {section}; "
                              f"accepted: {', '.join(repr(n) for n in known)}"))
    jc = _check_number("journal_clearance_um", journal_clearance_um)
    if jc is not None:
        names = [journal] if journal else list(table.get("journals", {}))
        table = deep_merge(table, {"journals": {n: {"clearance_um": jc} for n in names}})
        swept["journal_clearance_um"] = jc
    bl = _check_number("backlash_um", backlash_um)
    if bl is not None:
        names = [mesh] if mesh else list(table.get("meshes", {}))
        table = deep_merge(table, {"meshes": {n: {"backlash_um": bl} for n in names}})
        swept["backlash_um"] = bl
    rpm = _check_number("idle_rpm", idle_rpm)
    if rpm is not None:
        if table.get("excitation", {}).get("kind") == "measured":  # MODEL.md §2
            raise InputError(("idle_rpm", "a measured excitation record is one idle speed; "
                              "it cannot be overridden or swept"))
        table = deep_merge(table, {"excitation": {"idle_rpm": rpm}})
        swept["idle_rpm"] = rpm
    if field_values:
        from .fields import overrides

        table = deep_merge(table, overrides(table, field_values))
        swept.update(field_values)
    gb = parse_gearbox(table, base_dir)
    if gearbox_name:
        gb = Gearbox(**{**gb.__dict__, "name": gearbox_name,
                        "resolved": {**gb.resolved, "name": gearbox_name}})
    temp = DEFAULT_TEMPERATURE_C if temperature_c is None else temperature_c
    gb.lubricant.check_temperature(temp, "temperature_c")  # also rejects NaN, inf, non-numbers
    temp = float(temp)
    if temperature_c is not None:
        swept["temperature_c"] = temp
    eta = _check_number("viscosity_pa_s", viscosity_pa_s)
    if eta is None:
        eta = gb.lubricant.viscosity_pa_s(temp)
    else:
        swept["viscosity_pa_s"] = eta
    # The periodic series first: its mean speed sets the window, which the
    # cycle-to-cycle variability's period must cover.
    series = build_series(gb.excitation.replaced(cycle_cov=0.0), None)
    rpm_eff = series.mean_speed * 60.0 / (2.0 * math.pi)
    if gb.excitation.cycle_cov > 0.0:
        dt, n_settle, n_window, _ = steps_for(solver, rpm_eff)
        series = build_series(gb.excitation, None, (n_settle + n_window) * dt)
    parameters = {
        "gearbox": gb.resolved,
        "temperature_c": round(temp, 9),
        "viscosity_pa_s": float(f"{eta:.12g}"),
        # The fixed step (step_error_tol 0) is left out: case ids from before the
        # option existed stay the same.
        "solver": dict(sorted((k, v) for k, v in solver.__dict__.items()
                              if not (k == "step_error_tol" and v == 0.0))),
    }
    if gb.excitation.kind == "measured":
        assert gb.excitation.file is not None  # a measured record names its file
        parameters["excitation_file_sha256"] = _file_hash(gb.excitation.file)
    if gb.casing is not None and gb.casing.file:  # a measured FRF: its content, not its name
        parameters["casing_file_sha256"] = gb.casing.sha256 or _file_hash(gb.casing.file)
    if gb.listener is not None and gb.listener.ntf_file:  # §14: its content
        parameters["ntf_file_sha256"] = _file_hash(gb.listener.ntf_file)
    case = Case(gb, temp, eta, rpm_eff, solver, parameters, swept, series)
    check_case(case, budget)
    return case


def _file_hash(path: str | Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def kinematic_ratios(gb: Gearbox) -> tuple[dict[str, float], dict[str, float]]:
    """``κ_i`` with ``φ_i,kin = κ_i φ_in``, and each body's rotation sense (+1 = CCW)."""
    kappa = {INPUT: 1.0}
    sense = {INPUT: 1.0}
    for mesh in gb.meshes:  # driver-first order
        g = mesh.geometry
        kappa[mesh.driven] = kappa[mesh.driver] * g.base_radius_driver / g.base_radius_driven
        sense[mesh.driven] = -sense[mesh.driver]
    return kappa, sense


def loa_vectors(gb: Gearbox, mesh: "Mesh",
                sense: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Drive and coast LOA unit vectors (force on the driven wheel), MODEL.md §6."""
    g = mesh.geometry
    e_c = gb.wheel_shaft_centre(mesh.driven) - gb.wheel_shaft_centre(mesh.driver)
    e_c = e_c / np.linalg.norm(e_c)
    e_perp = np.array([-e_c[1], e_c[0]])
    s = sense[mesh.driver]
    sa, ca = math.sin(g.transverse_pressure_angle), math.cos(g.transverse_pressure_angle)
    return sa * e_c + s * ca * e_perp, sa * e_c - s * ca * e_perp


def lateral_dofs(gb: Gearbox) -> tuple[dict[str, int], list[Any]]:
    """Map lateral shaft name -> first DOF index (after the wheel DOFs)."""
    nw = len(gb.wheels)
    lateral = [s for s in gb.shafts if s.lateral]
    return {s.name: nw + 2 * k for k, s in enumerate(lateral)}, lateral


def pack(case: Case) -> Params:
    """Build the kernel :class:`Params` of a case (all SI float64)."""
    gb = case.gearbox
    series = case.series
    wheel_index = {w.name: i for i, w in enumerate(gb.wheels)}
    kappa, sense = kinematic_ratios(gb)
    dofs, lateral = lateral_dofs(gb)

    def dof_of(body: str) -> int:
        if body == INPUT:
            return -1
        return dofs.get(gb.wheel(body).shaft, -1)

    meshes = gb.meshes
    geoms = [m.geometry for m in meshes]
    vectors = [loa_vectors(gb, m, sense) for m in meshes]
    journals = [gb.journals[w.name] for w in gb.wheels]
    f = np.array
    base_pitch = f([g.base_pitch for g in geoms], float)
    # the input shaft's DOF comes after the lateral DOFs (MODEL.md §2 driveline)
    input_dof = len(gb.wheels) + 2 * len(lateral) if gb.driveline is not None else -1
    return Params(
        inertia=f([w.inertia for w in gb.wheels], float),
        kin_ratio=f([kappa[w.name] for w in gb.wheels], float),
        petrov=f([j.radius**3 * j.length / j.clearance for j in journals], float),
        extra_t0=f([j.extra_torque for j in journals], float),
        extra_c1=f([j.extra_viscous for j in journals], float),
        driver=f([wheel_index.get(m.driver, -1) for m in meshes], np.int64),
        driven=f([wheel_index[m.driven] for m in meshes], np.int64),
        r_bp=f([g.base_radius_driver for g in geoms], float),
        r_bw=f([g.base_radius_driven for g in geoms], float),
        cos_bb=f([math.cos(g.base_helix_angle) for g in geoms], float),
        half_backlash=f([g.backlash / 2.0 for g in geoms], float),
        base_pitch=base_pitch,
        inv_base_pitch=1.0 / base_pitch,
        phase=f([g.phase for g in geoms], float),
        coast_shift=f([g.coast_phase - g.lead for g in geoms], float),
        table=np.ascontiguousarray(np.stack([g.table() for g in geoms])),
        n_drive=f([v[0] for v in vectors], float).reshape(len(meshes), 2),
        n_coast=f([v[1] for v in vectors], float).reshape(len(meshes), 2),
        driver_dof=f([dof_of(m.driver) for m in meshes], np.int64),
        driven_dof=f([dof_of(m.driven) for m in meshes], np.int64),
        r_eq_pitch=f([g.r_eq_pitch for g in geoms], float),
        mass=f([s.mass for s in lateral], float),
        frame=f([s.frame for s in lateral], float).reshape(len(lateral), 2, 2),
        bearing_dof=f([dofs[b.shaft] for b in gb.bearings], np.int64),
        bearing_k=f([b.stiffness for b in gb.bearings], float),
        bearing_gap=f([b.clearance for b in gb.bearings], float),
        bearing_c=f([b.damping for b in gb.bearings], float),
        mean_speed=float(series.mean_speed),
        exc_omega=np.asarray(series.omega, float),
        exc_accel=np.asarray(series.accel, float),
        exc_phase=np.asarray(series.phase, float),
        exc_offset=series.phi_offset,
        eta=float(case.viscosity_pa_s),
        both_flanks=gb.model.far_flank == "both",
        signed_friction=gb.model.friction == "signed",
        driver_reaction=gb.model.driver_friction_reaction,
        pv_coeff=gb.model.pressure_viscosity_per_pa,
        input_dof=input_dof,
        driveline=(gb.driveline.params if gb.driveline is not None
                   else np.zeros(len(DRIVELINE_PARAMS))),
        input_slot=max(input_dof, 0),
        input_on=1.0 if input_dof >= 0 else 0.0,
    )


__all__ = ["Case", "Solver", "resolve_case", "pack", "load_gearbox", "MODEL_VERSION"]
