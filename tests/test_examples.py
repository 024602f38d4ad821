"""The scripts of examples/ run (briefly: few step sizes, few samples, in-process where they
can), need nothing beyond the main install, and show what they say they show."""
from __future__ import annotations

import ast
import csv
import importlib.util
import re
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
MAIN_INSTALL = {"quadfmu", "numpy", "matplotlib"}      # pyproject.toml's dependencies used here


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.\d+(?:e-?\d+)?", line)]


def test_the_examples_import_only_the_standard_library_and_the_main_install():
    scripts = sorted(EXAMPLES.glob("*.py"))
    assert [p.stem for p in scripts] == ["fly_lemniscate", "mass_monte_carlo", "step_sizes"]
    for path in scripts:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                names.add((node.module or "").split(".")[0])
        extra = names - MAIN_INSTALL - set(sys.stdlib_module_names)
        assert not extra, f"{path.name} imports {sorted(extra)}"
        assert ast.get_docstring(tree), f"{path.name} says what it shows"


def test_fly_lemniscate_prints_the_exact_model_precision_and_draws_the_error(tmp_path, capsys):
    assert _load("fly_lemniscate").main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    rmse = _numbers(next(l for l in out if l.startswith("RMSE from 15 s")))
    lap1 = _numbers(next(l for l in out if "first lap" in l))
    lap2 = _numbers(next(l for l in out if "second lap" in l))
    # an exact model without noise: millimetres, and the error keeps decaying (Theorem 4)
    assert len(rmse) == 3 and max(rmse) < 5.0
    assert all(b < a / 10 for a, b in zip(lap1, lap2))
    assert (tmp_path / "lemniscate_error.png").stat().st_size > 10_000


def test_step_sizes_shows_our_law_reaching_5_cm_before_the_componentwise_one(capsys):
    assert _load("step_sizes").main(["--step-sizes", "0.01", "0.005", "--stop-time", "12"]) == 0
    out = capsys.readouterr().out
    verdicts = re.findall(r"^h = ([0-9.]+) s: (.*)$", out, flags=re.M)
    assert [h for h, _ in verdicts] == ["0.01", "0.005"]
    for _, verdict in verdicts:                        # Fig. 10: ours settles first
        assert verdict.startswith("ours first"), verdict
        ours, base = _numbers(verdict)
        assert ours < base <= 12.0


@pytest.mark.slow
def test_mass_monte_carlo_sweeps_the_mass_and_the_error_grows_with_the_mass_error(quad_fmus, tmp_path,
                                                                                  capsys):
    out_dir = tmp_path / "mc"
    assert _load("mass_monte_carlo").main(["--samples", "3", "--workers", "1", "--out", str(out_dir)]) == 0
    lines = [l for l in capsys.readouterr().out.splitlines() if re.match(r"^\s+0\.\d{4}\s", l)]
    assert len(lines) == 3
    with open(out_dir / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted(float(r["plant.m"]) for r in rows) == pytest.approx([_numbers(l)[0] for l in lines],
                                                                     abs=5e-5)
    runs = sorted((abs(float(r["plant.m"]) - 0.55), float(r["metric:final_error_m"])) for r in rows)
    assert all(0.5 <= float(r["plant.m"]) <= 0.6 for r in rows)
    # the controller's 0.55 kg against the plant's: the largest mass error leaves the largest error
    assert runs[-1][1] == max(e for _, e in runs)
