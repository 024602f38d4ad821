"""C programs of the tests: an FMI 2.0 probe and a first-step timer (quadfmu's C host itself is
quadfmu.interop.c_host)."""
