"""coexplore: the library every process shares (pure code, except ``common.bus``)."""
