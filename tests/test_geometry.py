"""Mesh geometry and the tabulated line integrals against independent computations.

MODEL.md §3 defines the geometry of a mesh and the integrals along its contact
lines that the kernel interpolates; §10 and the paper's Table 1 fix the built-in
transaxle's meshing frequencies. Everything here is recomputed from the basic
inputs of the gearbox files (teeth, shaft positions, angles, addendum, profile
shifts, face width) with textbook formulas and a line loop written out
separately from ``MeshGeometry.line_integrals``:

(a) the transverse contact ratio against the textbook formula;
(b) the mean total contact-line length over one base pitch against
    ``b ε_α / cos β_b`` (helical) and ``b ε_α`` (spur);
(c) every tabulated integral against a direct high-order Gauss-Legendre
    integration along each contact line, and the error of the kernel's linear
    interpolation between table nodes;
(d) Table 1's meshing frequencies at 800 rpm, the reverse module and centre
    distance;
(e) why the integrals are not sampled: a one-point (midpoint) rule per line is
    far off on friction.
"""

import dataclasses
import functools
import math
import tomllib
from importlib import resources

import numpy as np
import pytest

from rattle_sweep.gearbox import load_gearbox
from rattle_sweep.geometry import COLUMNS, TABLE_SIZE
from rattle_sweep.metrics import mesh_frequency_hz
from rattle_sweep.model import resolve_case

TRANSAXLE = load_gearbox("transaxle")
PAIR = load_gearbox("pair")
BUILTIN_MESHES = [("transaxle", m) for m in TRANSAXLE.meshes] + [("pair", m) for m in
                                                                  PAIR.meshes]
MESH_IDS = [f"{gb}-{m.name}" for gb, m in BUILTIN_MESHES]
COL = {name: k for k, name in enumerate(COLUMNS)}
REFERENCE_POINTS = 40  # Gauss-Legendre points per part of a line in the reference


def raw_table(name):
    """The built-in gearbox file as plain TOML data (not through the parser)."""
    text = resources.files("rattle_sweep.gearboxes").joinpath(f"{name}.toml").read_text()
    return tomllib.loads(text)


def axis_position(table, body):
    """Axis of a body in the transverse plane [m], from the raw TOML."""
    if body == "input":
        return np.zeros(2)
    shaft = table["shafts"][table["bodies"][body]["shaft"]]
    angle = math.radians(shaft["angle_deg"])
    return shaft["centre_distance_mm"] * 1e-3 * np.array([math.cos(angle), math.sin(angle)])


def textbook(table, mesh_name):
    """Textbook geometry of one mesh from the raw TOML (ISO 21771 / Niemann notation)."""
    e = table["meshes"][mesh_name]
    z1, z2 = e["teeth_driver"], e["teeth_driven"]
    a = float(np.linalg.norm(axis_position(table, e["driven"])
                             - axis_position(table, e["driver"])))
    beta = math.radians(e.get("helix_angle_deg", 0.0))
    alpha_n = math.radians(e.get("normal_pressure_angle_deg", 20.0))
    ha = e.get("addendum_coefficient", 1.0)
    x1, x2 = e.get("profile_shift_driver", 0.0), e.get("profile_shift_driven", 0.0)
    m_n = 2.0 * a * math.cos(beta) / (z1 + z2)  # module from the centre distance
    m_t = m_n / math.cos(beta)
    alpha_t = math.atan(math.tan(alpha_n) / math.cos(beta))
    d1, d2 = z1 * m_t, z2 * m_t
    db1, db2 = d1 * math.cos(alpha_t), d2 * math.cos(alpha_t)
    da1, da2 = d1 + 2 * (ha + x1) * m_n, d2 + 2 * (ha + x2) * m_n
    # x1 + x2 = 0: the operating pressure angle is alpha_t and a is the reference a.
    eps_alpha = (0.5 * math.sqrt(da1**2 - db1**2) + 0.5 * math.sqrt(da2**2 - db2**2)
                 - a * math.sin(alpha_t)) / (math.pi * m_t * math.cos(alpha_t))
    eps_beta = e["face_width_mm"] * 1e-3 * math.sin(beta) / (math.pi * m_n)
    return {"a": a, "m_n": m_n, "eps_alpha": eps_alpha, "eps_beta": eps_beta}


