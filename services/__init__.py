"""The processes of coexplore, one package each (ARCHITECTURE.md §1)."""
