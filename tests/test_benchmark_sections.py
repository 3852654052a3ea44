"""benchmarks/sections.py: the README sections the benchmarks rewrite."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

from sections import replace_section  # noqa: E402

B, E = "<!-- x: begin -->", "<!-- x: end -->"


def test_the_section_between_the_markers_is_replaced_and_the_rest_kept():
    text = f"# T\n\nbefore\n{B}\nold 1\nold 2\n{E}\nafter\n"
    assert replace_section(text, B, E, ["new"]) == f"# T\n\nbefore\n{B}\nnew\n{E}\nafter\n"


def test_a_text_without_markers_gets_the_section_before_the_heading_or_at_the_end():
    assert replace_section("# T\n\n## Targets\nrows\n", B, E, ["a", "b"]) == (
        f"# T\n\n{B}\na\nb\n{E}\n\n## Targets\nrows\n")
    assert replace_section("# T\n", B, E, ["a"]) == f"# T\n\n{B}\na\n{E}\n"