# --------------------------------------------------------------------- (a) contact ratio
@pytest.mark.parametrize(("gearbox", "mesh"), BUILTIN_MESHES, ids=MESH_IDS)
def test_contact_ratios_match_textbook_formula(gearbox, mesh):
    ref = textbook(raw_table(gearbox), mesh.name)
    g = mesh.geometry
    # Same closed formulas evaluated two ways: only round-off separates them.
    assert g.normal_module == pytest.approx(ref["m_n"], rel=1e-12)
    assert g.centre_distance == pytest.approx(ref["a"], rel=1e-12)
    assert g.transverse_contact_ratio == pytest.approx(ref["eps_alpha"], rel=1e-12)
    assert g.overlap_ratio == pytest.approx(ref["eps_beta"], rel=1e-12)
    # Plausible automotive helical gears: 1.2 < eps_alpha < 1.8, total contact ratio > 2.
    assert 1.2 < ref["eps_alpha"] < 1.8
    assert ref["eps_alpha"] + ref["eps_beta"] > 2.0


# -------------------------------------------------------- (b) mean contact-line length
@pytest.mark.parametrize(("gearbox", "mesh"), BUILTIN_MESHES, ids=MESH_IDS)
def test_mean_contact_length_helical(gearbox, mesh):
    """Mean of ``L(o)`` over one base pitch is ``b ε_α / cos β_b``.

    ``L(o) = Σ_j f(o + j p_bt)`` with ``f(u)`` the length of the line starting at
    ``ξ_s + u`` inside the active rectangle. The exact mean is
    ``(1/p_bt) ∫ f du = (1/p_bt) ∫_0^b (ξ_e − ξ_s) dz / cos β_b = b ε_α / cos β_b``.
    The table's mean over its ``N`` nodes ``o_k = k h`` is ``(h/p_bt) Σ_m f(m h)``,
    the trapezoidal rule of ``∫ f`` (``f`` has compact support). ``f`` is
    continuous and piecewise linear with four kinks, each a slope change of
    ``1 / sin β_b``, and the trapezoidal rule errs by at most ``|Δslope| h²/8``
    per kink, so ``|mean/exact − 1| ≤ h² / (2 tan β_b b (ξ_e − ξ_s))``: about
    8e-8 here (Gauss-Legendre is exact for the constant integrand). The bound is
    rigorous, and a wrong length (a missing ``1/cos β_b``, a lost line) is off
    by percent.
    """
    g = mesh.geometry
    length = g.table()[:, COL["length"]]
    h = g.base_pitch / length.size
    exact = g.face_width * g.transverse_contact_ratio / math.cos(g.base_helix_angle)
    bound = h**2 / (2.0 * math.tan(g.base_helix_angle) * g.face_width
                    * (g.xi_end - g.xi_start))
    assert bound < 1e-7
    assert abs(length.mean() / exact - 1.0) <= bound + 1e-13


@pytest.mark.parametrize(("gearbox", "mesh"), BUILTIN_MESHES, ids=MESH_IDS)
def test_mean_contact_length_spur(gearbox, mesh):
    """Spur variant: ``L(o) = b × (number of pairs in the active zone)``.

    The nodes of all pairs, ``k h + j p_bt`` with ``p_bt = N h``, are the lattice
    ``m h``: exactly ``floor((ξ_e − ξ_s)/h) + 1`` of them fall in the closed
    active zone, so the mean is ``b (floor(D/h) + 1) / N`` and differs from
    ``b ε_α`` by less than one node, ``b / N``.
    """
    g = dataclasses.replace(mesh.geometry, helix_angle=0.0)
    assert g.base_helix_angle == 0.0 and g.overlap_ratio == 0.0
    length = g.table()[:, COL["length"]]
    n = length.size
    h = g.base_pitch / n
    assert set(np.round(length / g.face_width, 12)) <= {1.0, 2.0}  # one or two pairs
    assert abs(length.mean() - g.face_width * g.transverse_contact_ratio) <= g.face_width / n
    pairs = math.floor((g.xi_end - g.xi_start) / h) + 1
    assert length.mean() * n / g.face_width == pytest.approx(pairs, abs=1e-9)


