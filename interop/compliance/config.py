"""Names and defaults of the compliance checks."""
from __future__ import annotations

CHECKS = ("fmpy-validate", "fmutool-check", "lifecycle", "instances", "reset", "state",
          "invalid-parameters", "nonfinite-inputs", "fuzz")
EXTRA_CHECKS = ("value-references",)
ALL_CHECKS = CHECKS + EXTRA_CHECKS
IN_PARENT = ("fmpy-validate", "fmutool-check")   # the others run in a subprocess each

DEFAULT_STEPS = 1500
DEFAULT_STEP_SIZE = 0.01
DEFAULT_FUZZ_EXAMPLES = 300
WORKER_TIMEOUT_S = 300.0
