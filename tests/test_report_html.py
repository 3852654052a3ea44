"""The sweep's sound and its interactive page, opened in a real browser (headless Chromium).

One short pair sweep at 20 and 80 °C with ``--audio`` (a session fixture) serves the
sound's metrics, the page's build and the browser's checks. Chromium is Debian's
(``make test`` installs it where missing); its absence is a failure, never a skip.
"""

import math
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest

from rattle_sweep.sound import WAV_RATE_HZ, read_calibration
from tests.shared import invoke

CHROMIUM = os.environ.get("RATTLE_SWEEP_CHROMIUM", "/usr/bin/chromium")
# Headless, and nothing that reaches out (this machine's network is closed).
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync",
                 "--autoplay-policy=no-user-gesture-required"]
WINDOW_S = 0.3  # the verdicts (80 °C rattles, 20 °C does not) hold at this window
SCREENSHOT = os.environ.get("RATTLE_SWEEP_SCREENSHOT")  # scripts/readme_html.py sets it


@pytest.fixture(scope="session")
def audio_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("html") / "pair-temperature"
    result = invoke("temperature", "20,80", "--gearbox", "pair", "--audio", "--jobs", "1",
                    "--duration-s", WINDOW_S, "--out", out)
    assert result.exit_code == 0, result.output
    return out


def test_sound_dataset_and_wavs(audio_sweep):
    from rattle_sweep import load

    sound = load(audio_sweep, "sound")
    cases = load(audio_sweep, "cases")
    assert len(sound) == 2 and set(sound.channel) == {"casing.in_bearing"}
    for row in sound.itertuples():
        path = audio_sweep / row.wav
        assert read_calibration(path) == row.pa_full_scale
        import hashlib

        assert hashlib.sha256(path.read_bytes()).hexdigest() == row.wav_sha256
        assert row.bandwidth_hz > 20_000.0  # the stored rate's Nyquist: the modal casing
    assert cases.audio_pa_full_scale.notna().all()


def test_hot_pair_is_more_impulsive(audio_sweep):
    """The 80 °C pair rattles (RR max > 1), the 20 °C pair does not: its sound is impulsive.

    Not louder: in this model the 20 °C pair's stiff, viscous film carries the mesh
    whine (467 Hz and harmonics, near the assumed casing's 1250 Hz mode) several times
    stronger than the cushioned 80 °C impacts (150-400 Hz, around the film mode), so
    its A-weighted level and loudness are higher (docs/sound.md). What the rattle
    changes is the character: peakier, heavier-tailed, in bursts.
    """
    from rattle_sweep import load

    sound = load(audio_sweep, "sound").set_index("temperature_c")
    metrics = load(audio_sweep, "metrics").set_index("temperature_c")
    assert metrics.rr_max[80.0] > 1.0 > metrics.rr_max[20.0]  # the premise: only 80 °C rattles
    cold, hot = sound.loc[20.0], sound.loc[80.0]
    assert hot.crest_factor > 1.3 * cold.crest_factor
    assert hot["kurtosis"] > 1.5 * cold["kurtosis"]
    assert hot.peaks_per_s > cold.peaks_per_s
    for row in (cold, hot):  # finite, positive metrics in both
        assert row.loudness_n5_sone >= row.loudness_mean_sone > 0.0
        assert row.sharpness_acum > 0.0 and math.isfinite(row.laeq_db)


@pytest.fixture(scope="session")
def page(audio_sweep):
    result = invoke("report", audio_sweep, "--html")
    assert result.exit_code == 0, result.output
    return audio_sweep / "report.html"


def test_page_is_self_contained(page):
    text = page.read_text()
    assert "<script src=" not in text and "https://" not in text.split("</script>")[-1]
    assert "data:audio/wav;base64," in text


def test_report_html_on_a_folder_without_cases_exits_2(tmp_path):
    empty = tmp_path / "empty"
    (empty / "cases").mkdir(parents=True)
    result = invoke("report", empty, "--html")
    assert result.exit_code == 2
    assert len(result.output.strip().splitlines()) == 1
    assert not (empty / "report.html").exists()
    assert not [p for p in empty.rglob("*") if p.is_file()]


def _launch(pw):
    assert Path(CHROMIUM).is_file() or shutil.which(CHROMIUM), (
        f"{CHROMIUM} is missing: make test installs Debian's chromium (apt-get, as root)")
    return pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)


