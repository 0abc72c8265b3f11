"""Benchmarks: in-process episodes, baselines and component figures (ARCHITECTURE.md §7)."""
