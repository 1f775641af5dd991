"""``python -m vdcgraph``: the same command line as ``vdcgraph``."""

import sys

from vdcgraph.cli import main

sys.exit(main())