def test_page_in_a_real_browser(page, tmp_path):
    from playwright.sync_api import sync_playwright

    errors = []
    with sync_playwright() as pw:
        browser = _launch(pw)
        try:
            tab = browser.new_page(viewport={"width": 1280, "height": 900})
            tab.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            tab.on("pageerror", lambda e: errors.append(str(e)))
            tab.goto(page.as_uri(), timeout=300_000)  # 5 MB of script on a loaded CI box
            n_figs = tab.locator("div.fig").count()
            tab.wait_for_function(
                f"document.querySelectorAll('div.fig.js-plotly-plot').length === {n_figs}",
                timeout=120_000)
            figures = tab.evaluate("""() => [...document.querySelectorAll('div.fig')].map(d => ({
                id: d.id, traces: (d.data || []).length,
                drawn: d.querySelectorAll('.trace, .hm, image').length,
                x: ((d.layout.xaxis || {}).title || {}).text || '',
                y: ((d.layout.yaxis || {}).title || {}).text || ''}))""")
            ids = {f["id"] for f in figures}
            assert {"fig-rr", "fig-sr", "fig-map", "fig-waterfall", "fig-sound",
                    "fig-spectrum"} <= ids
            for fig in figures:
                assert fig["traces"] > 0 and fig["drawn"] > 0, fig
                for title in (fig["x"], fig["y"]):
                    assert "[" in title and title.endswith("]"), fig  # a unit in brackets

            panel = tab.locator("#case-panel")
            before = panel.get_attribute("data-case-id")
            points = tab.locator("#fig-rr .scatterlayer .trace .points path")
            assert points.count() == 2
            box = points.nth(1).bounding_box()  # the 80 °C case (the first shown is 20 °C)
            tab.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            tab.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            tab.wait_for_function(
                f"document.getElementById('case-panel').dataset.caseId !== '{before}'",
                timeout=10_000)
            after = panel.get_attribute("data-case-id")
            assert after != before
            assert "80" in tab.locator("#case-params").inner_text()

            tab.wait_for_function("document.querySelector('#case-audio audio').readyState >= 1",
                                  timeout=10_000)
            duration = tab.evaluate("document.querySelector('#case-audio audio').duration")
            assert math.isfinite(duration)
            assert duration == pytest.approx(WINDOW_S, abs=2.0 / 800 * 60 / 2 + 1 / WAV_RATE_HZ)
            shot = Path(SCREENSHOT) if SCREENSHOT else tmp_path / "report.png"
            tab.screenshot(path=str(shot), full_page=False)
            assert shot.stat().st_size > 10_000
        finally:
            browser.close()
    assert errors == []


def test_sound_columns_are_in_the_parquet(audio_sweep):
    frame = pd.read_parquet(audio_sweep / "sound")
    from rattle_sweep.psychoacoustics import METRIC_COLUMNS

    assert set(METRIC_COLUMNS) <= set(frame.columns)


def test_audio_is_an_output_not_a_parameter(audio_sweep, tmp_path):
    """--audio changes no case id and no other number; a rerun with it adds the sound."""
    from tests.shared import assert_bitwise_equal

    out = tmp_path / "plain"
    args = ("temperature", "80", "--gearbox", "pair", "--jobs", "1", "--duration-s", WINDOW_S,
            "--out", out)
    assert invoke(*args).exit_code == 0
    assert not (out / "sound").exists() and not (out / "audio").exists()
    again = invoke(*args, "--audio")
    assert again.exit_code == 0 and "1 computed" in again.output  # finished lacked sound
    (case_file,) = (out / "cases").glob("*.parquet")
    name = case_file.name
    for dataset in ("metrics", "spectra", "peaks", "sound"):
        assert_bitwise_equal(pd.read_parquet(out / dataset / name),
                             pd.read_parquet(audio_sweep / dataset / name))


def test_sound_png_twin(audio_sweep):
    result = invoke("report", audio_sweep, "--plots")
    assert result.exit_code == 0, result.output
    assert (audio_sweep / "figures" / "sound.png").stat().st_size > 10_000


def test_validate_table_where_the_folder_has_one(tmp_path):
    import json

    from rattle_sweep.report.html import _validate_table

    assert _validate_table(tmp_path) is None
    (tmp_path / "validate.json").write_text(json.dumps(
        [{"claim": "1 pair RR vs temperature", "verdict": "holds"}]))
    table = _validate_table(tmp_path)
    assert "<table" in table and "<td>holds</td>" in table


def test_large_wavs_are_linked_not_embedded(audio_sweep, monkeypatch):
    from rattle_sweep.report import html
    from rattle_sweep.report.results import collect

    monkeypatch.setattr(html, "EMBED_LIMIT_BYTES", 1000)  # below any WAV of the sweep
    text = html.build_page(collect(audio_sweep))
    assert "data:audio/wav;base64," not in text
    assert '"src":"audio/' in text and "linked file" in text
