"""Reading the Foxglove view back, as Foxglove does: every channel decoded against the
schema it carries (protobuf from the schema's ``FileDescriptorSet``, JSON validated
against its JSON Schema). Used to check recordings and live streams, and to draw a
recording (:mod:`services.viewer.render`)."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsonschema
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from common.recording_format import RAW_ENCODING


class ViewDecodeError(ValueError):
    """A message that does not decode against its channel's schema."""


def protobuf_decoder(schema_name: str, descriptor_set: bytes) -> Callable[[bytes], Any]:
    """A decoder of ``schema_name`` messages from a serialized ``FileDescriptorSet`` (what a
    Foxglove channel advertises, base64-decoded, or an MCAP protobuf schema holds)."""
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for proto in files.file:
        pool.Add(proto)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))

    def decode(data: bytes) -> Any:
        message = cls()
        message.ParseFromString(data)
        return message

    return decode


def json_decoder(json_schema: bytes | str) -> Callable[[bytes], Any]:
    """A decoder of JSON messages that rejects any message its JSON Schema does not allow."""
    validator = jsonschema.Draft202012Validator(json.loads(json_schema))

    def decode(data: bytes) -> Any:
        value = json.loads(data)
        errors = sorted(validator.iter_errors(value), key=str)
        if errors:
            raise ViewDecodeError(f"JSON message breaks its schema: {errors[0].message}")
        return value

    return decode


class JsonSchemaDecoderFactory(DecoderFactory):
    """mcap reader support for ``json`` channels with a ``jsonschema`` schema."""

    def decoder_for(
        self, message_encoding: str, schema: Schema | None
    ) -> Callable[[bytes], Any] | None:
        if message_encoding != "json" or schema is None or schema.encoding != "jsonschema":
            return None
        return json_decoder(schema.data)


@dataclass(frozen=True)
class ViewMessage:
    topic: str
    schema_name: str
    log_time_ns: int
    message: Any


def read_view(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[ViewMessage]:
    """Every message of the Foxglove channels of a recording, decoded, in log order (the
    raw bus channels are skipped; a message that does not decode raises)."""
    try:
        yield from _read_view(path, None if topics is None else set(topics))
    except (McapError, EOFError) as exc:
        raise ViewDecodeError(f"{path}: not a readable MCAP recording: {exc!r}") from exc


def _read_view(path: str | Path, wanted: set[str] | None) -> Iterator[ViewMessage]:
    factories = [ProtobufDecoderFactory(), JsonSchemaDecoderFactory()]
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=factories)
        summary = reader.get_summary()
        channels = summary.channels.values() if summary is not None else ()
        names = [
            c.topic
            for c in channels
            if c.message_encoding != RAW_ENCODING and (wanted is None or c.topic in wanted)
        ]
        if not names:
            return
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=names, log_time_order=True
        ):
            yield ViewMessage(
                channel.topic, schema.name if schema else "", message.log_time, decoded
            )
