"""The sim_bridge service."""
