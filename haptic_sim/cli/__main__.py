"""``python -m haptic_sim.cli``: the ``haptic-sim`` command."""
import sys

from haptic_sim.cli import main

sys.exit(main())
