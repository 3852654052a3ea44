import copy
import dataclasses
import math

import numpy as np
import pytest

from rattle_sweep.errors import InputError
from rattle_sweep.lubricant import (
    DEFAULT_LUBRICANT_TABLE,
    LUBRICANT_FIELDS,
    Lubricant,
    lubricant_from_table,
)

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib


def rho_default(t):
    # MODEL.md section 9, written out independently of the module.
    return 870.0 * (1.0 - 6.5e-4 * (t - 15.0))


def table(**changes):
    """The default table with keys replaced (value None deletes the key)."""
    out = copy.deepcopy(DEFAULT_LUBRICANT_TABLE)
    for key, value in changes.items():
        if value is None:
            out.pop(key, None)
        else:
            out[key] = value
    return out


@pytest.fixture
def default():
    return lubricant_from_table(DEFAULT_LUBRICANT_TABLE)


# Vogel coefficients used to manufacture exact points: a (Pa s), b (degC), c (degC).
VOGEL = (5.0e-5, 1000.0, 120.0)
VOGEL_T = [0.0, 40.0, 100.0]


def vogel_eta(t):
    a, b, c = VOGEL
    return a * math.exp(b / (t + c))


# --- Walther, default fluid ------------------------------------------------------------------


def test_walther_reproduces_dynamic_points(default):
    assert default.law == "walther"
    assert default.viscosity_pa_s(39.4) == pytest.approx(0.0512, rel=1e-12)
    assert default.viscosity_pa_s(24.2) == pytest.approx(0.0951, rel=1e-12)


def test_walther_reproduces_kinematic_points():
    lub = lubricant_from_table(
        table(viscosities_pa_s=None, temperatures_c=[100.0, 40.0],
              kinematic_viscosities_cst=[11.7, 58.5])
    )
    assert lub.kinematic_cst(40.0) == pytest.approx(58.5, rel=1e-12)
    assert lub.kinematic_cst(100.0) == pytest.approx(11.7, rel=1e-12)


def test_walther_is_the_astm_d341_form(default):
    # log10 log10(nu + 0.7) must be exactly linear in log10 T(K).
    temps = np.array([-40.0, 0.0, 40.0, 100.0, 150.0])
    nu = np.array([default.kinematic_cst(t) for t in temps])
    y = np.log10(np.log10(nu + 0.7))
    x = np.log10(temps + 273.15)
    slope = np.diff(y) / np.diff(x)
    np.testing.assert_allclose(slope, slope[0], rtol=1e-10)
    a, b = default.coefficients
    assert slope[0] == pytest.approx(-b, rel=1e-10)


def test_default_fluid_numbers_of_model_md(default):
    # Tolerance: half a unit in the last digit MODEL.md quotes.
    assert default.kinematic_cst(40.0) == pytest.approx(58.5, abs=0.05)
    assert default.kinematic_cst(100.0) == pytest.approx(11.7, abs=0.05)
    assert default.viscosity_pa_s(20.0) == pytest.approx(0.1152, abs=5e-5)
    assert default.viscosity_pa_s(80.0) == pytest.approx(0.01503, abs=5e-6)


def test_exponential_through_default_points_gives_model_md_80c():
    lub = lubricant_from_table(table(law="exponential"))
    assert lub.viscosity_pa_s(39.4) == pytest.approx(0.0512, rel=1e-12)
    assert lub.viscosity_pa_s(24.2) == pytest.approx(0.0951, rel=1e-12)
    assert lub.viscosity_pa_s(80.0) == pytest.approx(0.0098, abs=5e-5)
    beta = math.log(0.0951 / 0.0512) / (39.4 - 24.2)
    assert lub.coefficients[1] == pytest.approx(beta, rel=1e-12)


def test_density_law(default):
    assert default.density(15.0) == pytest.approx(870.0, rel=1e-15)
    assert default.density(115.0) == pytest.approx(870.0 * (1 - 0.065), rel=1e-14)
    for t in (-40.0, 20.0, 80.0, 150.0):
        assert default.density(t) == pytest.approx(rho_default(t), rel=1e-14)
        nu = default.kinematic_cst(t)
        assert default.viscosity_pa_s(t) == pytest.approx(nu * 1e-6 * rho_default(t), rel=1e-13)


def test_from_toml_text():
    text = """
    [lubricant]
    law = "walther"
    temperatures_c = [39.4, 24.2]
    viscosities_pa_s = [0.0512, 0.0951]
    """
    lub = lubricant_from_table(tomllib.loads(text)["lubricant"])
    assert lub == lubricant_from_table(DEFAULT_LUBRICANT_TABLE)


