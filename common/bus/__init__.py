"""Transport: the Bus protocol, its zenoh and in-memory implementations, the runtime."""
