"""One Ctrl-C stops a training run within a step, wherever it lands.

Python delivers SIGINT as a KeyboardInterrupt in whatever frame runs, and some frames swallow it
(an exception raised inside a callback that the interpreter calls for torch's compiler is printed
as "Exception ignored" and dropped), so a run could train on after Ctrl-C. The handler here also
sets a flag, and the training loops call :func:`check` at every environment step: an interrupt
that was swallowed is raised again there, at a safe point, and the command ends in one line
saying which checkpoint was kept (:func:`kept`).
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path

requested = False
_kept: tuple[Path, int] | None = None


def _handler(signum, frame) -> None:
    global requested
    requested = True
    raise KeyboardInterrupt


def install() -> None:
    """Route SIGINT through the flag (main thread only, where signals are delivered), for a
    command that starts now: nothing requested, nothing kept yet."""
    global requested, _kept
    requested, _kept = False, None
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def check() -> None:
    """Raise the interrupt a callback swallowed, at a safe point of a training loop."""
    if requested:
        raise KeyboardInterrupt


def note_kept(path: Path, episode: int) -> None:
    """A training run wrote its checkpoint: an interrupt after this resumes from ``episode``."""
    global _kept
    _kept = (Path(path), episode)


def kept() -> str:
    """What an interrupted run kept, for its one-line message."""
    if _kept is None:
        return "no checkpoint was written yet: the same command starts the run afresh"
    path, episode = _kept
    return f"the checkpoint after episode {episode} is kept ({path}): the same command resumes from it"
