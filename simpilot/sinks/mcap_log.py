"""MCAP run logs with protobuf messages (decodable by ``rerun mcap convert``).

Topic ``/simpilot/signals`` carries one ``simpilot.Signals`` message per tick (log time =
sim time in ns): time_s (double, field 1), replica (repeated fixed32: 0 .. n-1, field 2),
then every signal of the task as a repeated double with one value per replica (fields 3, 4,
...). One message per tick whatever the number of replicas keeps logging cheap for batches.
Real-time runs add ``/simpilot/timing`` (lateness of each tick). A metadata record
``simpilot.run`` holds the task, vehicle and disturbance-filter files, seed, dt, versions, signal
units, every block's parameters (what it derived or drew, e.g. the sines' phases) and the run status.

The writer encodes blocks of messages at once with numpy: every field is always present
and fixed-size for a given replica count (packed repeated fields), which is valid protobuf
wire format. The reader decodes with the same layout after checking every tag and length
byte, and falls back to the protobuf decoder for any other layout. A log is written to
``PATH.partial`` and renamed only once finalised; a failed run removes it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory
from mcap_protobuf.schema import register_schema

from ..blocks import Stream
from ..errors import ConfigError, SimpilotError

_FD = descriptor_pb2.FieldDescriptorProto
_CODE = {_FD.TYPE_DOUBLE: (1, "<f8", 8), _FD.TYPE_FIXED32: (5, "<u4", 4)}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
SIGNALS_TOPIC = "/simpilot/signals"
TIMING_TOPIC = "/simpilot/timing"
METADATA_NAME = "simpilot.run"

Field = tuple[str, int, bool]  # name, protobuf type, repeated


def _message_class(type_name: str, fields: list[Field]):
    """A protobuf message class built at run time, fields numbered from 1 in order."""
    for name, _, _ in fields:
        if not _IDENT.match(name):
            raise ConfigError(f"signal name {name!r} cannot be a log field (letters, digits, _ only)")
    fdp = descriptor_pb2.FileDescriptorProto(
        name=f"simpilot/{type_name.lower()}.proto", package="simpilot", syntax="proto3"
    )
    msg = fdp.message_type.add(name=type_name)
    for number, (name, ftype, repeated) in enumerate(fields, start=1):
        label = _FD.LABEL_REPEATED if repeated else _FD.LABEL_OPTIONAL
        msg.field.add(name=name, number=number, type=ftype, label=label)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"simpilot.{type_name}"))


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        out.append(byte | (0x80 if value else 0))
        if not value:
            return bytes(out)


def _layout(fields: list[Field], count: int) -> tuple[np.dtype, np.ndarray]:
    """Structured dtype of one message with every field present in field order (repeated
    fields packed with `count` values), and a record holding its tag and length bytes."""
    dtype_fields, prefixes = [], {}
    for number, (name, ftype, repeated) in enumerate(fields, start=1):
        if ftype not in _CODE:
            raise SimpilotError(f"log field {name!r} has a type the fast codec does not handle")
        wire, code, size = _CODE[ftype]
        if repeated:
            prefix = _varint((number << 3) | 2) + _varint(size * count)
            dtype_fields += [(f"prefix_{name}", f"V{len(prefix)}"), (name, code, (count,))]
        else:
            prefix = _varint((number << 3) | wire)
            dtype_fields += [(f"prefix_{name}", f"V{len(prefix)}"), (name, code)]
        prefixes[name] = prefix
    dtype = np.dtype(dtype_fields)
    template = np.zeros(1, dtype)
    for name, prefix in prefixes.items():
        template[f"prefix_{name}"] = np.frombuffer(prefix, dtype=f"V{len(prefix)}")[0]
    return dtype, template


def _encode(fields: list[Field], count: int, columns: dict[str, np.ndarray]) -> tuple[bytes, int, int]:
    """Many messages at once: columns[name] has one row per message. Returns bytes, size, n."""
    dtype, template = _layout(fields, count)
    n = len(next(iter(columns.values())))
    rec = np.repeat(template, n)
    for name, values in columns.items():
        rec[name] = values
    return rec.tobytes(), dtype.itemsize, n


class McapLog:
    """Loop sink writing every signal of every replica at every tick to PATH.partial; `finish` moves
    the finalised log into place, `abort` (or `close` before `finish`) removes it."""

    signals = None

    def __init__(self, path: str | Path, block_ticks: int = 100):
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self._block_ticks = block_ticks
        self._file = None

    def start(self, stream: Stream) -> None:
        self.dt_s = stream.dt_s
        self.n_replicas = stream.n_replicas
        self._fields: list[Field] = [("time_s", _FD.TYPE_DOUBLE, False), ("replica", _FD.TYPE_FIXED32, True)]
        self._fields += [(name, _FD.TYPE_DOUBLE, True) for name in stream.names]
        cls = _message_class("Signals", self._fields)
        self.signal_names = stream.names
        self._pending: list[tuple[int, np.ndarray]] = []
        self.n_ticks = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.partial, "wb")
        self._writer = Writer(self._file, compression=CompressionType.LZ4)
        self._writer.start(profile="", library="simpilot")
        self._channel = self._writer.register_channel(
            topic=SIGNALS_TOPIC, message_encoding=MessageEncoding.Protobuf,
            schema_id=register_schema(self._writer, cls),
            metadata={"values_per_field": str(self.n_replicas), "repeated_fields": "one value per replica"},
        )

    def record(self, k: int, signals: np.ndarray) -> None:
        self._pending.append((k, signals.T.copy()))  # (signals, replicas): a field's values in a row
        if len(self._pending) >= self._block_ticks:
            self._flush()

    def _write(self, channel: int, ticks: np.ndarray, data: bytes, size: int) -> None:
        for i, k in enumerate(ticks.tolist()):
            t_ns = int(round(k * self.dt_s * 1e9))
            self._writer.add_message(channel_id=channel, log_time=t_ns, publish_time=t_ns,
                                     data=data[i * size:(i + 1) * size])

    def _flush(self) -> None:
        if not self._pending:
            return
        ticks = np.array([k for k, _ in self._pending])
        values = np.stack([s for _, s in self._pending])  # (ticks, signals, replicas)
        columns = {"time_s": ticks * self.dt_s,
                   "replica": np.broadcast_to(np.arange(self.n_replicas, dtype=np.uint32), (len(ticks), self.n_replicas))}
        columns.update({name: values[:, j] for j, name in enumerate(self.signal_names)})
        data, size, _ = _encode(self._fields, self.n_replicas, columns)
        self._write(self._channel, ticks, data, size)
        self.n_ticks += len(ticks)
        self._pending.clear()

    def finish(self, status: str, metadata: dict[str, str],
               lateness_s: np.ndarray | None = None) -> Path:
        """Flush, write timing and metadata, finalise the MCAP and move it into place."""
        self._flush()
        if lateness_s is not None and lateness_s.size:
            fields: list[Field] = [("time_s", _FD.TYPE_DOUBLE, False), ("lateness_s", _FD.TYPE_DOUBLE, False)]
            channel = self._writer.register_channel(
                topic=TIMING_TOPIC, message_encoding=MessageEncoding.Protobuf,
                schema_id=register_schema(self._writer, _message_class("Timing", fields)),
            )
            ticks = np.arange(lateness_s.size)
            data, size, _ = _encode(fields, 1, {"time_s": ticks * self.dt_s, "lateness_s": lateness_s})
            self._write(channel, ticks, data, size)
        meta = dict(metadata)
        meta["status"] = status
        meta["n_ticks"] = str(self.n_ticks)
        self._writer.add_metadata(METADATA_NAME, meta)
        self._writer.finish()
        self._file.close()
        self._file = None
        os.replace(self.partial, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the unfinished log: nothing half-written is left looking like a result."""
        try:
            if self._file is not None:
                self._file.close()
        finally:
            self._file = None
            self.partial.unlink(missing_ok=True)

    def close(self) -> None:
        """Abort a log that was started but not finished; nothing after `finish`."""
        if self._file is not None:
            self.abort()