def test_law_defaults_to_walther_and_table_is_not_mutated():
    before = copy.deepcopy(DEFAULT_LUBRICANT_TABLE)
    lub = lubricant_from_table(table(law=None))
    assert lub.law == "walther"
    assert DEFAULT_LUBRICANT_TABLE == before


def test_lubricant_is_frozen(default):
    with pytest.raises(dataclasses.FrozenInstanceError):
        default.law = "constant"


# --- Vogel, exponential, constant ----------------------------------------------------------


def test_vogel_recovers_coefficients_and_points():
    lub = lubricant_from_table(
        table(law="vogel", temperatures_c=VOGEL_T, viscosities_pa_s=[vogel_eta(t) for t in VOGEL_T])
    )
    np.testing.assert_allclose(lub.coefficients, VOGEL, rtol=1e-9)
    for t in VOGEL_T:
        assert lub.viscosity_pa_s(t) == pytest.approx(vogel_eta(t), rel=1e-12)
    # And between the points, since the law is the one that made them.
    assert lub.viscosity_pa_s(70.0) == pytest.approx(vogel_eta(70.0), rel=1e-9)


def test_vogel_point_order_does_not_matter():
    temps = [100.0, 0.0, 40.0]
    lub = lubricant_from_table(
        table(law="vogel", temperatures_c=temps, viscosities_pa_s=[vogel_eta(t) for t in temps])
    )
    np.testing.assert_allclose(lub.coefficients, VOGEL, rtol=1e-9)


def test_vogel_from_kinematic_points():
    nus = [vogel_eta(t) / rho_default(t) * 1e6 for t in VOGEL_T]
    lub = lubricant_from_table(
        table(law="vogel", viscosities_pa_s=None, temperatures_c=VOGEL_T,
              kinematic_viscosities_cst=nus)
    )
    np.testing.assert_allclose(lub.coefficients, VOGEL, rtol=1e-9)
    for t, nu in zip(VOGEL_T, nus, strict=True):
        assert lub.kinematic_cst(t) == pytest.approx(nu, rel=1e-12)


def test_exponential_from_kinematic_points():
    lub = lubricant_from_table(
        table(law="exponential", viscosities_pa_s=None, temperatures_c=[40.0, 100.0],
              kinematic_viscosities_cst=[58.5, 11.7])
    )
    assert lub.kinematic_cst(40.0) == pytest.approx(58.5, rel=1e-12)
    assert lub.kinematic_cst(100.0) == pytest.approx(11.7, rel=1e-12)


def test_constant_law():
    lub = lubricant_from_table(
        {"law": "constant", "viscosity_pa_s": 0.05, "min_temperature_c": 0.0,
         "max_temperature_c": 120.0}
    )
    assert lub.coefficients == (0.05,)
    for t in (0.0, 15.0, 60.0, 120.0):
        assert lub.viscosity_pa_s(t) == 0.05
        assert lub.kinematic_cst(t) == pytest.approx(0.05 / rho_default(t) * 1e6, rel=1e-14)
    with pytest.raises(InputError, match="temperature_c"):
        lub.viscosity_pa_s(-10.0)


LAW_TABLES = {
    "walther": table(),
    "exponential": table(law="exponential"),
    "vogel": table(law="vogel", temperatures_c=VOGEL_T,
                   viscosities_pa_s=[vogel_eta(t) for t in VOGEL_T]),
}


@pytest.mark.parametrize("law", sorted(LAW_TABLES))
def test_viscosity_decreases_with_temperature(law):
    lub = lubricant_from_table(LAW_TABLES[law])
    temps = np.linspace(lub.min_temperature_c, lub.max_temperature_c, 191)
    eta = np.array([lub.viscosity_pa_s(t) for t in temps])
    nu = np.array([lub.kinematic_cst(t) for t in temps])
    assert np.all(np.isfinite(eta)) and np.all(eta > 0)
    assert np.all(np.diff(eta) < 0)
    assert np.all(np.diff(nu) < 0)


# --- Temperature range ---------------------------------------------------------------------


def test_temperature_outside_range_message(default):
    with pytest.raises(InputError) as err:
        default.check_temperature(160)
    assert str(err.value) == (
        "temperature_c: 160 °C is outside the lubricant law's validity range [-40, 150] °C"
    )
    assert err.value.problems[0][0] == "temperature_c"


def test_range_ends_are_valid(default):
    default.check_temperature(-40.0)
    default.check_temperature(150.0)
    assert default.viscosity_pa_s(150.0) > 0


@pytest.mark.parametrize("bad", [150.001, -40.5, math.nan, math.inf, -math.inf, "hot", None, True])
def test_bad_temperature_names_field(default, bad):
    with pytest.raises(InputError) as err:
        default.check_temperature(bad, field="cases.oil_temperature_c")
    assert [f for f, _ in err.value.problems] == ["cases.oil_temperature_c"]


