"""``python -m services.mission``: run the mission service."""

import sys

from services.launcher.service import run

sys.exit(run("mission", sys.argv[1:]))
