"""Property-based checks of the mesh geometry invariants (hypothesis)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rattle_sweep.geometry import MeshGeometry

meshes = st.builds(
    lambda zp, zw, beta, b, cb, a: MeshGeometry(
        teeth_driver=zp, teeth_driven=zw,
        normal_module=2 * a * math.cos(math.radians(beta)) / (zp + zw),
        normal_pressure_angle=math.radians(20.0), helix_angle=math.radians(beta),
        face_width=b, backlash=cb),
    st.integers(17, 60), st.integers(17, 80), st.floats(0.0, 35.0), st.floats(5e-3, 30e-3),
    st.floats(20e-6, 200e-6), st.floats(0.05, 0.12))


@settings(max_examples=40, deadline=None, database=None, derandomize=True)
@given(meshes)
def test_active_zone_and_contact_ratio(g):
    assert 0.0 < g.xi_start < g.xi_pitch < g.xi_end < g.loa_length
    textbook = (math.sqrt(g.tip_radius_driver**2 - g.base_radius_driver**2)
                + math.sqrt(g.tip_radius_driven**2 - g.base_radius_driven**2)
                - g.centre_distance * math.sin(g.transverse_pressure_angle)) / g.base_pitch
    assert math.isclose(g.transverse_contact_ratio, textbook, rel_tol=1e-12)
    assert g.base_pitch == math.tau * g.base_radius_driver / g.teeth_driver


@settings(max_examples=25, deadline=None, database=None, derandomize=True)
@given(meshes)
def test_mean_contact_length_over_a_pitch(g):
    length = g.table(4096)[:, 0]
    expected = g.face_width * g.transverse_contact_ratio / math.cos(g.base_helix_angle)
    # Helical lines enter and leave the zone along ramps b tan(beta_b) wide: above 5 deg
    # they span hundreds of nodes and the node mean is exact to ~1e-8. Towards spur the
    # ramps become steps, sampled to one node of the 4096 at each switch.
    tol = 1e-6 if g.helix_angle >= math.radians(5.0) else 2.0 / 4096
    assert math.isclose(length.mean(), expected, rel_tol=tol)
    assert np.all(length >= 0.0)


@settings(max_examples=40, deadline=None, database=None, derandomize=True)
@given(meshes, st.floats(-50.0, 50.0), st.floats(0.0, 1.0))
def test_contacts_lie_in_the_active_zone_one_pitch_apart(g, phi, z_frac):
    for flank in ("drive", "coast"):
        xi = g.contact_positions(phi, z_frac * g.face_width, flank)
        assert np.all((xi >= g.xi_start - 1e-15) & (xi <= g.xi_end + 1e-15))
        assert np.allclose(np.diff(xi), g.base_pitch, rtol=0, atol=1e-12)
        assert len(xi) >= math.floor(g.transverse_contact_ratio)
