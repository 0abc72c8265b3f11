"""``python -m services.mapping``: run the mapping service."""

import sys

from services.launcher.service import run

sys.exit(run("mapping", sys.argv[1:]))
