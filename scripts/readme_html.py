"""The README's screenshots of ``report --html`` (docs/figures/report-html*.png).

Runs (or reuses) ``rattle-sweep temperature 20:80:10 --gearbox pair --audio``
into results/pair-temperature-audio, writes its report.html, opens it in
Debian's headless chromium through Playwright, clicks the 80 °C point of the RR
figure and takes two screenshots: the top of the page and the case panel. The
sound figure's PNG twin (docs/figures/pair_sound_vs_temperature.png) is
``report DIR --plots``'s figures/sound.png.

    python scripts/readme_html.py [DIR]
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main(directory=ROOT / "results" / "pair-temperature-audio"):
    """Sweep if needed, write the page, take the screenshots."""
    exe = Path(sys.executable).with_name("rattle-sweep")
    subprocess.run([str(exe), "temperature", "20:80:10", "--gearbox", "pair", "--audio",
                    "--jobs", "1", "--out", str(directory)], check=True)
    subprocess.run([str(exe), "report", str(directory), "--html"], check=True)
    from playwright.sync_api import sync_playwright

    figures = ROOT / "docs" / "figures"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        tab = browser.new_page(viewport={"width": 1200, "height": 1000})
        tab.goto((Path(directory) / "report.html").resolve().as_uri(), timeout=300_000)
        tab.wait_for_function("document.querySelectorAll('div.fig.js-plotly-plot').length"
                              " === document.querySelectorAll('div.fig').length",
                              timeout=120_000)
        points = tab.locator("#fig-rr .scatterlayer .trace .points path")
        box = points.nth(points.count() - 1).bounding_box()  # the hottest case
        tab.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        tab.wait_for_timeout(1000)
        tab.screenshot(path=str(figures / "report-html.png"))
        tab.locator("#case-panel").screenshot(path=str(figures / "report-html-case.png"))
        browser.close()
    for name in ("report-html.png", "report-html-case.png"):
        print(f"wrote {figures / name}")


if __name__ == "__main__":
    main(*(Path(a) for a in sys.argv[1:]))
