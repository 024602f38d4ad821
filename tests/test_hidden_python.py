"""tests/hidden_python.py hides every Python of the machine and nothing else: under Debian's
/usr/bin/python3 (prefix /usr) the system stays usable and only its Python is gone."""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests import hidden_python

ROOT = Path(__file__).resolve().parent.parent
MULTIARCH = sysconfig.get_config_var("MULTIARCH") or "x86_64-linux-gnu"
#: what any command needs from the system: the shell, the C library's folder, env
SYSTEM = ["/bin/sh", "/usr/bin/env", f"/usr/lib/{MULTIARCH}", "/usr/lib", "/usr/bin", "/etc"]


def _covers(folder: str, path: str) -> bool:
    folder, path = os.path.realpath(folder), os.path.realpath(path)
    return path == folder or path.startswith(folder.rstrip("/") + "/")


@pytest.mark.parametrize("base_prefix, prefix", [("/usr", "/usr"), ("/usr", "/tmp/a-venv"), ("/", "/")])
def test_a_system_prefix_is_never_hidden_whole(base_prefix, prefix):
    dirs, files = hidden_python.prefixes(base_prefix=base_prefix, prefix=prefix)
    hidden = [(d, s) for d in dirs for s in SYSTEM if _covers(d, s)]
    assert not hidden, hidden
    assert not [f for f in files if os.path.realpath(f) in map(os.path.realpath, SYSTEM)]


_UNDER_DEBIAN = f"""
import sys
sys.path.insert(0, {str(ROOT)!r})
from tests import hidden_python
assert sys.base_prefix == "/usr", sys.base_prefix
lib = hidden_python.libpython()
script = ("test -x /usr/bin/env && ls /usr/lib/{MULTIARCH} >/dev/null && "
          "test ! -s " + lib + " && ! /usr/bin/python3 -c pass 2>/dev/null && echo only-python-hidden")
p = hidden_python.run(["/bin/sh", "-c", script], timeout=60)
print(p.returncode, p.stdout.strip(), p.stderr.strip()[-300:])
"""


def test_under_debians_python_the_namespace_hides_its_python_and_keeps_the_system():
    """Run by /usr/bin/python3 itself: in the namespace the shell, /usr/bin/env and the C
    library's folder are there, Debian's libpython is empty and its python3 cannot start."""
    debian = Path("/usr/bin/python3")
    if not debian.is_file():
        pytest.skip("no /usr/bin/python3 (Debian's python3 package) on this machine")
    q = subprocess.run([str(debian), "-c", "import sys; print(sys.base_prefix)"], capture_output=True, text=True)
    if q.stdout.strip() != "/usr":
        pytest.skip(f"/usr/bin/python3 has prefix {q.stdout.strip() or q.stderr.strip()!r}, not /usr")
    why = hidden_python.available()
    if why:
        pytest.skip(why)
    env = {"PATH": "/usr/bin:/bin"}
    p = subprocess.run([str(debian), "-c", _UNDER_DEBIAN], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "0 only-python-hidden", p.stdout
