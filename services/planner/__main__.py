"""``python -m services.planner``: run the planner service."""

import sys

from services.launcher.service import run

sys.exit(run("planner", sys.argv[1:]))
