"""``python -m services.viewer``: run the viewer service."""

import sys

from services.launcher.service import run

sys.exit(run("viewer", sys.argv[1:]))