@pytest.mark.parametrize("method", ["density", "viscosity_pa_s", "kinematic_cst"])
@pytest.mark.parametrize("bad", [200.0, math.nan])
def test_evaluation_refuses_to_extrapolate(default, method, bad):
    with pytest.raises(InputError, match=r"^temperature_c: "):
        getattr(default, method)(bad)


def test_direct_construction_checks_shape():
    with pytest.raises(InputError, match="law"):
        Lubricant("arrhenius", (1.0,), 870.0, 15.0, 6.5e-4, -40.0, 150.0)
    with pytest.raises(InputError, match="coefficients"):
        Lubricant("vogel", (1.0, 2.0), 870.0, 15.0, 6.5e-4, -40.0, 150.0)


# --- Bad tables ----------------------------------------------------------------------------

BAD_TABLES = [
    ("unknown key", table(colour="red"), "lubricant.colour"),
    ("law not a string", table(law=3), "lubricant.law"),
    ("unknown law", table(law="arrhenius"), "lubricant.law"),
    ("NaN viscosity", table(viscosities_pa_s=[math.nan, 0.0951]), "lubricant.viscosities_pa_s[0]"),
    ("negative viscosity", table(viscosities_pa_s=[0.0512, -0.0951]),
     "lubricant.viscosities_pa_s[1]"),
    ("zero kinematic", table(viscosities_pa_s=None, kinematic_viscosities_cst=[0.0, 60.0]),
     "lubricant.kinematic_viscosities_cst[0]"),
    ("string in temperatures", table(temperatures_c=["40", 24.2]), "lubricant.temperatures_c[0]"),
    ("temperatures not a list", table(temperatures_c=40.0), "lubricant.temperatures_c"),
    ("repeated temperature", table(temperatures_c=[40.0, 40.0]), "lubricant.temperatures_c"),
    ("min >= max", table(min_temperature_c=150.0, max_temperature_c=100.0),
     "lubricant.min_temperature_c"),
    ("infinite max", table(max_temperature_c=math.inf), "lubricant.max_temperature_c"),
    ("below absolute zero", table(min_temperature_c=-300.0), "lubricant.min_temperature_c"),
    ("both viscosity kinds", table(kinematic_viscosities_cst=[58.5, 11.7]),
     "lubricant.kinematic_viscosities_cst"),
    ("no viscosities", table(viscosities_pa_s=None), "lubricant.viscosities_pa_s"),
    ("no temperatures", table(temperatures_c=None), "lubricant.temperatures_c"),
    ("vogel needs 3 points", table(law="vogel"), "lubricant.temperatures_c"),
    ("walther needs 2 points", table(temperatures_c=[20.0, 40.0, 60.0],
                                     viscosities_pa_s=[0.1, 0.05, 0.03]),
     "lubricant.temperatures_c"),
    ("length mismatch", table(viscosities_pa_s=[0.0512, 0.0951, 0.2]),
     "lubricant.viscosities_pa_s"),
    ("viscosity rising", table(viscosities_pa_s=[0.0951, 0.0512]), "lubricant.viscosities_pa_s"),
    ("exponential rising", table(law="exponential", viscosities_pa_s=[0.0951, 0.0512]),
     "lubricant.viscosities_pa_s"),
    # Dynamic viscosity falls, but more slowly than density: kinematic viscosity rises.
    ("walther kinematic rising", table(temperatures_c=[20.0, 100.0],
                                       viscosities_pa_s=[0.1, 0.0999]),
     "lubricant.viscosities_pa_s"),
    ("walther below 0.3 cSt", table(viscosities_pa_s=None, kinematic_viscosities_cst=[0.2, 0.5]),
     "lubricant.kinematic_viscosities_cst"),
    # ln eta concave in T: no Vogel law with T + c > 0 exists.
    ("vogel concave", table(law="vogel", temperatures_c=[0.0, 50.0, 100.0],
                            viscosities_pa_s=[0.1, 0.09, 0.01]), "lubricant.viscosities_pa_s"),
    ("vogel exactly exponential", table(law="vogel", temperatures_c=[20.0, 40.0, 60.0],
                                        viscosities_pa_s=[0.1 * math.exp(-0.04 * (t - 20))
                                                          for t in (20.0, 40.0, 60.0)]),
     "lubricant.viscosities_pa_s"),
    # A valid fit (c = 120 degC) that is singular at -120 degC, inside the asked range.
    ("vogel singular in range", table(law="vogel", temperatures_c=VOGEL_T,
                                      viscosities_pa_s=[vogel_eta(t) for t in VOGEL_T],
                                      min_temperature_c=-150.0),
     "lubricant.min_temperature_c"),
    ("constant with points", {"law": "constant", "viscosity_pa_s": 0.05,
                              "temperatures_c": [20.0, 40.0]}, "lubricant.temperatures_c"),
    ("constant without viscosity", {"law": "constant"}, "lubricant.viscosity_pa_s"),
    ("constant zero viscosity", {"law": "constant", "viscosity_pa_s": 0.0},
     "lubricant.viscosity_pa_s"),
    ("viscosity_pa_s with walther", table(viscosity_pa_s=0.05), "lubricant.viscosity_pa_s"),
    ("density as string", table(density_kg_m3="870"), "lubricant.density_kg_m3"),
    ("negative density", table(density_kg_m3=-870.0), "lubricant.density_kg_m3"),
    ("bool expansion", table(expansion_per_k=True), "lubricant.expansion_per_k"),
    ("negative expansion", table(expansion_per_k=-1e-3), "lubricant.expansion_per_k"),
    ("density negative at max", table(expansion_per_k=1e-2), "lubricant.expansion_per_k"),
    ("NaN reference", table(density_reference_c=math.nan), "lubricant.density_reference_c"),
]


