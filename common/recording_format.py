"""The layout of a coexplore recording in MCAP (https://mcap.dev), shared by the writer
(``coexplore record``, :mod:`services.viewer.recorder`) and the reader
(``sim_bridge --replay``, :mod:`services.sim_bridge.recording`).

A recording holds, for every bus key it saw, a *raw* channel named by the key whose
messages are the bus payloads as they were (message encoding ``msgpack``: a
:mod:`common.codec` envelope ``[type_name, fields]``, self-describing), and, since the
Foxglove view was added, the Foxglove channels of :mod:`services.viewer.topics` (topics
starting with ``/``, protobuf with the Foxglove schemas, and one JSON channel). Older
recordings have the raw channels only. Log times are receive times [ns since the epoch];
a replay paces itself by them.
"""

from __future__ import annotations

PROFILE = "coexplore"
#: Message encoding of the raw channels.
RAW_ENCODING = "msgpack"
#: Schema name of the raw channels (schema encoding empty: msgpack describes itself).
RAW_SCHEMA_NAME = "coexplore.codec"
#: Channel metadata of a raw channel.
RAW_METADATA = {"coexplore": "bus"}
#: Name of the metadata record that describes the recording.
METADATA_NAME = "coexplore"
