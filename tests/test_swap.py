"""Swapping a foreign FMU into a slot: ``quadfmu slot SLOT FILE.fmu --write`` writes the shipped
counterpart scenarios, ``Scenario.swap`` makes the same system, and a scenario whose FMU lacks
(or leaves unconnected) a required port of its slot is refused before the run, in one line
naming the port. The native counterparts are built with the machine's C compiler."""
from __future__ import annotations

import io
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import quadfmu
from quadfmu import api
from quadfmu.interop import counterparts as cp

pytestmark = pytest.mark.interop

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
#: the shipped scenario, the slot, the counterpart, the scenario it extends
WRITTEN = [("lemniscate-counterpart-plant", "plant", "CounterpartPlant", "lemniscate"),
           ("step-2-2-2-counterpart-attitude", "attitude", "CounterpartAttitude", "step-2-2-2-split")]


@pytest.fixture(scope="module")
def native():
    try:
        return api.counterpart_fmus()
    except api.UsageError as e:
        pytest.skip(str(e))


def quadfmu_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "quadfmu", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def one_line(r) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


@pytest.mark.parametrize("name, slot, model, base", WRITTEN)
def test_quadfmu_slot_write_writes_the_shipped_counterpart_scenario(native, tmp_path, name, slot, model, base):
    """In a copy of the scenarios folder, `quadfmu slot SLOT COUNTERPART.fmu --write NAME.toml
    --scenario BASE.toml` writes the shipped file byte for byte (the FMU named by its model: it is
    the one the application builds), and exits 0."""
    folder = tmp_path / "scenarios"
    shutil.copytree(SCENARIOS, folder, ignore=shutil.ignore_patterns("__pycache__", "*.py"))
    (folder / f"{name}.toml").unlink()
    r = quadfmu_cli("slot", slot, native[model], "--write", f"{name}.toml", "--scenario", f"{base}.toml", cwd=folder)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"wrote {name}.toml" in r.stdout
    assert (folder / f"{name}.toml").read_text() == (SCENARIOS / f"{name}.toml").read_text()


def test_scenario_swap_makes_the_system_the_written_scenario_describes(native):
    """load_scenario("lemniscate").swap("plant", "CounterpartPlant") is lemniscate-counterpart-plant:
    the same FMUs, connections, metrics, criteria, plots, record and abort guard."""
    swapped = quadfmu.load_scenario("lemniscate").swap("plant", "CounterpartPlant").spec
    written = quadfmu.load_scenario("lemniscate-counterpart-plant").spec
    for key in ("fmus", "connections", "metrics", "criteria", "plots", "record", "abort", "agree", "events"):
        assert getattr(swapped, key) == getattr(written, key), key
    assert swapped.fmus["controller"].algorithms == {"jacobi": {"horizon": 3, "preview": 2}}
    assert swapped.fmus["sequencer"].algorithms == {"jacobi": {"lead": 2}}


def test_scenario_swap_refuses_what_it_cannot_do_with_one_line(native):
    sc = quadfmu.load_scenario("lemniscate")
    with pytest.raises(quadfmu.InputError) as e:
        sc.copy().swap("plant", native["CounterpartPlant"], adapter=False)
    assert "the port(s) T, tau, p, v, q, w" in str(e.value) and "need the conventions adapter" in str(e.value)
    with pytest.raises(quadfmu.InputError, match=r"required port\(s\) T, tau, p, v, q, w cannot be matched"):
        sc.copy().swap("plant", native["CounterpartAttitude"])
    with pytest.raises(quadfmu.InputError, match=r"no FMU of the scenario fills the attitude slot"):
        sc.copy().swap("attitude", "CounterpartAttitude")
    with pytest.raises(quadfmu.InputError, match=r"'NoSuchModel' is neither an .fmu file nor a model"):
        sc.copy().swap("plant", "NoSuchModel")
    with pytest.raises(quadfmu.InputError, match=r"unknown slot 'wing'"):
        sc.copy().swap("wing", "CounterpartPlant")
    with pytest.raises(quadfmu.InputError, match=r"adapter parameters for conventions_wing"):
        sc.copy().swap("plant", "CounterpartPlant", adapter={"conventions_wing": {"arm": 0.2}})


def test_adapter_parameters_and_the_fmus_own_go_into_the_scenario(native):
    sc = quadfmu.load_scenario("lemniscate").swap("plant", "CounterpartPlant", parameters={"rtol": 1e-9},
                                                  adapter={"conventions_command": {"arm": 0.2, "config": "plus"}})
    assert sc.get("plant.rtol") == 1e-9 and sc.get("conventions_command.arm") == 0.2
    assert sc.get("conventions_command.config") == "plus" and sc.get("conventions_command.k_f") == 1e-5


def test_bad_input_to_slot_write_is_one_line_and_exit_2(native, tmp_path):
    out = tmp_path / "x.toml"
    for args, needle in (
            (("plant", native["CounterpartPlant"], "--write", out, "--scenario", "nosuch"), "nosuch: file not found"),
            (("attitude", native["CounterpartAttitude"], "--write", out), "no FMU of the scenario fills the attitude slot"),
            (("plant", native["CounterpartPlant"], "--write", tmp_path / "x.txt"), "name ends in .toml"),
            (("plant", native["CounterpartPlant"], "--write", out, "--instance", "wing"), "no FMU 'wing'")):
        r = quadfmu_cli("slot", *args)
        assert r.returncode == 2 and needle in one_line(r), (args, r.stderr)
        assert not out.exists()


