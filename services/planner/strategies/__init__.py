"""Planning strategies: each turns one stage's inputs into an ordered plan."""
