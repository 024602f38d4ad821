"""Run a command on this machine as if no Python were installed on it.

A mount namespace (``unshare --mount --fork``, root only) binds an empty folder over every
Python prefix (pyenv's root, this interpreter's base and virtual environment,
``/usr/lib/python3*``, ``/usr/local``) and an empty file over every Python executable and
shared libpython (``/usr/bin/python3*``, ``/usr/lib/<multiarch>/libpython3*``), and the
command gets ``PYTHONHOME``, ``PYTHONPATH`` and other ``PYTHON*`` variables that point at
nonsense (or, given ``poison``, at a folder whose modules must never be imported). A prefix
that is the system's own (``/usr`` for Debian's ``/usr/bin/python3``, or ``/``) is never
hidden whole, only its Python parts above. The command first checks that the building
Python's libpython is gone; if it is still there it exits 97.
"""
from __future__ import annotations

import atexit
import glob
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

HIDDEN_CHECK_FAILED = 97


#: prefixes that hold the system itself (the shell, the C library): never hidden whole
SYSTEM_PREFIXES = ("/", "/usr")


def _pyenv_root(base_prefix: str) -> str | None:
    parts = Path(base_prefix).parts
    if ".pyenv" in parts:
        return str(Path(*parts[:parts.index(".pyenv") + 1]))
    return None


def prefixes(base_prefix: str | None = None, prefix: str | None = None) -> tuple[list[str], list[str]]:
    """(folders, files) to hide, for the Python whose prefixes these are (this one's by
    default). A system prefix is left out: its Python lives in the globs below."""
    base_prefix = sys.base_prefix if base_prefix is None else base_prefix
    prefix = sys.prefix if prefix is None else prefix
    dirs = [d for d in (_pyenv_root(base_prefix), base_prefix, prefix, "/usr/local")
            if d and os.path.realpath(d) not in SYSTEM_PREFIXES]
    dirs += glob.glob("/usr/lib/python3*")
    files = glob.glob("/usr/bin/python3*") + glob.glob("/usr/lib/*/libpython3*") + glob.glob("/usr/lib/libpython3*")
    seen, out = set(), []
    for d in dirs:
        d = os.path.realpath(d)
        if os.path.isdir(d) and d not in seen and not any(d.startswith(s + "/") for s in seen):
            seen.add(d)
            out.append(d)
    targets = sorted({os.path.realpath(f) for f in files if os.path.isfile(f)})
    return out, [f for f in targets if not any(f.startswith(d + "/") for d in out)]


def libpython() -> str:
    """This interpreter's shared libpython (``LIBDIR/INSTSONAME``: pyenv's ``<prefix>/lib``,
    Debian's ``/usr/lib/<multiarch>``), or "" for a Python built without one."""
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if libdir and soname and Path(libdir, soname).is_file() and ".so" in soname:
        return str(Path(libdir, soname))
    return next((str(p) for p in Path(sys.base_prefix, "lib").glob("libpython3*.so*")), "")


def available() -> str | None:
    """None when the namespace can be made here, else the one-line reason it cannot."""
    exe = shutil.which("unshare")
    if exe is None:
        return "no unshare command (util-linux)"
    try:
        p = subprocess.run([exe, "--mount", "--fork", "true"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"unshare --mount failed: {e}"
    if p.returncode != 0:
        return f"unshare --mount is not permitted here ({(p.stderr.strip().splitlines() or ['no output'])[-1]})"
    return None


def environment(poison: Path | None = None) -> dict[str, str]:
    """A clean environment whose PYTHON* variables would mislead an interpreter that read them."""
    junk = str(poison) if poison else "/nonexistent/python-home"
    return {"PATH": "/usr/bin:/bin", "PYTHONHOME": junk, "PYTHONPATH": junk, "PYTHONSTARTUP": junk,
            "PYTHONPLATLIBDIR": "nonsense", "PYTHONEXECUTABLE": junk, "PYTHONUSERBASE": junk,
            "PYTHONSAFEPATH": "", "PYTHONWARNINGS": "error::nonsense"}


_EMPTY: list[Path] = []


def _empty() -> tuple[Path, Path]:
    """An empty folder and an empty file to bind over what is hidden (made once per process)."""
    if not _EMPTY:
        d = Path(tempfile.mkdtemp(prefix="quadfmu-hidden-"))
        (d / "dir").mkdir()
        (d / "file").write_text("")
        atexit.register(shutil.rmtree, d, True)
        _EMPTY.append(d)
    return _EMPTY[0] / "dir", _EMPTY[0] / "file"


def command(cmd: list[str]) -> list[str]:
    """``cmd`` wrapped so that it runs with every Python of the machine hidden."""
    dirs, files = prefixes()
    empty_dir, empty_file = _empty()
    lib = libpython()
    script = ["set -e", "mount --make-rprivate / 2>/dev/null || true"]
    script += [f"mount --bind {shlex.quote(str(empty_dir))} {shlex.quote(d)}" for d in dirs]
    script += [f"mount --bind {shlex.quote(str(empty_file))} {shlex.quote(f)}" for f in files]
    if lib:
        script.append(f"[ -s {shlex.quote(lib)} ] && exit {HIDDEN_CHECK_FAILED} || true")
    script.append('exec "$@"')
    return [shutil.which("unshare") or "unshare", "--mount", "--fork", "/bin/sh", "-c", "\n".join(script),
            "sh", *map(str, cmd)]


def run(cmd: list[str], poison: Path | None = None, timeout: float = 300, env_extra: dict | None = None,
        cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = environment(poison)
    env.update(env_extra or {})
    return subprocess.run(command(cmd), env=env, capture_output=True, text=True, timeout=timeout, cwd=cwd)
