"""The PNG twin of the HTML page's sound figure: loudness and sharpness against the first axis.

``report DIR --plots`` draws it as ``DIR/figures/sound.png`` when the sweep ran
with ``--audio`` (matplotlib, through :mod:`rattle_sweep.report.plots`' helpers).
"""

from pathlib import Path
from typing import TYPE_CHECKING

from .html import SOUND_COLUMNS, _sound
from .results import axis_label

if TYPE_CHECKING:
    from .results import SweepResults


def sound_figure(results: "SweepResults", out_dir: str | Path) -> tuple[Path | None, str | None]:
    """``(path, note)``: loudness N5 and sharpness per channel; ``(None, note)`` without sound."""
    from .plots import _figure, _save

    sound = _sound(results)
    if sound is None:
        return None, "no sound figure: the sweep ran without --audio"
    key = results.primary
    x_of = results.cases.set_index("case_id")[key]
    fig, axes = _figure(8.0, 6.0, rows=2, sharex=True)
    for ax, (col, what, unit) in zip(axes, SOUND_COLUMNS[:2]):
        for channel in dict.fromkeys(sound.channel):
            rows = sound[sound.channel == channel].assign(x=lambda f: f.case_id.map(x_of))
            rows = rows.sort_values("x")
            ax.plot(rows.x, rows[col], "o-", label=channel)
        ax.set_ylabel(f"{what} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[0].set_title(f"sound at {sound.distance_m.iloc[0]:g} m ({sound.source.iloc[0]})",
                      fontsize=9)
    axes[-1].set_xlabel(axis_label(key))
    return _save(fig, Path(out_dir) / "sound.png"), None
