"""A zenoh router as a Python process (PyPI has no zenohd)."""
