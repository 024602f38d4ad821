"""``python -m quadfmu``: the command line."""
import sys

from quadfmu.cli import main

sys.exit(main())
