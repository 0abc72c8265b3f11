"""ltlf package."""
