"""Conversions on connections in the SSP archive (ssc:LinearTransformation) and which engines apply
them. The probe (tests/ssp_scenarios/linear-transformation.toml) sends the reference's position to
the conventions adapter, whose state path with its defaults gives out_p = in_p: x with factor 2 and
offset 0.5, y with factor -1. Each engine runs the plain archive as its user runs it, and its record
says what it did: out_p_x = 2 p_d_x + 0.5 (it applies the conversion) or out_p_x = p_d_x (it ignores
it), to the last bits, at the same point or one point later (the engines' own labelling of the
samples). docs/interop.md's table is what ``python -m pytest -s tests/test_linear_transformation.py``
prints; the test asserts it."""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadfmu.interop import masters, ssp
from quadfmu.orchestrator import read_scenario, run_scenario

from tests import engines

pytestmark = pytest.mark.interop

PROBE = Path(__file__).resolve().parent / "ssp_scenarios" / "linear-transformation.toml"
X, Y = (2.0, 0.5), (-1.0, 0.0)           # the probe's (factor, offset) on p_d_x and p_d_y
#: what each engine does with the archive's ssc:LinearTransformation (docs/interop.md)
DOCUMENTED = {"libcosim": "applies", "ecos": "applies", "omsimulator": "ignores",
              "container (its own SSP reader)": "ignores", "fmpy (simulate_ssp)": "ignores"}


@pytest.fixture(scope="module")
def probe_archive(quad_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("lt") / "linear-transformation.ssp"
    ssp.export_ssp(read_scenario(PROBE), out, resolver=quad_fmus)
    return out


def verdict(x: np.ndarray, y: np.ndarray, factor: float, offset: float) -> tuple[str, float]:
    """"applies" when y is factor x + offset, "ignores" when y is x (at the same sample or one
    later), with the residual; "neither" otherwise."""
    out = []
    for lag in (0, 1):
        a, b = (x, y) if lag == 0 else (x[:-1], y[1:])
        out.append(("applies", float(np.max(np.abs(b - (a * factor + offset))))))
        out.append(("ignores", float(np.max(np.abs(b - a)))))
    best = min(out, key=lambda v: v[1])
    scale = max(1.0, float(np.max(np.abs(x))))
    return best if best[1] <= 1e-9 * scale else ("neither", best[1])


def test_the_archive_carries_the_factor_and_offset_as_ssc_linear_transformation(probe_archive):
    """Schema-valid; the two converted connections have ssc:LinearTransformation with the scenario's
    factor and offset, the third none; read back, and by fmpy's independent SSD reader."""
    assert ssp.validate_ssd(probe_archive) == []
    with zipfile.ZipFile(probe_archive) as zf:
        text = zf.read("SystemStructure.ssd").decode()
    assert text.count("<ssc:LinearTransformation") == 2
    assert '<ssc:LinearTransformation factor="2.0" offset="0.5"' in text
    exp = ssp.read_experiment(probe_archive)
    got = dict(zip(exp.connections, exp.transformations))
    assert got == {("reference", "p_d_x", "adapter", "in_p_x"): X, ("reference", "p_d_y", "adapter", "in_p_y"): Y,
                   ("reference", "p_d_z", "adapter", "in_p_z"): (1.0, 0.0)}


def test_quadfmus_master_applies_them(quad_fmus):
    r = run_scenario(PROBE, resolver=quad_fmus)
    assert r.status == "completed"
    for c, (f, o) in zip("xy", (X, Y)):
        assert verdict(r.signal(f"reference.p_d_{c}"), r.signal(f"adapter.out_p_{c}"), f, o)[0] == "applies"
    assert np.array_equal(r.signal("adapter.out_p_z"), r.signal("reference.p_d_z"))


def _engine_record(engine: str, archive: Path, tmp_path: Path) -> dict[str, np.ndarray]:
    """The probe's signals as ``engine`` records the plain archive."""
    names = ["reference.p_d_x", "reference.p_d_y", "adapter.out_p_x", "adapter.out_p_y"]
    sc = read_scenario(PROBE)
    if engine in ("libcosim", "ecos", "omsimulator"):
        engines.require(engine)
        spec = masters.system_from_ssp(archive, names, events=False)
        run = masters.ENGINES[engine](spec, ssp=archive, algorithm="jacobi")
        return {n: run.signal(n) for n in names}
    if engine == "fmpy (simulate_ssp)":
        from fmpy.ssp.simulation import simulate_ssp
        r = simulate_ssp(str(archive), stop_time=sc.stop_time, step_size=sc.step_size)
        return {n: np.asarray(r[n]) for n in names}
    # the FMU Container built by the toolbox's own SSP reader from the archive, run by fmpy
    engines.require("container")
    from fmpy import simulate_fmu
    from fmu_manipulation_toolbox.assembly import Assembly
    shutil.copy(archive, tmp_path / "probe.ssp")
    a = Assembly("probe.ssp", fmu_directory=tmp_path, default_step_size=sc.step_size, default_auto_output=False,
                 default_auto_link=False)
    files = {("Reference" if "Reference" in f else "Conventions"): f for f in a.root.fmu_names_list}
    for n in names:
        inst, var = n.split(".")
        a.root.add_output(files["Reference" if inst == "reference" else "Conventions"], var, n)
    a.make_fmu()
    r = simulate_fmu(str(tmp_path / "probe.fmu"), stop_time=sc.stop_time, output_interval=sc.step_size,
                     step_size=sc.step_size)
    return {n: np.asarray(r[n]) for n in names}


@pytest.mark.parametrize("engine", list(DOCUMENTED))
def test_each_engine_applies_or_ignores_the_conversion_as_documented(engine, probe_archive, tmp_path, capfd):
    got = _engine_record(engine, probe_archive, tmp_path)
    rows = [(c, *verdict(got[f"reference.p_d_{c}"], got[f"adapter.out_p_{c}"], f, o)) for c, (f, o) in zip("xy", (X, Y))]
    with capfd.disabled():
        print(f"\n{engine}: " + "; ".join(f"p_{c} {what} (residual {res:.2g})" for c, what, res in rows))
    assert {what for _, what, _ in rows} == {DOCUMENTED[engine]}, rows


def test_systems_built_in_code_ecos_applies_them_libcosim_and_the_container_refuse_in_one_line(quad_fmus):
    """Ecos's connection modifiers apply the conversion (its record equals ours to the last bits);
    libcosim's C API and the container's links have no conversion: the run is refused, naming the
    connection, not flown without it."""
    rep = masters.agreement_report(read_scenario(PROBE), quad_fmus, engines=["libcosim", "ecos", "container"],
                                   algorithms=["jacobi"])
    (ecos,) = [c for c in rep["columns"] if c.engine == "ecos"]
    assert max(a.max_abs / a.scale for a in ecos.agreement) <= 1e-15
    for engine in ("libcosim jacobi", "container jacobi"):
        msg = rep["engine_failed"][engine]
        assert "reference.p_d_x -> adapter.in_p_x: factor 2, offset 0.5" in msg and "\n" not in msg
