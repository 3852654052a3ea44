"""Contact positions against a direct construction of the involute teeth (MODEL.md §3).

``MeshGeometry.contact_positions`` places the drive and coast contacts with closed
formulas (``ξ_0,j`` and ``ψ_c``). Here the same positions are found the long way,
using only the basic inputs of a mesh (teeth, normal module, pressure and helix
angles, addendum, profile shifts, backlash, phase, face width):

* the base circles, the drive line of action as their internal common tangent
  (T1 -> T2, through the pitch point) and the coast line as its mirror image about
  the line of centres, the ends of the active zone as the intersections of a line
  with the two tip circles;
* the pinion's teeth as involute curves in polar form, the drive (leading) flank
  ``θ = θ_d - inv α(r)`` and the coast (trailing) flank ``θ = θ_c + inv α(r)``,
  ``cos α(r) = r_bp / r``, the two a pitch-circle arc ``s_tp`` apart (the pinion
  thinned by half the transverse circular backlash), all of it turned by the pinion
  angle ``φ_p`` (counter-clockwise), the phase ``φ_0 / r_bp`` and, in the section at
  axial ``z``, the helix ``z tan β / r_p``;
* every flank's intersection with the lines of action by root finding (brentq on
  the angular signed distance between the line's point and the flank).

Frame: pinion centre at the origin, wheel centre at ``(a, 0)``, the pinion turning
counter-clockwise (for the reverse mesh, whose driver W1 turns clockwise, this is
the mirrored view in the driver's own sense of rotation, where ``φ_p`` is measured).

Helix sign: the transverse section at ``z`` is the ``z = 0`` section turned by
``+z tan β / r_p`` (counter-clockwise). That is the hand for which the drive contact
lines run ``ξ = ξ_0,j + z tan β_b`` as MODEL.md states; the coast lines then run
``ξ = ξ^c(z=0) - z tan β_b`` by construction: MODEL.md's
``ξ^c_0,j = ξ_s + mod(ψ_c - b tan β_b - r_bp φ_p - φ_0, p_bt)`` is the ``z = b`` end
of such a line, i.e. the coast line is ``ξ = ξ^c_0,j + (b - z) tan β_b``.

Tolerance: both sides are double-precision trigonometry on lengths of ~1e-2 m, so
their round-off is ~1e-16 m (brentq runs to 1e-15 m); the smallest effect a wrong
formula would cause is the backlash term of ``ψ_c`` (``C_b / (2 cos β_b)`` = 40-75 µm)
and films are micrometres. ``1e-9`` m sits many orders above round-off and four
orders below anything physical.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rattle_sweep.gearbox import load_gearbox
from rattle_sweep.geometry import MeshGeometry

MESHES = ("5th", "1st", "R")
FLANKS = ("drive", "coast")
TOL = 1e-9  # [m] position agreement (see the module docstring)
EDGE = 1e-9  # [m] contacts this close to ξ_s or ξ_e are left out of set comparisons
GRID = 96  # samples per line before bracketing the roots


@pytest.fixture(scope="module")
def transaxle():
    return {m.name: m.geometry for m in load_gearbox("transaxle").meshes}


def wrap(angle):
    """Angle wrapped into [-π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def inv(alpha):
    return math.tan(alpha) - alpha


class InvolutePinion:
    """The mesh built from its basic inputs only (no formula of geometry.py)."""

    def __init__(self, g):
        self.g = g
        zp, zw = g.teeth_driver, g.teeth_driven
        mn, an, beta = g.normal_module, g.normal_pressure_angle, g.helix_angle
        self.zp = zp
        self.alpha_t = math.atan(math.tan(an) / math.cos(beta))
        self.rp = zp * mn / (2.0 * math.cos(beta))
        self.rw = zw * mn / (2.0 * math.cos(beta))
        self.rbp = self.rp * math.cos(self.alpha_t)
        self.rbw = self.rw * math.cos(self.alpha_t)
        self.rap = self.rp + (g.addendum_coefficient + g.shift_driver) * mn
        self.raw = self.rw + (g.addendum_coefficient + g.shift_driven) * mn
        self.a = self.rp + self.rw
        self.o2 = np.array([self.a, 0.0])
        # Base helix from the helix on the pitch cylinder: tan β_b = tan β r_b / r.
        self.tan_beta_b = math.tan(beta) * self.rbp / self.rp
        self.base_pitch = 2.0 * math.pi * self.rbp / zp

        # Drive LOA: internal common tangent of the base circles. It passes through
        # the internal homothety centre P0 of the two circles; T1 is the tangent
        # point on the pinion below the line of centres, so that the line's
        # direction T1 -> T2 points to +y: the push of a counter-clockwise pinion.
        p0 = np.array([self.a * self.rbp / (self.rbp + self.rbw), 0.0])
        gamma = math.acos(self.rbp / p0[0])
        t1 = self.rbp * np.array([math.cos(gamma), -math.sin(gamma)])
        t2 = p0 + (p0 - t1) * (self.rbw / self.rbp)
        self.pitch_point = p0
        self.loa_length = float(np.linalg.norm(t2 - t1))
        n = (t2 - t1) / self.loa_length
        mirror = np.array([1.0, -1.0])
        self.lines = {"drive": (t1, t2, n), "coast": (t1 * mirror, t2 * mirror, n * mirror)}

        # Active zone: where the drive line crosses the wheel's and the pinion's tips.
        def point(xi):
            return t1 + xi * n

        self.xi_start = brentq(lambda xi: np.linalg.norm(point(xi) - self.o2) - self.raw,
                               0.0, self.loa_length, xtol=1e-16)
        self.xi_end = brentq(lambda xi: np.linalg.norm(point(xi)) - self.rap,
                             0.0, self.loa_length, xtol=1e-16)
        self.xi_pitch = float(np.linalg.norm(p0 - t1))

        # Pinion teeth at φ_p = 0, z = 0, phase 0: tooth 0's drive flank passes
        # through the start of the active zone on the drive line.
        xs = point(self.xi_start)
        self.theta_drive = math.atan2(xs[1], xs[0]) + self._inv_at(float(np.hypot(*xs)))
        # Pitch-circle tooth thickness: normal thickness of a shifted tooth made
        # transverse, minus half the normal backlash as a transverse pitch arc
        # (normal -> transverse along the LOA: / cos β_b; LOA -> pitch arc: / cos α_t).
        cos_beta_b = 1.0 / math.sqrt(1.0 + self.tan_beta_b**2)
        self.s_tp = ((math.pi / 2.0 + 2.0 * g.shift_driver * math.tan(an)) * mn / math.cos(beta)
                     - g.backlash / (2.0 * math.cos(self.alpha_t) * cos_beta_b))
        # Coast flank of the same tooth: s_tp / r_p clockwise of the drive flank on
        # the pitch circle; θ_flank(r_p) = θ_d - inv α(r_p) = θ_c + inv α(r_p).
        inv_p = self._inv_at(self.rp)
        self.theta_coast = self.theta_drive - inv_p - self.s_tp / self.rp - inv_p

    def _inv_at(self, r):
        """``inv α(r)`` of the pinion's involute, ``cos α(r) = r_bp / r``."""
        return inv(math.acos(min(1.0, self.rbp / r)))

    def rotation(self, phi, z):
        """Angle of the pinion's section at ``z`` for the pinion angle ``phi``."""
        return phi + self.g.phase / self.rbp + z * math.tan(self.g.helix_angle) / self.rp

    def contacts(self, phi, z, flank, active_only=True):
        """Distances ``ξ`` from the line's pinion tangent point of the flank crossings."""
        t1, _, n = self.lines[flank]
        if flank == "drive":
            base, sign = self.theta_drive, -1.0
        else:
            base, sign = self.theta_coast, 1.0
        teeth = (base + self.rotation(phi, z)
                 + 2.0 * math.pi * np.arange(self.zp) / self.zp)

        def distance(xi, theta0):
            """Angular signed distance of the line's point ``ξ`` from the flank."""
            x, y = t1 + xi * n
            return wrap(math.atan2(y, x) - theta0 - sign * self._inv_at(math.hypot(x, y)))

        lo = max(self.xi_start - 0.25 * self.base_pitch, 1e-3 * self.rbp)
        hi = self.xi_end + 0.25 * self.base_pitch
        xi = np.linspace(lo, hi, GRID)
        pts = t1[None, :] + xi[:, None] * n[None, :]
        r = np.hypot(pts[:, 0], pts[:, 1])
        alpha = np.arccos(np.minimum(1.0, self.rbp / r))
        flank_angle = teeth[:, None] + sign * (np.tan(alpha) - alpha)[None, :]
        d = np.arctan2(pts[:, 1], pts[:, 0])[None, :] - flank_angle
        d = (d + np.pi) % (2.0 * np.pi) - np.pi
        pos = d >= 0.0
        # A crossing changes sign with small |d|; the wrap of ±π is not a crossing.
        cross = (pos[:, :-1] != pos[:, 1:]) & (np.abs(d[:, :-1]) < 1.0) & (np.abs(d[:, 1:]) < 1.0)
        roots = []
        for k, i in zip(*np.nonzero(cross), strict=True):
            root = brentq(distance, xi[i], xi[i + 1], args=(teeth[k],), xtol=1e-15)
            point = t1 + root * n
            roots.append(float(np.linalg.norm(point - t1)))  # distance from the tangent point
        roots = np.sort(np.array(roots))
        if active_only:
            roots = roots[(roots >= self.xi_start) & (roots <= self.xi_end)]
        return roots


def deviation(built, predicted, xi_start, xi_end):
    """Max |difference| of two sorted position sets, ``inf`` if they do not pair up."""
    def inner(v):
        v = np.sort(np.asarray(v, dtype=float))
        return v[(v > xi_start + EDGE) & (v < xi_end - EDGE)]

    a, b = inner(built), inner(predicted)
    if a.size != b.size:
        return math.inf
    return float(np.max(np.abs(a - b), initial=0.0))


def phi_grid(c):
    """Pinion angles over several base pitches, both signs, plus two large ones."""
    pitch_angle = 2.0 * math.pi / c.zp
    return np.concatenate([np.linspace(-3.13, 4.71, 37) * pitch_angle, [-61.7, 83.9]])


def z_grid(g):
    return np.array([0.0, 0.23, 0.5, 0.77, 1.0]) * g.face_width


def worst_deviation(c, predict, flank):
    worst = 0.0
    for phi in phi_grid(c):
        for z in z_grid(c.g):
            dev = deviation(c.contacts(phi, z, flank), predict(phi, z), c.xi_start, c.xi_end)
            worst = max(worst, dev)
    return worst


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize("name", MESHES)
def test_radii_and_lines_of_action(transaxle, name):
    g = transaxle[name]
    c = InvolutePinion(g)
    rel = 1e-13
    assert g.transverse_pressure_angle == pytest.approx(c.alpha_t, rel=rel)
    assert g.pitch_radius_driver == pytest.approx(c.rp, rel=rel)
    assert g.pitch_radius_driven == pytest.approx(c.rw, rel=rel)
    assert g.base_radius_driver == pytest.approx(c.rbp, rel=rel)
    assert g.base_radius_driven == pytest.approx(c.rbw, rel=rel)
    assert g.tip_radius_driver == pytest.approx(c.rap, rel=rel)
    assert g.tip_radius_driven == pytest.approx(c.raw, rel=rel)
    assert g.centre_distance == pytest.approx(c.a, rel=rel)
    assert math.tan(g.base_helix_angle) == pytest.approx(c.tan_beta_b, rel=rel)
    assert g.base_pitch == pytest.approx(c.base_pitch, rel=rel)
    # The constructed lines really touch both base circles and pass the pitch point.
    for flank in FLANKS:
        t1, t2, n = c.lines[flank]
        assert np.linalg.norm(t1) == pytest.approx(c.rbp, rel=rel)
        assert np.linalg.norm(t2 - c.o2) == pytest.approx(c.rbw, rel=rel)
        assert abs(np.dot(t1, n)) < 1e-15 and abs(np.dot(t2 - c.o2, n)) < 1e-15
        assert np.linalg.norm(c.pitch_point - t1 - c.xi_pitch * n) < 1e-15
    assert c.pitch_point[0] == pytest.approx(c.rp, rel=rel)  # P on both pitch circles
    assert g.loa_length == pytest.approx(c.loa_length, rel=rel)
    assert g.xi_start == pytest.approx(c.xi_start, abs=1e-15)
    assert g.xi_end == pytest.approx(c.xi_end, abs=1e-15)
    assert g.xi_pitch == pytest.approx(c.xi_pitch, abs=1e-15)
    # The active zone lies on the pinion's involute (above its base circle) and
    # around the pitch point.
    assert 0.0 < c.xi_start < c.xi_pitch < c.xi_end < c.loa_length


@pytest.mark.parametrize("name", MESHES)
def test_transverse_contact_ratio_textbook(transaxle, name):
    g = transaxle[name]
    zp, zw, mn = g.teeth_driver, g.teeth_driven, g.normal_module
    beta = g.helix_angle
    alpha_t = math.atan(math.tan(g.normal_pressure_angle) / math.cos(beta))
    rp, rw = zp * mn / (2 * math.cos(beta)), zw * mn / (2 * math.cos(beta))
    rbp, rbw = rp * math.cos(alpha_t), rw * math.cos(alpha_t)
    rap = rp + (g.addendum_coefficient + g.shift_driver) * mn
    raw = rw + (g.addendum_coefficient + g.shift_driven) * mn
    a = rp + rw
    eps = ((math.sqrt(rap**2 - rbp**2) + math.sqrt(raw**2 - rbw**2) - a * math.sin(alpha_t))
           / (math.pi * mn * math.cos(alpha_t) / math.cos(beta)))
    assert g.transverse_contact_ratio == pytest.approx(eps, rel=1e-12)
    assert 1.0 < eps < 2.0


def test_drive_anchor(transaxle):
    """φ_p = 0, φ_0 = 0, z = 0: a drive contact sits at ξ_s, in both constructions."""
    for name in MESHES:
        g = transaxle[name]
        c = InvolutePinion(g)
        built = c.contacts(0.0, 0.0, "drive", active_only=False)
        assert np.min(np.abs(built - c.xi_start)) < 1e-14, name
        assert g.contact_positions(0.0, 0.0, "drive")[0] == pytest.approx(c.xi_start, abs=1e-15)


@pytest.mark.parametrize("name", MESHES)
def test_helix_section_rotation_gives_spec_tilt(transaxle, name):
    """Turning the section by z tan β / r_p moves drive contacts by +z tan β_b, coast by −."""
    c = InvolutePinion(transaxle[name])
    phi = 0.31 * 2 * math.pi / c.zp
    z = 0.6 * c.g.face_width
    tilt = z * math.tan(c.g.base_helix_angle)
    for flank, sign in (("drive", 1.0), ("coast", -1.0)):
        ref = c.contacts(phi, 0.0, flank, active_only=False)
        moved = c.contacts(phi, z, flank, active_only=False)
        # Compare one crossing modulo the base pitch (lines come and go at the ends).
        shift = (moved[0] - ref[0] - sign * tilt) / c.base_pitch
        assert abs(shift - round(shift)) * c.base_pitch < TOL, flank


@pytest.mark.parametrize("flank", FLANKS)
@pytest.mark.parametrize("name", MESHES)
def test_contact_positions_match_involute_construction(transaxle, name, flank):
    g = transaxle[name]
    c = InvolutePinion(g)
    worst = worst_deviation(c, lambda phi, z: g.contact_positions(phi, z, flank), flank)
    assert worst <= TOL, (
        f"mesh {name}, {flank} flank: contact_positions differs from the involute "
        f"construction by {worst:.3e} m (inf: different number of contacts)"
        + (f"; the coast phase psi_c = {g.coast_phase!r} m would need to be "
           f"re-derived (see the construction's theta_coast)" if flank == "coast" else "")
    )


@pytest.mark.parametrize("flank", FLANKS)
def test_nonzero_phase_matches(transaxle, flank):
    """The phase ``φ_0`` shifts both flanks as a pinion rotation ``φ_0 / r_bp``."""
    g = dataclasses.replace(transaxle["1st"], phase=1.234e-3)
    c = InvolutePinion(g)
    worst = worst_deviation(c, lambda phi, z: g.contact_positions(phi, z, flank), flank)
    assert worst <= TOL, f"phase 1.234 mm, {flank} flank: off by {worst:.3e} m"


# ------------------------------------------------------- the comparison can fail
def _pitch_to_base(g):
    return g.base_radius_driver / g.pitch_radius_driver


WRONG_COAST_PHASES = {
    # ψ_c without the backlash term of s_tp
    "no_backlash": lambda g: g.backlash / (2 * math.cos(g.transverse_pressure_angle)
                                           * math.cos(g.base_helix_angle)) * _pitch_to_base(g),
    # the full backlash taken off the pinion instead of half of it
    "full_backlash": lambda g: -g.backlash / (2 * math.cos(g.transverse_pressure_angle)
                                              * math.cos(g.base_helix_angle)) * _pitch_to_base(g),
    # the profile-shift term with the wrong sign (1st gear only has one)
    "shift_sign_flipped": lambda g: -4 * g.shift_driver * math.tan(g.normal_pressure_angle)
    * g.normal_module / math.cos(g.helix_angle) * _pitch_to_base(g),
    # the normal thickness used as the transverse one (no 1 / cos β)
    "normal_thickness": lambda g: (math.pi / 2 + 2 * g.shift_driver
                                   * math.tan(g.normal_pressure_angle))
    * g.normal_module * (1 - 1 / math.cos(g.helix_angle)) * _pitch_to_base(g),
}


@pytest.mark.parametrize("variant", sorted(WRONG_COAST_PHASES))
def test_wrong_coast_phase_is_detected(transaxle, monkeypatch, variant):
    name = "1st"  # profile-shifted: every variant changes ψ_c there
    error = WRONG_COAST_PHASES[variant]
    original = MeshGeometry.__dict__["coast_phase"].func
    monkeypatch.setattr(MeshGeometry, "coast_phase",
                        property(lambda self: original(self) + error(self)))
    g = dataclasses.replace(transaxle[name])
    assert abs(error(g)) > 1e-5  # tens of µm at least
    c = InvolutePinion(g)
    worst = worst_deviation(c, lambda phi, z: g.contact_positions(phi, z, "coast"), "coast")
    assert worst > 1e3 * TOL, f"{variant}: a wrong ψ_c went unnoticed ({worst:.3e} m)"
    # The drive flank does not depend on ψ_c.
    worst = worst_deviation(c, lambda phi, z: g.contact_positions(phi, z, "drive"), "drive")
    assert worst <= TOL


def test_unmirrored_coast_tilt_is_detected(transaxle):
    g = transaxle["5th"]
    c = InvolutePinion(g)
    t = math.tan(g.base_helix_angle)

    def unmirrored(phi, z):
        first = g.xi_start + np.mod(g.coast_phase - g.base_radius_driver * phi - g.phase
                                    - g.lead + z * t, g.base_pitch)
        xi = first + g.base_pitch * np.arange(4)
        return xi[xi <= g.xi_end]

    assert worst_deviation(c, unmirrored, "coast") > 1e3 * TOL
