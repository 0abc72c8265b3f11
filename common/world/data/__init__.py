"""Data shipped with the world package (see SOURCE.md here)."""
