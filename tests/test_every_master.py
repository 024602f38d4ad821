"""The same flight in every master: the paper's scenarios with QuadController, whose outputs
have no direct feedthrough, give the same record under quadfmu's Gauss-Seidel and Jacobi
masters, and every criterion passes under both (docs/every-master.md has the figures of the
other engines, `quadfmu every-master`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadfmu.orchestrator import read_scenario, run_scenario

pytestmark = pytest.mark.slow

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
EVERY_MASTER = ("lemniscate", "step-2-2-2", "step-5-0-0", "step-0-5-5", "bias-xz", "bias-diagonal", "circle",
                "helix", "armed-yaw-200")


def _fly(name, quad_classes, algorithm):
    sc = read_scenario(SCENARIOS / f"{name}.toml")
    variant = "ours" if "ours" in sc.variants else None
    out = run_scenario(sc, resolver=quad_classes, in_process=True, algorithm=algorithm, plots=False,
                       variants=[variant] if variant else None)
    return out.variants[variant] if variant else out


@pytest.mark.parametrize("name", EVERY_MASTER)
def test_gauss_seidel_and_jacobi_fly_the_same_flight_and_pass_every_criterion(quad_classes, name):
    gs = _fly(name, quad_classes, "gauss-seidel")
    ja = _fly(name, quad_classes, "jacobi")
    for run in (gs, ja):
        assert run.status == "completed", run.message
        failed = [(c.name, c.value) for c in run.criteria if not c.passed]
        assert not failed, (run.algorithm, failed)
    assert gs.names == ja.names
    assert np.array_equal(gs.values, ja.values)


def test_the_controller_fed_by_a_stimulus_steps_or_refuses_never_raises(quad_classes):
    """Inputs that ignore the outputs (a multisine on every input, as the generic compliance
    stimulus): the prediction feeds the command back through the model, so the outputs may
    grow; each step then either succeeds with finite outputs or is refused (fmi2Discard) with
    a message, the last valid outputs kept; no exception reaches the host."""
    import math

    from quadfmu.fmus.quadfmu_controller import QuadController

    slave = QuadController(instance_name="c", resources=None)
    names = [n for port in QuadController.INPUTS if port.type == "Real" for n in port.names]
    starts = {n: s for port in QuadController.INPUTS if port.type == "Real" for n, s, _ in port.variables}
    out_vrs = [slave.vr[n] for p in QuadController.OUTPUTS if p.type == "Real" for n in p.names]
    vrs = [slave.vr[n] for n in names]
    logged = []
    slave.log = lambda msg, status=None, category=None, debug=False: logged.append(msg)
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    for k in range(2000):
        t = k * 0.01
        vals = [starts[n] + 0.1 * max(1.0, abs(starts[n])) * (math.sin(2 * math.pi * (0.2 + 0.13 * i) * t)
                                                                + 0.5 * math.sin(2 * math.pi * 2.7 * (0.2 + 0.13 * i) * t + i))
                for i, n in enumerate(names)]
        slave.set_real(vrs, vals)
        before = len(logged)
        ok = slave.do_step(t, 0.01)
        assert all(math.isfinite(x) for x in slave.get_real(out_vrs)), k
        if not ok:
            assert len(logged) > before and ("non-finite" in logged[-1] or "not finite" in logged[-1]), \
                logged[before:]
            assert "Traceback" not in logged[-1]
            break
