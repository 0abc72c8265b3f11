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

from common.msgs import MESSAGE_TYPES, Message, SceneGraph

M = TypeVar("M", bound=Message)

#: Fields holding a tuple of wire models that their publisher re-sends mostly unchanged
#: (the scene graph at every tick, 10 Hz, its nodes rebuilt only for the prototypes that
#: changed): each element's bytes are kept, by the element's identity, from one encoding of
#: the field to the next. Models are immutable, so the same object packs the same.
_ELEMENT_CACHED_FIELDS: dict[type[Message], tuple[str, ...]] = {
    SceneGraph: ("objects", "rooms"),
}
_element_bytes: dict[tuple[type[Message], str], dict[int, tuple[object, bytes]]] = {}


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type."""


def encode(message: Message) -> bytes:
    """Serialize a message to msgpack bytes."""
    cls = type(message)
    cached = _ELEMENT_CACHED_FIELDS.get(cls)
    if cached is not None:
        return _encode_reusing(message, cached)
    body = message.model_dump(mode="python")
    packed: bytes = msgpack.packb([cls.__name__, body], use_bin_type=True)
    return packed


def _encode_reusing(message: Message, cached: tuple[str, ...]) -> bytes:
    """The bytes of :func:`encode`'s ``packb([name, model_dump])``, written piecewise: a
    msgpack array is its header followed by its elements' encodings, so the ``cached``
    fields' elements are packed only when they are not the objects of the field's last
    encoding."""
    cls = type(message)
    rest = message.model_dump(mode="python", exclude=set(cached))
    packer = msgpack.Packer(use_bin_type=True)
    names = [n for n in cls.model_fields if n in cached or n in rest]
    parts = [packer.pack_array_header(2), packer.pack(cls.__name__)]
    parts.append(packer.pack_map_header(len(names)))
    for name in names:
        parts.append(packer.pack(name))
        if name not in cached:
            parts.append(packer.pack(rest[name]))
            continue
        before = _element_bytes.get((cls, name), {})
        now: dict[int, tuple[object, bytes]] = {}
        elements = getattr(message, name)
        parts.append(packer.pack_array_header(len(elements)))
        for element in elements:
            kept = before.get(id(element))
            if kept is None or kept[0] is not element:
                kept = (element, packer.pack(element.model_dump(mode="python")))
            now[id(element)] = kept
            parts.append(kept[1])
        _element_bytes[(cls, name)] = now
    return b"".join(parts)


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
