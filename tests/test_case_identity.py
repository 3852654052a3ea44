"""Case ids hash the resolved model: an explicit default and an omitted one are one case."""

import pytest

from rattle_sweep.gearbox import deep_merge, read_gearbox_table
from rattle_sweep.model import resolve_case

DEFAULTS_WRITTEN_OUT = {
    "model": {"far_flank": "nearest", "roughness_um": 0.5},
    "meshes": {"5th": {"addendum_coefficient": 1.0, "profile_shift_driver": 0}},
    "excitation": {"scale": 1.0, "cycle_cov": 0.0, "seed": 0},
    "lubricant": {"density_kg_m3": 870, "min_temperature_c": -40.0},
    "journals": {"W5": {"extra_drag_torque_n_m": 0.0}},
}


@pytest.mark.parametrize("section", sorted(DEFAULTS_WRITTEN_OUT))
def test_an_explicit_default_is_the_same_case(section):
    table, _ = read_gearbox_table("pair")
    explicit = deep_merge(table, {section: DEFAULTS_WRITTEN_OUT[section]})
    assert resolve_case(explicit).case_id == resolve_case("pair").case_id


def test_integer_and_float_spellings_are_the_same_case():
    table, _ = read_gearbox_table("pair")
    spelled = deep_merge(table, {"meshes": {"5th": {"helix_angle_deg": 25}},
                                 "lubricant": {"viscosities_pa_s": [0.0951, 0.0512]}})
    assert resolve_case(spelled).case_id == resolve_case("pair").case_id


def test_a_changed_value_is_another_case():
    table, _ = read_gearbox_table("pair")
    changed = deep_merge(table, {"model": {"roughness_um": 0.6}})
    assert resolve_case(changed).case_id != resolve_case("pair").case_id


@pytest.mark.parametrize("gearbox", ["pair", "transaxle"])
def test_the_stored_table_parses_back_into_the_same_case(gearbox):
    case = resolve_case(gearbox, temperature_c=24.2)
    again = resolve_case(case.parameters["gearbox"], temperature_c=24.2)
    assert again.case_id == case.case_id
    assert again.gearbox.resolved == case.gearbox.resolved
