"""``python -m services.perception``: run the perception service."""

import sys

from services.launcher.service import run

sys.exit(run("perception", sys.argv[1:]))