# ------------------------------------------------- (c) integrals against a line loop
def reference_integrals(g, offsets, points=REFERENCE_POINTS, rule="gauss"):
    """The ten table columns at ``offsets``, by an explicit loop over contact lines.

    Lines ``ξ = ξ_s + o + j p_bt + z tan β_b``, ``z ∈ [0, b]``, clipped to
    ``[ξ_s, ξ_e]``, ``dl = dz / cos β_b``; each inside part is split at ``ξ_P``
    for the friction columns. ``rule = "midpoint"`` samples each inside part
    once at its middle (no split), the shortcut MODEL.md §3 warns against.
    """
    t = math.tan(g.base_helix_angle)
    cos_b = math.cos(g.base_helix_angle)
    b, xs, xe, xp = g.face_width, g.xi_start, g.xi_end, g.xi_pitch
    gl = g.loa_length  # ρ_p + ρ_w
    nodes, weights = np.polynomial.legendre.leggauss(points)
    out = np.zeros((len(offsets), len(COLUMNS)))

    def add(row, z_a, z_b, x0, part):
        if z_b <= z_a:
            return
        if rule == "midpoint":
            z = np.array([0.5 * (z_a + z_b)])
            w = np.array([z_b - z_a]) / cos_b
        else:
            z = 0.5 * (z_a + z_b) + 0.5 * (z_b - z_a) * nodes
            w = 0.5 * (z_b - z_a) * weights / cos_b
        xi = x0 + z * t
        rho_p, rho_w = xi, gl - xi
        r_eq = rho_p * rho_w / (gl * cos_b)
        sq = np.sqrt(r_eq)
        row[COL["length"]] += w.sum()
        row[COL["s_rp"]] += w @ (r_eq * rho_p)
        row[COL["s_rw"]] += w @ (r_eq * rho_w)
        row[COL["s_r32"]] += w @ (r_eq * sq)
        if part is None:  # midpoint rule: classify by where the sample sits
            part = "lo" if xi[0] < xp else "hi"
        row[COL[f"a_{part}"]] += w @ (sq * rho_w * rho_p)
        row[COL[f"b_{part}"]] += w @ (sq * rho_w**2)
        row[COL[f"c_{part}"]] += w @ (sq * rho_p**2)

    for k, o in enumerate(offsets):
        row = out[k]
        j = math.floor(-(o + b * t) / g.base_pitch) - 1  # a line ending before ξ_s
        while True:
            x0 = xs + o + j * g.base_pitch  # ξ at z = 0
            j += 1
            if x0 > xe:
                break
            if t == 0.0:
                z_a, z_b = (0.0, b) if xs <= x0 <= xe else (0.0, 0.0)
                z_p = z_b if x0 < xp else z_a
            else:
                z_a, z_b = max(0.0, (xs - x0) / t), min(b, (xe - x0) / t)
                z_p = min(max((xp - x0) / t, z_a), z_b)
            if rule == "midpoint":
                add(row, z_a, z_b, x0, None)
            else:
                add(row, z_a, z_p, x0, "lo")
                add(row, z_p, z_b, x0, "hi")
    return out


def friction_combination(cols, g):
    """``∫ |u_s| √r_eq ρ_w`` at kinematic speeds (ω_p = 1 rad/s), MODEL.md §3."""
    om_p, om_w = 1.0, g.base_radius_driver / g.base_radius_driven
    return ((om_w * cols[:, COL["b_lo"]] - om_p * cols[:, COL["a_lo"]])
            + (om_p * cols[:, COL["a_hi"]] - om_w * cols[:, COL["b_hi"]]))


def test_reference_loop_converged():
    """The reference itself: 40 and 80 points per part agree to round-off."""
    g = TRANSAXLE.meshes[0].geometry  # 1st: the nearest singularity (ξ = 0) of √r_eq
    offsets = np.linspace(0.0, g.base_pitch, 37, endpoint=False)
    r40 = reference_integrals(g, offsets, 40)
    r80 = reference_integrals(g, offsets, 80)
    np.testing.assert_allclose(r40, r80, rtol=0, atol=1e-14 * np.abs(r80).max())


