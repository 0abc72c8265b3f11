"""Ground-truth houses: the model, small fixtures, the procedural generator and the
ProcTHOR loader (ARCHITECTURE.md §1-2)."""
