"""The generated parts of ``docs/gearbox-format.md``: the example and the key tables.

Between ``<!-- generated: NAME -->`` and ``<!-- end generated -->`` the page
holds what :func:`render` writes from the schema and the built-in files, so it
cannot drift from them (``make docs`` rewrites it; a test fails while it is
stale).
"""

import re
from typing import TYPE_CHECKING

from ..excitation import MEASURED_FIELDS, ORDER_FIELDS
from ..lubricant import LUBRICANT_FIELDS
from ..schema import REQUIRED
from .reading import builtin_text

if TYPE_CHECKING:
    from ..schema import Field
from .schema import CASING_FIELDS, CASING_MODE_FIELDS, DRIVELINE_FIELDS, MODEL_FIELDS, SECTIONS

TABLES = {**{f"keys {name}": fields for name, fields in SECTIONS.items()},
          "keys lubricant": LUBRICANT_FIELDS, "keys excitation orders": ORDER_FIELDS,
          "keys excitation measured": MEASURED_FIELDS, "keys model": MODEL_FIELDS,
          "keys driveline": DRIVELINE_FIELDS, "keys casing": CASING_FIELDS,
          "keys casing modes": CASING_MODE_FIELDS}
BLOCK = re.compile(r"(<!-- generated: (?P<name>[^>]+?) -->\n)(?P<body>.*?)(<!-- end generated -->)",
                   re.S)


def key_table(fields: dict[str, "Field"]) -> str:
    """A markdown table of a table's keys: default, what is accepted, why the bounds."""
    rows = ["| key | required / default | accepted | why these bounds |", "|---|---|---|---|"]
    for name, field in fields.items():
        default = ("required" if field.default is REQUIRED
                   else "—" if field.default is None else repr(field.default))
        rows.append(f"| `{name}` | {default} | {field.accepted()} | {field.why} |")
    return "\n".join(rows) + "\n"


def generated(name: str) -> str:
    """The text of one generated block."""
    if name.startswith("example "):
        return f"```toml\n{builtin_text(name.split(' ', 1)[1])}```\n"
    return key_table(TABLES[name])


def render(text: str) -> str:
    """``text`` with every generated block rewritten."""
    return BLOCK.sub(lambda m: m.group(1) + generated(m.group("name")) + m.group(4), text)
