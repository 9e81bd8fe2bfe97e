"""``python -m netpocket_sim``: see :mod:`netpocket_sim.cli`."""

import sys

from .cli import main

sys.exit(main())