@pytest.mark.parametrize(
    ("bad", "path"), [(t, p) for _, t, p in BAD_TABLES], ids=[n for n, _, _ in BAD_TABLES]
)
def test_bad_table_names_its_path(bad, path):
    with pytest.raises(InputError) as err:
        lubricant_from_table(bad)
    fields = [f for f, _ in err.value.problems]
    assert path in fields, str(err.value)
    # Every line of the message names its field and says something after it.
    for line in str(err.value).splitlines():
        field, _, msg = line.partition(": ")
        assert field.startswith("lubricant") and msg


def test_all_problems_reported_at_once():
    bad = table(colour="red", density_kg_m3=math.nan, viscosities_pa_s=[0.0512, -1.0],
                max_temperature_c="hot")
    with pytest.raises(InputError) as err:
        lubricant_from_table(bad)
    fields = sorted(f for f, _ in err.value.problems)
    assert fields == [
        "lubricant.colour",
        "lubricant.density_kg_m3",
        "lubricant.max_temperature_c",
        "lubricant.viscosities_pa_s[1]",
    ]


def test_fit_problem_reported_with_unrelated_ones():
    bad = table(colour="red", viscosities_pa_s=[0.0951, 0.0512])
    with pytest.raises(InputError) as err:
        lubricant_from_table(bad)
    assert sorted(f for f, _ in err.value.problems) == [
        "lubricant.colour", "lubricant.viscosities_pa_s"
    ]


def test_custom_path_and_non_table():
    with pytest.raises(InputError, match=r"^gearbox\.oil\.law: "):
        lubricant_from_table(table(law="arrhenius"), path="gearbox.oil")
    with pytest.raises(InputError, match=r"^lubricant: "):
        lubricant_from_table([1, 2, 3])


def test_defaults_are_the_declared_fields():
    # LUBRICANT_FIELDS is the one place for defaults: the default table carries them, and a
    # table giving only the points gets them.
    for key, field in LUBRICANT_FIELDS.items():
        if field.default is not None:
            assert DEFAULT_LUBRICANT_TABLE[key] == field.default, key
    points = {k: DEFAULT_LUBRICANT_TABLE[k] for k in ("temperatures_c", "viscosities_pa_s")}
    assert lubricant_from_table(points) == lubricant_from_table(DEFAULT_LUBRICANT_TABLE)


@pytest.mark.parametrize(("bad", "path", "accepted"), [
    (table(density_kg_m3=-870.0), "lubricant.density_kg_m3", "[500, 3000] kg/m^3"),
    (table(expansion_per_k=-1e-3), "lubricant.expansion_per_k", "[0, 0.01] 1/K"),
    (table(min_temperature_c=-300.0), "lubricant.min_temperature_c", "[-100, 400] °C"),
    (table(viscosities_pa_s=[0.0512, -0.0951]), "lubricant.viscosities_pa_s[1]",
     "[0.0001, 1000] Pa s"),
])
def test_messages_say_what_is_accepted(bad, path, accepted):
    with pytest.raises(InputError) as err:
        lubricant_from_table(bad)
    messages = dict(err.value.problems)
    assert accepted in messages[path], messages


def test_key_the_law_does_not_use_is_reported_once():
    for bad, path in [(table(viscosity_pa_s="x"), "lubricant.viscosity_pa_s"),
                      ({"law": "constant", "viscosity_pa_s": 0.05, "temperatures_c": ["x"]},
                       "lubricant.temperatures_c")]:
        with pytest.raises(InputError) as err:
            lubricant_from_table(bad)
        assert [f for f, _ in err.value.problems] == [path]
        assert "law 'constant'" in err.value.problems[0][1]
