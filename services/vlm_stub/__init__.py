"""The vlm_stub service."""