@pytest.mark.parametrize(("gearbox", "mesh"), BUILTIN_MESHES, ids=MESH_IDS)
def test_table_matches_direct_integration(gearbox, mesh):
    """Every column at every table node to 1e-9 of the column's largest value.

    Relative to the column's scale rather than element-wise, because the lo/hi
    friction columns pass through zero where a line just reaches ``ξ_P``.
    The table's 8-point Gauss-Legendre meets this with orders to spare.
    """
    g = mesh.geometry
    table = g.table()
    offsets = np.arange(table.shape[0]) * (g.base_pitch / table.shape[0])
    ref = reference_integrals(g, offsets)
    scale = np.abs(ref).max(axis=0)
    assert np.all(scale > 0)
    err = np.abs(table - ref) / scale
    worst = {COLUMNS[c]: float(err[:, c].max()) for c in range(len(COLUMNS))}
    assert max(worst.values()) < 1e-9, worst


SPUR_CASES = [(gb, m) for gb, m in BUILTIN_MESHES if (gb, m.name) in (("transaxle", "1st"),
                                                                        ("pair", "5th"))]


@pytest.mark.parametrize(("gearbox", "mesh"), SPUR_CASES, ids=["1st", "pair-5th"])
def test_spur_table_matches_direct_integration(gearbox, mesh):
    """The spur branch of the table (whole line at one ξ) against the same loop."""
    g = dataclasses.replace(mesh.geometry, helix_angle=0.0)
    table = g.table(512)
    offsets = np.arange(512) * (g.base_pitch / 512)
    ref = reference_integrals(g, offsets)
    err = np.abs(table - ref) / np.abs(ref).max(axis=0)
    assert err.max() < 1e-9


@functools.cache
def interpolation_error(g, fractions=(0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)):
    """Worst error of the kernel's linear interpolation between table nodes.

    Per column, relative to the column's largest value, over several points in
    every cell; also for the friction combination. Returns (columns, friction).
    """
    table = g.table()
    n = table.shape[0]
    h = g.base_pitch / n
    nodes = np.arange(n) * h
    scale = np.abs(table).max(axis=0)
    fric_scale = np.abs(friction_combination(table, g)).max()
    worst = np.zeros(len(COLUMNS))
    worst_fric = 0.0
    for f in fractions:
        exact = g.line_integrals(nodes + f * h)
        interp = (1.0 - f) * table + f * np.roll(table, -1, axis=0)
        worst = np.maximum(worst, np.abs(interp - exact).max(axis=0) / scale)
        worst_fric = max(worst_fric, np.abs(friction_combination(interp, g)
                                            - friction_combination(exact, g)).max()
                         / fric_scale)
    return worst, worst_fric


@pytest.mark.parametrize(("gearbox", "mesh"), BUILTIN_MESHES, ids=MESH_IDS)
def test_interpolation_error_quantified(gearbox, mesh):
    """Quantify the linear-interpolation error between nodes (first order in h).

    The columns are smooth in the offset except at kinks, where a line's end
    crosses a corner of the active rectangle or the pitch point. Away from kinks
    linear interpolation errs by O(h²) (~1e-8); at a kink of slope change Δs
    the error reaches Δs h / 4, O(h) — with N = 2048 that was 1e-4 to 2.3e-4 of
    the column's scale on the built-ins (measured), so the tables have 8192 nodes.
    """
    assert TABLE_SIZE >= 8192
    worst, worst_fric = interpolation_error(mesh.geometry)
    assert worst.max() < 1e-4, dict(zip(COLUMNS, worst, strict=True))
    assert worst_fric < 1e-4


def test_interpolation_error_below_1e4_for_helical_builtins():
    worst = {f"{gb}-{m.name}": interpolation_error(m.geometry)[0].max()
             for gb, m in BUILTIN_MESHES}
    assert max(worst.values()) < 1e-4, worst