def test_a_required_port_the_fmu_lacks_is_exit_1_and_nothing_is_written(native, tmp_path):
    out = tmp_path / "x.toml"
    r = quadfmu_cli("slot", "plant", native["CounterpartAttitude"], "--write", out)
    assert r.returncode == 1 and "required port(s) missing: T, tau" in r.stdout and "not written" in r.stdout
    assert not out.exists()


def test_a_scenario_whose_fmu_lacks_a_required_port_fails_in_one_line_naming_it(native, tmp_path):
    """quadfmu run: a plant slot holding the attitude counterpart (it has no thrust input) is exit 2,
    before any FMU is instantiated, naming the port; so is the counterpart plant whose rotor-speed
    inputs nothing feeds."""
    lacks = tmp_path / "lacks.toml"
    lacks.write_text(f'extends = "{SCENARIOS / "lemniscate.toml"}"\n[fmus.plant]\nfmu = "CounterpartAttitude"\n')
    r = quadfmu_cli("run", lacks, "--out", tmp_path / "o1", "--no-plots")
    assert r.returncode == 2
    assert one_line(r) == (f"{lacks}: fmus.plant: CounterpartAttitude (CounterpartAttitude.fmu) lacks the plant "
                           "slot's required port 'T' (total thrust command along body -z, clipped to [0, T_max])")
    loose = tmp_path / "loose.toml"
    text = (SCENARIOS / "lemniscate-counterpart-plant.toml").read_text()
    text = re.sub(r'  \{ from = "conventions_command\.out_omega_\d", to = "plant\.omega\[\d\]" \},\n', "", text)
    loose.write_text(text.replace('extends = "lemniscate.toml"', f'extends = "{SCENARIOS / "lemniscate.toml"}"'))
    r = quadfmu_cli("run", loose, "--out", tmp_path / "o2", "--no-plots")
    assert r.returncode == 2
    assert one_line(r).startswith(f"{loose}: fmus.plant: the plant slot's required port 'T' is CounterpartPlant's "
                                  "omega[1], omega[2], omega[3], omega[4], and omega[1], omega[2], omega[3], "
                                  "omega[4] are not connected")


def test_a_plant_that_declares_no_output_dependencies_is_written_with_feedthrough_false(native, tmp_path):
    """The counterpart plant with its ModelStructure/Outputs dependencies left out (as a tool that
    does not write them exports it), in the loop of the two controller FMUs (lemniscate-split): the
    written scenario says feedthrough = false, and quadfmu's Gauss-Seidel master orders the loop and
    flies it as with the declared dependencies, bit for bit; without it the loop is refused as an
    algebraic loop (FMI 2.0 reads the missing attribute as every output depending on every input)."""
    stripped = tmp_path / "NoDependencies.fmu"
    with zipfile.ZipFile(native["CounterpartPlant"]) as zin, zipfile.ZipFile(stripped, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb' dependencies="[^"]*"', b"", data)
            zout.writestr(item, data)
    out = tmp_path / "nodeps.toml"
    r = quadfmu_cli("slot", "plant", stripped, "--write", out, "--scenario", "lemniscate-split")
    assert r.returncode == 0, r.stdout + r.stderr
    text = out.read_text()
    assert "feedthrough = false" in text and 'fmu = "NoDependencies.fmu"' in text
    sc = quadfmu.load_scenario(out)
    declared = quadfmu.load_scenario("lemniscate-split").swap("plant", native["CounterpartPlant"])
    a = quadfmu.run(_first_seconds(sc, 7.0))
    b = quadfmu.run(_first_seconds(declared, 7.0))
    assert a.status == b.status == "completed" and a.raw.order == b.raw.order
    assert all((a.signals[k] == b.signals[k]).all() for k in b.signals)
    sc.spec.fmus["plant"].feedthrough = None           # as the model description says
    with pytest.raises(quadfmu.InputError, match=r"algebraic loop controller -> conventions_command -> plant -> conventions_state -> controller"):
        quadfmu.run(sc)


def _first_seconds(sc, seconds: float):
    """The scenario's first seconds, with the metrics and criteria (whose windows lie later) left out."""
    import dataclasses
    spec = dataclasses.replace(sc.spec, stop_time=seconds, metrics={}, criteria=[], claims=[], plots=[])
    return api.Scenario(spec)


def test_writing_from_a_scenario_with_variants_flies_one_system(native, tmp_path):
    """step-2-2-2 compares variants; the written scenario drops them and its comparison, and reads back."""
    out = tmp_path / "step.toml"
    r = quadfmu_cli("slot", "plant", native["CounterpartPlant"], "--write", out, "--scenario", "step-2-2-2")
    assert r.returncode == 0, r.stdout + r.stderr
    text = out.read_text()
    assert "variants = { remove = true }" in text and 'remove = true' in text.split("[[comparisons]]")[1]
    sc = quadfmu.load_scenario(out)
    assert sc.variants == [] and sc.spec.comparisons == [] and sc.fmus["plant"] == "CounterpartPlant"
