"""Output capture: what a C library prints to this process's stdout and stderr, kept in a
file and given back as text (the FMU Container's builder and runtime print there)."""
from __future__ import annotations

import os
import sys
import tempfile


class CapturedOutput:
    """Redirect this process's file descriptors 1 and 2 into a file for the duration of a
    ``with`` block; ``text`` then holds what was printed."""

    text = ""

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self._file = tempfile.TemporaryFile(mode="w+b")
        self._saved = [os.dup(1), os.dup(2)]
        os.dup2(self._file.fileno(), 1)
        os.dup2(self._file.fileno(), 2)
        return self

    def __exit__(self, *exc):
        sys.stdout.flush()
        sys.stderr.flush()
        for fd, saved in zip((1, 2), self._saved):
            os.dup2(saved, fd)
            os.close(saved)
        self._file.seek(0)
        self.text = self._file.read().decode("utf-8", "replace")
        self._file.close()
        return False