def test_interpolation_error_is_first_order_at_kinks():
    """Doubling the nodes halves the worst error: it comes from kinks, not curvature."""
    g = TRANSAXLE.meshes[-1].geometry  # R, the worst of the built-ins
    errors = []
    for n in (1024, 2048, 4096):
        table = g.table(n)
        h = g.base_pitch / n
        nodes = np.arange(n) * h
        e = 0.0
        for f in (0.25, 0.5, 0.75):
            interp = (1.0 - f) * table + f * np.roll(table, -1, axis=0)
            exact = g.line_integrals(nodes + f * h)
            e = max(e, (np.abs(interp - exact).max(axis=0) / np.abs(table).max(axis=0)).max())
        errors.append(e)
    assert 1.4 < errors[0] / errors[1] < 2.9
    assert 1.4 < errors[1] / errors[2] < 2.9


# ------------------------------------------------------ (d) Table 1, reverse geometry
TABLE_1_HZ = {"1st": 173.33, "2nd": 293.33, "3rd": 386.67, "4th": 506.67, "5th": 466.67,
              "6th": 506.67, "R": 108.33}


def test_table_1_mesh_frequencies():
    case = resolve_case("transaxle")
    assert case.idle_rpm == pytest.approx(800.0, rel=1e-12)
    freqs = {m.name: mesh_frequency_hz(case, m) for m in case.gearbox.meshes}
    assert set(freqs) == set(TABLE_1_HZ)
    for name, hz in TABLE_1_HZ.items():
        assert round(freqs[name], 2) == pytest.approx(hz, abs=1e-9), name
    crank_hz = 800.0 / 60.0
    assert freqs["R"] == pytest.approx(crank_hz * 13 / 48 * 30, rel=1e-12)
    assert freqs["1st"] == pytest.approx(13 * crank_hz, rel=1e-12)


def test_pair_mesh_frequency():
    case = resolve_case("pair")
    (mesh,) = case.gearbox.meshes
    assert round(mesh_frequency_hz(case, mesh), 2) == 466.67


def test_reverse_module_and_centre_distance():
    g = next(m for m in TRANSAXLE.meshes if m.name == "R").geometry
    # S1 at 0°, 70 mm and S2 at 65°, 65 mm: law of cosines.
    a = math.sqrt(70.0**2 + 65.0**2 - 2 * 70.0 * 65.0 * math.cos(math.radians(65.0)))
    assert g.centre_distance * 1e3 == pytest.approx(a, rel=1e-12)
    assert round(g.centre_distance * 1e3, 2) == 72.66
    assert round(g.normal_module * 1e3, 4) == 1.9955


# ---------------------------------------------------- (e) why not a midpoint rule
def test_midpoint_rule_is_far_off_on_friction():
    """One sample per line misses friction by far more than any tolerance.

    ``|u_s|`` has a kink at ``ξ_P`` (sign change of the sliding speed) and the
    lines span most of the active length, so a line's midpoint says little about
    its integral. MODEL.md §3 quotes 13-22 % (up to 63 %); the film-load
    integrals are off by percent too.
    """
    worst_fric, worst_load, mean_fric = 0.0, 0.0, []
    for _, mesh in BUILTIN_MESHES:
        g = mesh.geometry
        offsets = np.linspace(0.0, g.base_pitch, 64, endpoint=False)
        gauss = g.line_integrals(offsets)
        mid = reference_integrals(g, offsets, rule="midpoint")
        np.testing.assert_allclose(mid[:, 0], gauss[:, 0], rtol=1e-12)  # lengths agree
        f_gauss, f_mid = friction_combination(gauss, g), friction_combination(mid, g)
        worst_fric = max(worst_fric, np.max(np.abs(f_mid / f_gauss - 1.0)))
        mean_fric.append(np.mean(np.abs(f_mid / f_gauss - 1.0)))
        load = COL["s_rp"]
        worst_load = max(worst_load, np.max(np.abs(mid[:, load] / gauss[:, load] - 1.0)))
    # Measured: friction up to 47-50 %, 14-20 % on average over the phase; loads 1-4 %.
    assert worst_fric > 0.3
    assert min(mean_fric) > 0.10
    assert worst_load > 0.01
