"""Launcher: ``coexplore up`` and the command-line entry point."""
