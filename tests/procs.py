"""This machine's live processes, read from /proc (Linux), for the tests on workers."""

from pathlib import Path


def live_processes():
    """(pid, stat fields after "pid (comm)") of every process that is not a zombie.

    The fields start: state, ppid, pgrp, session. Read from /proc rather than
    through multiprocessing: loky's manager thread reaps the workers it kills,
    and a concurrent waitpid then fails with ECHILD, which loky's Popen.poll
    reads as "still running".
    """
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        if fields[0] not in ("Z", "X"):
            yield int(entry.name), fields


def command_line(pid):
    """The command line of ``pid`` as bytes, empty when it is gone."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""
