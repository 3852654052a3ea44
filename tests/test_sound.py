"""Sound at a listener (MODEL.md §14): the radiator against independent references, WAV files."""

import io
import math
import wave

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.io import wavfile

from rattle_sweep.errors import InputError
from rattle_sweep.sound import (
    C_M_S,
    RHO_KG_M3,
    WAV_RATE_HZ,
    check_listener,
    full_scale,
    radiate,
    read_calibration,
    read_ntf,
    sphere_transfer,
    wav_bytes,
)
from tests.shared import invoke

AREA, DIST = 0.5, 1.0
RADIUS = math.sqrt(AREA / (4.0 * math.pi))


def test_monopole_limit_at_small_ka():
    # ka = 1e-3: |1/(1 + i ka)| = 1 - 5e-7, so the monopole rho S A / (4 pi r) within 1e-6.
    f = 1e-3 * C_M_S / (2.0 * math.pi * RADIUS)
    h = sphere_transfer([f], AREA, DIST)[0]
    assert abs(h) == pytest.approx(RHO_KG_M3 * AREA / (4.0 * math.pi * DIST), rel=1e-6)


def test_unit_efficiency_limit_at_large_ka():
    # ka = 1e3: |p| -> rho c a |A| / (omega r) (the surface velocity |A|/omega times rho c,
    # spread as a/r), within (1 + 1/(ka)^2)^(-1/2) = 1 - 5e-7.
    f = 1e3 * C_M_S / (2.0 * math.pi * RADIUS)
    h = sphere_transfer([f], AREA, DIST)[0]
    omega = 2.0 * math.pi * f
    assert abs(h) == pytest.approx(RHO_KG_M3 * C_M_S * RADIUS / (omega * DIST), rel=1e-6)


def test_radiate_matches_the_time_domain_sphere():
    """The pulsating sphere solved in time, independently of the frequency-domain formula.

    Outgoing wave phi = f(t - (r - a)/c) / r, v = -dphi/dr, p = rho dphi/dt. At the
    surface U(t) = f/a^2 + f'/(a c), so f' = a c U - (c/a) f (an ODE for solve_ivp) and
    p(r, t) = rho f'(t - (r - a)/c) / r. A periodic multi-tone surface acceleration;
    after one 10 ms period (17 time constants a/c = 0.58 ms: e^-17 = 4e-8 of the start
    left) the ODE is in its steady state.
    """
    period, n = 0.01, 480  # 100 Hz fundamental at 48 kHz
    tones = ((200.0, 3.0, 0.3), (1500.0, 1.0, 1.1), (5000.0, 0.5, -0.7))  # Hz, m/s^2, rad

    def surface_velocity(t):
        return sum(amp / (2 * math.pi * f) * np.sin(2 * math.pi * f * t + ph)
                   for f, amp, ph in tones)

    def accel(t):
        return sum(amp * np.cos(2 * math.pi * f * t + ph) for f, amp, ph in tones)

    a, c = RADIUS, C_M_S
    sol = solve_ivp(lambda t, y: a * c * surface_velocity(t) - (c / a) * y, (0.0, 2 * period),
                    [0.0], method="DOP853", rtol=1e-10, atol=1e-14, dense_output=True)
    t = 1.2 * period + np.arange(n) / WAV_RATE_HZ
    tau = t - (DIST - a) / c
    f_tau = sol.sol(tau)[0]
    p_ref = RHO_KG_M3 * (a * c * surface_velocity(tau) - (c / a) * f_tau) / DIST
    p = radiate(accel(t)[:, None], 1.0 / WAV_RATE_HZ, AREA, DIST)[:, 0]
    np.testing.assert_allclose(p, p_ref, atol=1e-7 * np.abs(p_ref).max())


def test_full_scale_is_the_next_1_2_5_value():
    assert [full_scale(x) for x in (0.013, 0.2, 0.21, 3.0, 7.5)] == pytest.approx(
        [0.02, 0.2, 0.5, 5.0, 10.0])


def test_wav_round_trip_24_bit_with_its_calibration():
    rng = np.random.default_rng(3)
    p = 0.8 * np.sin(2 * np.pi * 440 * np.arange(4800) / WAV_RATE_HZ) + 0.01 * rng.normal(
        size=4800)
    scale = full_scale(np.abs(p).max())
    blob = wav_bytes(p, scale, f"pa_full_scale={scale!r}; channel=x")
    with wave.open(io.BytesIO(blob)) as w:  # the standard library's reader, independently
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 3, WAV_RATE_HZ)
        raw = np.frombuffer(w.readframes(w.getnframes()), np.uint8).reshape(-1, 3)
    ints = (raw[:, 0].astype(np.int32) | raw[:, 1].astype(np.int32) << 8
            | raw[:, 2].astype(np.int32) << 16)
    ints = np.where(ints >= 2**23, ints - 2**24, ints)
    lsb = scale / (2**23 - 1)
    np.testing.assert_allclose(ints * lsb, p, atol=0.5 * lsb * (1 + 1e-9))
    rate, data = wavfile.read(io.BytesIO(blob))  # SciPy parses the RIFF chunks too
    assert rate == WAV_RATE_HZ and data.size == p.size


