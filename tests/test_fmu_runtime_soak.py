"""The short version of the soak (tests/soak.py, run by hand with 100 runs and 10,000 fuzzed
sequences): repeated ``quadfmu run`` of a scenario with variants gives its true exit code
every time, and the compliance fuzz over every FMU finds no crash and exits cleanly."""
from __future__ import annotations

from pathlib import Path

import pytest

from quadfmu.fmus import build
from tests import soak

pytestmark = pytest.mark.slow

HERE = Path(__file__).resolve().parent


def test_repeated_runs_of_a_scenario_with_variants_give_their_true_exit_code():
    r = soak.soak_runs(2, HERE.parent / "scenarios" / "bias-xz.toml", jobs=1, quadfmu=soak._quadfmu_command(None))
    assert r["passed"], r
    # bias-xz meets every criterion (docs/scenarios.md): its true exit code is 0
    assert r["exit_codes"] == {0: 2}, r


def test_fuzz_over_every_fmu_at_small_scale():
    r = soak.soak_fuzz(70, jobs=2)
    assert r["fmus"] == len(build.SLAVES)
    assert r["passed"], r["failed"]
    assert r["sequences"] >= 70
