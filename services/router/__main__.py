"""``python -m services.router``: run the router service."""

import sys

from services.launcher.service import run

sys.exit(run("router", sys.argv[1:]))
