"""``python -m services.vlm_stub``: run the vlm_stub service."""

import sys

from services.launcher.service import run

sys.exit(run("vlm_stub", sys.argv[1:]))
