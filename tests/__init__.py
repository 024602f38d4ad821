"""The quadfmu test suite (run it with ``python -m pytest`` from the repository root)."""