def test_calibration_read_back(tmp_path):
    path = tmp_path / "x.wav"
    path.write_bytes(wav_bytes(np.zeros(10), 0.05, "pa_full_scale=0.05; channel=x"))
    assert read_calibration(path) == 0.05


@pytest.mark.parametrize("table, field", [
    ({"radiating_area_m2": -0.5}, "sound.radiating_area_m2"),
    ({"distance_m": 0.0}, "sound.distance_m"),
    ({"distance_m": float("nan")}, "sound.distance_m"),
    ({"distance_m": 0.1}, "sound.distance_m"),  # inside the 0.2 m sphere
    ({"area": 1.0}, "sound.area"),
])
def test_bad_listener_names_the_field(table, field):
    with pytest.raises(InputError) as err:
        check_listener(table)
    assert err.value.problems[0][0] == field


@pytest.mark.parametrize("table, field, why", [
    ("radiating_area_m2 = -1.0", "sound.radiating_area_m2", "expected a number > 0"),
    ('ntf_file = "ntf.csv"', "sound.ntf_file", "cover the band"),
])
def test_bad_sound_table_in_a_gearbox_exits_2(tmp_path, table, field, why):
    from importlib import resources

    _ntf_csv(tmp_path / "ntf.csv", 3000.0)  # short of the 6 kHz band
    text = (resources.files("rattle_sweep.gearboxes").joinpath("pair.toml").read_text()
            + f"\n[sound]\n{table}\n")
    gearbox = tmp_path / "pair-sound.toml"
    gearbox.write_text(text)
    result = invoke("run", "--gearbox", gearbox, "--audio", "--out", tmp_path / "out")
    assert result.exit_code == 2
    assert field in result.output and why in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def _ntf_csv(path, top_hz):
    f = np.linspace(0.0, top_hz, 50)
    path.write_text("freq_hz,input.x.re,input.x.im,input.y.re,input.y.im\n"
                    + "".join(f"{x},0.01,0.0,0.02,0.0\n" for x in f))
    return path


def test_ntf_must_cover_the_band(tmp_path):
    with pytest.raises(InputError) as err:
        read_ntf(_ntf_csv(tmp_path / "ntf.csv", 3000.0), ("input",), 6000.0)
    assert "cover the band" in err.value.problems[0][1]


def test_ntf_of_a_constant_transfer_scales_the_load(tmp_path):
    ntf = read_ntf(_ntf_csv(tmp_path / "ntf.csv", 24_000.0), ("input",), 6000.0)
    n = 960
    t = np.arange(n) / WAV_RATE_HZ
    load = np.column_stack([np.sin(2 * np.pi * 1000 * t), np.cos(2 * np.pi * 1000 * t)])
    p = ntf.pressure(load, 1.0 / WAV_RATE_HZ)
    np.testing.assert_allclose(p, 0.01 * load[:, 0] + 0.02 * load[:, 1], atol=1e-12)


def test_torque_balance_load_matches_the_shaft_balance_on_the_transaxle():
    """The rigid-shaft load of the pair, checked where an exact one exists.

    On the transaxle (lateral shafts) casing.bearing_loads has the input bearings' load
    from the shafts' force balance; the torque-balance reconstruction (drag at its window
    mean, nearest flank) of the same meshes must give the same fluctuating force.
    """
    from rattle_sweep import simulate
    from rattle_sweep.casing import bearing_loads
    from rattle_sweep.sound import rigid_input_load

    result = simulate("transaxle", temperature_c=39.4, duration_s=0.15, timeseries=False)
    raw = result.raw
    w0 = raw.window
    exact = bearing_loads(result.case, raw)[w0:, -2:]
    rebuilt = rigid_input_load(result.case, raw, lateral_too=True)[w0:]
    exact, rebuilt = exact - exact.mean(axis=0), rebuilt - rebuilt.mean(axis=0)
    for d in range(2):
        corr = np.corrcoef(exact[:, d], rebuilt[:, d])[0, 1]
        ratio = np.std(rebuilt[:, d]) / np.std(exact[:, d])
        assert corr > 0.95 and ratio == pytest.approx(1.0, abs=0.1), (d, corr, ratio)


@pytest.mark.parametrize("verb", ["run", "temperature", "clearance", "backlash", "speed",
                                  "grid", "sample", "onset", "study"])
def test_every_verb_has_audio(verb):
    result = invoke(verb, "--help")
    assert result.exit_code == 0 and "--audio" in result.output
