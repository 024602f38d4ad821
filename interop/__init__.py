"""Interoperability tools, generic over FMI 2.0 FMUs: compliance checks (``compliance``),
other co-simulation masters (``masters``), the SSP 1.0 export (``ssp``), the environment
of a non-Python host (``hostenv``) and a host in C (``c_host``)."""
