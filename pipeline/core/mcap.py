"""MCAP logs with JSON-schema channels, which Foxglove and the `mcap` CLI read as they are, sealed like every
artifact; the Foxglove schemas the stages share."""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pipeline import __version__
from pipeline.core.atomic import atomic_path
from pipeline.core.sealing import DIGEST_KEY, DIGEST_PLACEHOLDER, read_verified, seal_file


# ----------------------------------------------------------------------------------------------
# MCAP
# ----------------------------------------------------------------------------------------------
class McapLog:
    """Write JSON messages to an MCAP file, atomically. Use as a context manager.

    >>> with McapLog("out.mcap") as log:                                       # doctest: +SKIP
    ...     log.channel("/wrist", "foxglove.PoseInFrame", POSE_IN_FRAME_SCHEMA)
    ...     log.write("/wrist", t_ns, {...})
    """

    def __init__(self, path: str | os.PathLike, metadata: Mapping[str, str] | None = None):
        self.path = Path(path)
        self.metadata = {k: str(v) for k, v in (metadata or {}).items()}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.count = 0

    def __enter__(self) -> McapLog:
        from mcap.writer import Writer

        self._stack = contextlib.ExitStack()
        try:
            self._tmp = self._stack.enter_context(atomic_path(self.path, suffix=".mcap"))
            self._fh = self._stack.enter_context(open(self._tmp, "wb"))
            self._writer = Writer(self._fh)
            self._writer.start(profile="", library=f"pipeline {__version__}")
            # the digest's slot (`seal_file` fills it in once the file is complete)
            meta = {"version": __version__, **self.metadata, DIGEST_KEY: DIGEST_PLACEHOLDER.decode()}
            self._writer.add_metadata("pipeline", meta)
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # the temp file goes with it
            raise
        return self

    def channel(self, topic: str, schema_name: str, json_schema: Mapping[str, Any]) -> int:
        if topic in self._channels:
            return self._channels[topic]
        if schema_name not in self._schemas:
            self._schemas[schema_name] = self._writer.register_schema(
                name=schema_name, encoding="jsonschema", data=json.dumps(json_schema).encode()
            )
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=self._schemas[schema_name]
        )
        return self._channels[topic]

    def write(self, topic: str, log_time_ns: int, message: Mapping[str, Any]) -> None:
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=int(log_time_ns),
            publish_time=int(log_time_ns),
            data=json.dumps(message, default=_json_default).encode(),
        )
        self.count += 1

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:  # close the file and remove the temp file; the exception propagates
            self._stack.__exit__(exc_type, exc, tb)
            return
        with self._stack:  # summary and footer, seal, then move into place (or remove, if finish raises)
            self._writer.finish()
            self._fh.close()
            seal_file(self._tmp, ".mcap")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def read_mcap(path: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, dict]]:
    """Yield (topic, log_time_ns, message) from an MCAP file written by `McapLog`, checked first (`read_verified`)."""
    import io

    from mcap.reader import make_reader

    with io.BytesIO(read_verified(path, ".mcap")) as fh:  # checked before any message is yielded
        reader = make_reader(fh)
        for _schema, channel, message in reader.iter_messages(topics=list(topics) if topics else None):
            yield channel.topic, message.log_time, json.loads(message.data)


def mcap_summary(path: str | os.PathLike) -> dict[str, int]:
    """Messages per topic, from the file's summary section (the file checked first)."""
    import io

    from mcap.reader import make_reader

    with io.BytesIO(read_verified(path, ".mcap")) as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        return {}
    return {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}


TIME_SCHEMA = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
VECTOR3_SCHEMA = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
QUATERNION_SCHEMA = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
#: Foxglove's `foxglove.FrameTransform`: a viewer draws these in its 3D panel.
FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "type": "object",
    "properties": {
        "timestamp": TIME_SCHEMA,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": VECTOR3_SCHEMA,
        "rotation": QUATERNION_SCHEMA,
    },
}
#: Foxglove's `foxglove.RawImage` (data base64-encoded, as JSON requires).
RAW_IMAGE_SCHEMA = {
    "title": "foxglove.RawImage",
    "type": "object",
    "properties": {
        "timestamp": TIME_SCHEMA,
        "frame_id": {"type": "string"},
        "width": {"type": "integer"},
        "height": {"type": "integer"},
        "encoding": {"type": "string"},
        "step": {"type": "integer"},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
}


def foxglove_time(t_ns: int) -> dict[str, int]:
    return {"sec": int(t_ns // 1_000_000_000), "nsec": int(t_ns % 1_000_000_000)}


def frame_transform(t_ns: int, parent: str, child: str, pos: Any, quat_wxyz: Any) -> dict[str, Any]:
    """A FrameTransform message; MuJoCo quaternions are (w, x, y, z), Foxglove's are (x, y, z, w)."""
    p = np.asarray(pos, dtype=float)
    q = np.asarray(quat_wxyz, dtype=float)
    return {
        "timestamp": foxglove_time(t_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": {"x": p[0], "y": p[1], "z": p[2]},
        "rotation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]},
    }