@dataclass(frozen=True)
class RunLog:
    metadata: dict[str, str]
    time_s: np.ndarray  # (n_ticks,)
    signals: dict[str, np.ndarray]  # name -> (n_replicas, n_ticks)
    lateness_s: np.ndarray | None

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.signals:
            raise SimpilotError(f"the log has no signal {name!r}; it has: {', '.join(self.signals)}")
        return self.signals[name]


def _decode(schema, count: int, messages: list[bytes]) -> dict[str, np.ndarray]:
    """Field name -> array with one row per message: numpy fast path when every message has
    the fixed layout (all prefixes checked), else the protobuf decoder."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    short = schema.name.split(".")[-1]
    msg = next(m for f in fds.file for m in f.message_type if m.name == short)
    ordered = sorted(msg.field, key=lambda f: f.number)
    fields = [(f.name, f.type, f.label == _FD.LABEL_REPEATED) for f in ordered]
    fast = [f.number for f in ordered] == list(range(1, len(fields) + 1)) and all(t in _CODE for _, t, _ in fields)
    if fast:
        dtype, template = _layout(fields, count)
        if all(len(m) == dtype.itemsize for m in messages):
            rec = np.frombuffer(b"".join(messages), dtype)
            if all(np.all(rec[f"prefix_{n}"] == template[f"prefix_{n}"][0]) for n, _, _ in fields):
                return {n: np.array(rec[n], dtype=float) for n, _, _ in fields}
    decoder = DecoderFactory().decoder_for(MessageEncoding.Protobuf, schema)
    decoded = [decoder(m) for m in messages]
    return {n: np.array([list(getattr(d, n)) if r else getattr(d, n) for d in decoded], dtype=float)
            for n, _, r in fields}


def read_log(path: str | Path) -> RunLog:
    """Signals of a simpilot MCAP as numpy arrays by name, shaped (n_replicas, n_ticks)."""
    path = Path(path)
    if not path.is_file():
        raise SimpilotError(f"{path}: no such log")
    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            metadata = {}
            for m in reader.iter_metadata():
                if m.name == METADATA_NAME:
                    metadata = dict(m.metadata)
            by_topic: dict[str, tuple[object, int, list[bytes]]] = {}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                count = int(channel.metadata.get("values_per_field", "1"))
                by_topic.setdefault(channel.topic, (schema, count, []))[2].append(message.data)
    except Exception as exc:  # the mcap library raises several types for damaged files
        raise SimpilotError(f"{path}: not a readable MCAP log ({type(exc).__name__}: {exc})") from None
    if not metadata:
        raise SimpilotError(f"{path}: no '{METADATA_NAME}' metadata: not a simpilot log")
    signals: dict[str, np.ndarray] = {}
    time_s = np.zeros(0)
    if SIGNALS_TOPIC in by_topic:
        columns = _decode(*by_topic[SIGNALS_TOPIC])
        time_s = columns.pop("time_s")
        columns.pop("replica")
        signals = {name: values.T for name, values in columns.items()}
    lateness = _decode(*by_topic[TIMING_TOPIC])["lateness_s"] if TIMING_TOPIC in by_topic else None
    return RunLog(metadata, time_s, signals, lateness)
