"""A README section between two markers, rewritten in place (the benchmarks' tables)."""


def replace_section(text: str, begin: str, end: str, lines: list[str],
                    before: str = "## Targets") -> str:
    """``text`` with the lines between ``begin`` and ``end`` replaced by ``lines``.

    A text without the markers gets the section inserted before the heading
    ``before``, or appended when it has none.
    """
    block = "\n".join([begin, *lines, end])
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        return head + block + rest.split(end, 1)[1]
    if before in text:
        return text.replace(before, block + "\n\n" + before, 1)
    return text + "\n" + block + "\n"
