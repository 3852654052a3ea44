"""The one exception type for bad input: it names the field and what is accepted."""

from collections.abc import Iterable

Problem = tuple[str, str]  # (field, message)


class InputError(ValueError):
    """Bad user input. ``str(err)`` is one line per problem, each naming its field.

    Parameters
    ----------
    problems : list of (field, message)
        ``field`` is a dotted path such as ``meshes.3rd.backlash_um``.
    """

    def __init__(self, problems: Problem | Iterable[Problem]) -> None:
        if isinstance(problems, tuple) and len(problems) == 2 and isinstance(problems[0], str):
            problems = [problems]
        self.problems: list[Problem] = list(problems)
        super().__init__("\n".join(f"{field}: {msg}" for field, msg in self.problems))


def require(problems: list[Problem], ok: bool, field: str, msg: str) -> bool:
    """Append ``(field, msg)`` to ``problems`` unless ``ok``; return ``ok``."""
    if not ok:
        problems.append((field, msg))
    return ok


class Terminated(KeyboardInterrupt):
    """SIGTERM received (a batch scheduler, ``timeout``, a plain ``kill``).

    A KeyboardInterrupt, so that it stops a sweep on Ctrl-C's path: workers
    stopped, finished cases kept, lock released.
    """


class StorageError(InputError):
    """A result file could not be written (read-only directory, full disk)."""
