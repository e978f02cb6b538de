"""The bake's progress bar: one line on stderr, redrawn in place, cleared at the end (as the
``mirrorbake`` command's). Only on a terminal: not when stderr is a file or pipe, not in a
Jupyter notebook (whose stderr is not a terminal either)."""

from __future__ import annotations

import sys
import time
from typing import Optional, TextIO


def progress_enabled(stream: Optional[TextIO] = None) -> bool:
    """Whether a progress bar should be drawn on ``stream`` (default: ``sys.stderr``)."""
    stream = sys.stderr if stream is None else stream
    try:
        if not stream.isatty():
            return False
    except (AttributeError, ValueError):
        return False
    # An IPython kernel's streams are not terminals, but be sure: no bars in notebooks.
    return "ipykernel" not in sys.modules


class ProgressBar:
    """A tqdm-style bar: ``label [=====>    ] done/total elapsed eta``; callable as
    ``bar.update(done, total)``, then ``bar.close()``."""

    width = 30

    def __init__(self, label: str, stream: Optional[TextIO] = None) -> None:
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.start = time.monotonic()
        self._last = ""

    def update(self, done: int, total: int) -> None:
        elapsed = time.monotonic() - self.start
        share = done / total if total else 1.0
        filled = int(self.width * share)
        arrow = ">" if 0 < filled < self.width else ""
        bar = "=" * max(filled - len(arrow), 0) + arrow
        eta = f"eta {elapsed / share - elapsed:5.1f} s" if 0 < share < 1 else ""
        line = f"{self.label} [{bar:<{self.width}}] {done}/{total} {elapsed:5.1f} s {eta}"
        if line != self._last:
            self.stream.write("\r" + line)
            self.stream.flush()
            self._last = line

    def close(self) -> None:
        if self._last:
            self.stream.write("\r" + " " * len(self._last) + "\r")
            self.stream.flush()
            self._last = ""
