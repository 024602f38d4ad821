"""A worker process of the compliance checks: ``python -m
quadfmu.interop.compliance.worker CHECK FMU UNZIPDIR STIMULUS.json OPTIONS.json`` runs
one check and prints one result line (``RESULT {json}``), progress lines before it.

The worker forgets the quadfmu package (its own modules stay loaded) before it loads the
FMU, so that an FMU built by quadfmu imports the copy of the models bundled in its
resources, not the installed one: the check is of the FMU as shipped.
"""
from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path

from quadfmu.orchestrator.fmi2 import one_line

from .checks import (Runner, check_instances, check_invalid_parameters, check_lifecycle,
                     check_nonfinite_inputs, check_reset, check_state, check_value_references)
from .fuzz import check_fuzz
from .host import Fail, HostRule, Skip
from .stimuli import Stimulus

WORKER_CHECKS = {
    "lifecycle": check_lifecycle,
    "instances": check_instances,
    "reset": check_reset,
    "state": check_state,
    "invalid-parameters": check_invalid_parameters,
    "nonfinite-inputs": check_nonfinite_inputs,
    "fuzz": check_fuzz,
    "value-references": check_value_references,
}


def worker_main(argv: list[str]) -> int:
    """One check, one result line on stdout (``RESULT {json}``), progress lines before it."""
    check, fmu, unzipdir, stim_file, opts_file = argv[:5]
    for name in [m for m in sys.modules if m == "quadfmu" or m.startswith("quadfmu.")]:
        del sys.modules[name]            # the FMU imports its own bundled quadfmu
    opts = json.loads(Path(opts_file).read_text())

    def progress(text: str) -> None:
        sys.stdout.write(f"PROGRESS {one_line(text, 500)}\n")
        sys.stdout.flush()

    opts["progress"] = progress
    try:
        stim = Stimulus.from_json(json.loads(Path(stim_file).read_text()))
        r = Runner(fmu, stim, unzipdir)
        detail = WORKER_CHECKS[check](r, opts)
        status = "pass"
    except Fail as e:
        status, detail = "fail", str(e)
    except Skip as e:
        status, detail = "skip", str(e)
    except HostRule as e:
        status, detail = "fail", f"an FMU call returned fmi2Fatal earlier ({e})"
    except Exception as e:   # a defect of the check itself
        status, detail = "fail", f"the check raised {type(e).__name__}: {one_line(e, 300)}: " \
                                 f"{one_line(traceback.format_exc(limit=4), 600)}"
    sys.stdout.write("RESULT " + json.dumps({"status": status, "detail": one_line(detail, 2000)}) + "\n")
    sys.stdout.flush()
    # A normal exit: the interpreter and the FMU libraries' exit handlers run, as in any
    # host, and the parent reports a crash there (an instance that returned fmi2Fatal is
    # left alone, as the standard asks).
    return 0


if __name__ == "__main__":
    sys.exit(worker_main(sys.argv[1:]))
