"""Key-expression matching with zenoh's wildcards: ``*`` one chunk, ``**`` any chunks."""

from __future__ import annotations

from functools import lru_cache


@lru_cache(maxsize=4096)
def key_matches(expr: str, key: str) -> bool:
    """Whether the concrete ``key`` is matched by the key expression ``expr``."""
    return _match(tuple(expr.split("/")), tuple(key.split("/")))


def _match(expr: tuple[str, ...], key: tuple[str, ...]) -> bool:
    if not expr:
        return not key
    head, rest = expr[0], expr[1:]
    if head == "**":
        return any(_match(rest, key[i:]) for i in range(len(key) + 1))
    if not key:
        return False
    if head in ("*", key[0]):
        return _match(rest, key[1:])
    return False
