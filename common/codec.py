"""msgpack <-> wire models (ARCHITECTURE.md §2).

A payload is the msgpack array ``[type_name, fields]``: the type name makes a recording
self-describing, the fields are the model's python-mode dump (bytes stay bytes, arrays are
:class:`common.msgs.NDArray`). Anything that is not a valid message of an expected type
raises :class:`DecodeError`, and nothing else.
"""

from __future__ import annotations

from typing import Any, TypeVar, overload

import msgpack
from pydantic import ValidationError

from common.msgs import MESSAGE_TYPES, Message

M = TypeVar("M", bound=Message)


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type."""


def encode(message: Message) -> bytes:
    """Serialize a message to msgpack bytes."""
    body = message.model_dump(mode="python")
    packed: bytes = msgpack.packb([type(message).__name__, body], use_bin_type=True)
    return packed


def _unpack(payload: bytes) -> tuple[str, dict[str, Any]]:
    try:
        obj = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise DecodeError(f"not msgpack: {type(exc).__name__}: {exc}") from exc
    if not (isinstance(obj, list) and len(obj) == 2):
        raise DecodeError("not a [type, fields] envelope")
    name, body = obj
    if not isinstance(name, str) or not isinstance(body, dict):
        raise DecodeError("malformed envelope")
    return name, body


@overload
def decode(payload: bytes, expected: type[M]) -> M: ...


@overload
def decode(payload: bytes, expected: tuple[type[Message], ...]) -> Message: ...


def decode(payload: bytes, expected: type[Message] | tuple[type[Message], ...]) -> Message:
    """Parse and validate ``payload`` as one of the ``expected`` message types."""
    name, body = _unpack(bytes(payload))
    allowed = expected if isinstance(expected, tuple) else (expected,)
    for cls in allowed:
        if cls.__name__ == name:
            try:
                return cls.model_validate(body)
            except ValidationError as exc:
                raise DecodeError(f"invalid {name}: {exc.error_count()} errors: {exc}") from exc
            except Exception as exc:
                # A validator that trips over hostile input (an OverflowError, a
                # MemoryError from a size that slipped through) is a bad message too:
                # it must never escape into a receiver's input task.
                raise DecodeError(f"invalid {name}: {type(exc).__name__}: {exc}") from exc
    raise DecodeError(f"got {name!r}, expected {[c.__name__ for c in allowed]}")


def decode_any(payload: bytes) -> Message:
    """Parse a payload of any known message type (recordings, tools)."""
    name, _ = _unpack(bytes(payload))
    cls = MESSAGE_TYPES.get(name)
    if cls is None:
        raise DecodeError(f"unknown message type {name!r}")
    return decode(payload, cls)
