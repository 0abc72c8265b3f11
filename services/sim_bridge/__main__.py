"""``python -m services.sim_bridge``: run the sim_bridge service."""

import sys

from services.launcher.service import run

sys.exit(run("sim_bridge", sys.argv[1:]))
