"""What a worker is doing inside one long speed, for the progress lines.

A sweep (parallel/sweep.py) gives each task a directory; while the task runs, the search
code calls `report` with a short text ("exact count of unstable multipliers at kappa =
6.457e+05 N/m (count 45)"), which is
written (at most once a second, atomically) to ``<dir>/<pid>.txt`` with the speed and the
time the speed started. The parent's heartbeat reads the files (`in_flight`) every few
seconds. Where no directory was given (a remote dask worker, a library call) `report`
does nothing; a file that cannot be written is skipped: progress never stops a result.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

_state = {"dir": None, "label": "", "start": 0.0, "written": 0.0}
_THROTTLE = 1.0  # s between writes of one worker


def begin(directory: str | None, label: str) -> None:
    """A task for ``label`` (e.g. "500 rpm") starts in this process."""
    _state.update(dir=directory if directory and os.path.isdir(directory) else None, label=label,
                  start=time.time(), written=0.0)
    report("starting")


def end() -> None:
    """The task is done: its file goes."""
    d = _state["dir"]
    _state["dir"] = None
    if d:
        try:
            os.unlink(Path(d) / f"{os.getpid()}.txt")
        except OSError:
            pass


def report(text: str, force: bool = False) -> None:
    """What the current task is doing now (cheap when nobody listens)."""
    d = _state["dir"]
    if d is None:
        return
    now = time.time()
    if not force and now - _state["written"] < _THROTTLE:
        return
    _state["written"] = now
    target = Path(d) / f"{os.getpid()}.txt"
    tmp = target.with_suffix(".tmp")
    try:
        tmp.write_text(f"{_state['start']}\n{_state['label']}\n{text}\n", encoding="utf-8")
        os.replace(tmp, target)
    except OSError:
        pass


def in_flight(directory: str) -> list[tuple[str, float, str]]:
    """(label, seconds since its start, last text) of every task running now, longest first."""
    out = []
    now = time.time()
    try:
        files = list(Path(directory).glob("*.txt"))
    except OSError:
        return out
    for f in files:
        try:
            start, label, text = f.read_text(encoding="utf-8").splitlines()[:3]
            out.append((label, now - float(start), text))
        except (OSError, ValueError):
            continue
    return sorted(out, key=lambda x: -x[1])
