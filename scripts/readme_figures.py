"""The README's figures, made by the tool itself: ``make readme-figures``.

1. Each transaxle wheel's RR max against oil temperature: the main job,
   ``rattle-sweep temperature 20:80:5`` (results/transaxle-temperature).
2. The pair's waterfall over 20-80 °C with the resonance band's centre and the
   linearised film mode marked: ``rattle-sweep temperature 20:80:5 --gearbox
   pair`` (results/pair-temperature).

Both sweeps are resumable: what ``make run`` already computed is reused. The
PNG files are written to ``docs/figures/``.
"""

import shutil
from pathlib import Path

from typer.testing import CliRunner

from rattle_sweep.cli import app
from rattle_sweep.report.plots import rr_figure, waterfall_figure
from rattle_sweep.report.results import collect

OUT = Path("docs/figures")
SWEEPS = {"transaxle": Path("results/transaxle-temperature"),
          "pair": Path("results/pair-temperature")}


def main():
    """Run (or reuse) the two sweeps and draw the figures."""
    OUT.mkdir(parents=True, exist_ok=True)
    for gearbox, directory in SWEEPS.items():
        result = CliRunner().invoke(app, ["temperature", "20:80:5", "--gearbox", gearbox,
                                          "--out", str(directory)])
        if result.exit_code != 0:
            raise SystemExit(result.output)
    made = [rr_figure(collect(SWEEPS["transaxle"]), OUT)[0],
            waterfall_figure(collect(SWEEPS["pair"]), "W5", OUT, fmax_hz=1500.0)[0]]
    names = ["transaxle_rr_vs_temperature.png", "pair_waterfall_W5.png"]
    for path, name in zip(made, names):
        shutil.move(path, OUT / name)
        print(OUT / name)


if __name__ == "__main__":
    main()
