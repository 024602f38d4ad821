"""The native libraries an engine's wheel needs but does not carry, loaded from the wheels
that do.

ecospy's ``libecosc.so`` links against ``libtbb.so.12`` (oneTBB), which the ecospy wheel
leaves out. PyPI's ``tbb`` wheel (a test extra) ships it as a data file, into the ``lib/``
folder of the environment's prefix (a venv's ``lib/``, ``~/.local/lib`` for ``--user``),
which the dynamic loader does not search. Loaded once by its path with ``RTLD_GLOBAL``,
before ecospy loads its own library, it is there when the loader resolves that library's
``DT_NEEDED`` entry by its soname, so nothing is installed by hand.
"""
from __future__ import annotations

import ctypes
import importlib.metadata
import sys
from pathlib import Path

#: the soname ecospy's library asks for, and the distribution that ships it
TBB_SONAME = "libtbb.so.12"
TBB_DISTRIBUTION = "tbb"

_loaded: dict[str, str] = {}


def wheel_library(distribution: str, soname: str) -> Path | None:
    """The file ``soname`` that the installed ``distribution`` put on disk, or None."""
    try:
        files = importlib.metadata.distribution(distribution).files or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == soname:
            path = Path(f.locate()).resolve()
            if path.is_file():
                return path
    return None


def preload_tbb() -> str | None:
    """Load ``libtbb.so.12`` for ecospy, once per process: the ``tbb`` wheel's file when it
    is installed, else whatever the loader finds by itself (Debian's ``libtbb12``). Returns
    the path (or soname) loaded, or None when neither is there: importing ecospy then fails
    with the loader's own message."""
    if TBB_SONAME in _loaded:
        return _loaded[TBB_SONAME]
    if not sys.platform.startswith("linux"):
        return None
    candidates = [str(p) for p in [wheel_library(TBB_DISTRIBUTION, TBB_SONAME)] if p is not None]
    for name in candidates + [TBB_SONAME]:
        try:
            ctypes.CDLL(name, mode=ctypes.RTLD_GLOBAL)
        except OSError:
            continue
        _loaded[TBB_SONAME] = name
        return name
    return None
