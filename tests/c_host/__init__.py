"""A plain C FMI 2.0 host and probe, and the plans that drive them (tests/test_c_host.py)."""
