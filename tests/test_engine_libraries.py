"""The independent engines (libcosim, Ecos) load from what `pip install '.[test]'` installs and
the C runtime every Linux has: no system package installed by hand (Ecos's libtbb.so.12 comes
from the tbb wheel, loaded by quadfmu.interop.native before ecospy).

A fresh process loads both engines as `quadfmu masters` does; every shared library mapped
after that and not before is a file of a distribution that the test extra requires (the
engines' wheels and tbb), a part of glibc and the GCC runtime, or one of Python's own
extension modules and the compression libraries they link.
"""
from __future__ import annotations

import importlib.metadata
import json
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from quadfmu.interop import native

from tests import engines

pytestmark = pytest.mark.interop

#: the C and C++ runtime of any Linux system (glibc, libstdc++, libgcc_s, libatomic), and the
#: compression libraries CPython's own modules (zlib, _bz2, _lzma) link against
C_RUNTIME = re.compile(r"^(libc|libm|libdl|librt|libpthread|libstdc\+\+|libgcc_s|libatomic|ld-linux-x86-64"
                       r"|ld-linux-aarch64|libz|libbz2|liblzma)\.so(\.\d+)*$")

_PROBE = """
import json, sys
def libs():
    out = set()
    for line in open("/proc/self/maps"):
        parts = line.split(None, 5)
        if len(parts) == 6 and ".so" in parts[5]:
            out.add(parts[5].strip())
    return out
from quadfmu.interop import masters
before = libs()
status = {e: masters.engine_available(e) for e in ("libcosim", "ecos")}
print(json.dumps({"status": status, "new": sorted(libs() - before)}))
"""


def _owners() -> dict[Path, str]:
    """Installed file -> its distribution's normalised name, for every distribution here."""
    out = {}
    for dist in importlib.metadata.distributions():
        name = re.sub(r"[-_.]+", "-", dist.metadata["Name"]).lower()
        for f in dist.files or ():
            if ".so" in f.name:
                out[Path(f.locate()).resolve()] = name
    return out


def _test_extra() -> set[str]:
    """The distributions quadfmu's `test` extra requires, normalised."""
    names = set()
    for req in importlib.metadata.requires("quadfmu") or ():
        if re.search(r"""extra\s*==\s*["']test["']""", req):
            names.add(re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.-]+", req).group(0)).lower())
    return names


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the engines' native libraries: Linux only")
def test_the_engines_load_from_the_test_extras_wheels_and_the_c_runtime_alone():
    env = {k: v for k, v in os.environ.items() if k not in ("LD_LIBRARY_PATH", "LD_PRELOAD")}
    p = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    probe = json.loads(p.stdout)
    for engine, (ok, why) in probe["status"].items():
        if not ok:
            engines.require(engine)        # fails naming the install command (or skips, opted out)
    extra = _test_extra()
    assert {"ecospy", "libcosimpy", "tbb"} <= extra, extra
    owners = _owners()
    stdlib = Path(sysconfig.get_config_var("DESTSHARED")).resolve()     # Python's extension modules
    foreign = []
    for lib in map(Path, probe["new"]):
        owner = owners.get(lib.resolve())
        if owner is None and not C_RUNTIME.match(lib.name) and stdlib not in lib.resolve().parents:
            foreign.append(f"{lib} (no distribution)")
        elif owner is not None and owner not in extra:
            foreign.append(f"{lib} (from {owner}, not in the test extra)")
    assert not foreign, foreign
    tbb = [Path(x) for x in probe["new"] if Path(x).name.startswith("libtbb.so")]
    assert len(tbb) == 1 and owners.get(tbb[0].resolve()) == "tbb", probe["new"]
    assert tbb[0].resolve() == native.wheel_library("tbb", native.TBB_SONAME)
