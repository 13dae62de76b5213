"""The one-line progress bar the long commands (paper, report) draw on stderr."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal, one line per step otherwise)."""

    def __init__(self, stream=None, width: int = 28):
        stream = stream if stream is not None else sys.stderr
        self.stream, self.width, self.start = stream, width, time.perf_counter()
        self.tty = bool(getattr(stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int, label: str) -> None:
        filled = int(round(self.width * done / max(total, 1)))
        bar = "#" * filled + "-" * (self.width - filled)
        line = f"[{bar}] {done:2d}/{total} {time.perf_counter() - self.start:5.1f} s  {label}"
        if self.tty:
            self.stream.write("\r" + line.ljust(80) + ("\n" if done == total else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
