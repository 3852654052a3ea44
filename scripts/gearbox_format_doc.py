"""Rewrite the generated blocks of docs/gearbox-format.md (``make docs``)."""

from pathlib import Path

from rattle_sweep.gearbox.format_doc import render

PAGE = Path(__file__).resolve().parents[1] / "docs" / "gearbox-format.md"

if __name__ == "__main__":
    PAGE.write_text(render(PAGE.read_text()))
    print(f"wrote {PAGE}")
