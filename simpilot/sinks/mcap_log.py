"""MCAP run logs with protobuf messages (decodable by ``rerun mcap convert``).

Topic ``/simpilot/signals`` carries one ``simpilot.Signals`` message per tick (log time =
sim time in ns): time_s (double, field 1), replica (repeated fixed32: 0 .. n-1, field 2),
then every signal of the task as a repeated double with one value per replica (fields 3, 4,
...). One message per tick whatever the number of replicas keeps logging cheap for batches.
Real-time runs add ``/simpilot/timing`` (lateness of each tick and whether it overran), a person's
runs ``/simpilot/stick`` (the raw stick axes of each tick), both written as the log is finalised
(`Series`); a vehicle's poses (`McapLog`'s
`poses`) add ``/simpilot/poses``, foxglove.FrameTransform messages at the same times (the `poses`
module gives their frames). A metadata record ``simpilot.run`` holds the task, vehicle and
disturbance-filter files, seed, dt, versions, signal units, every block's parameters (what it derived
or drew, e.g. the sines' phases) and the run status: written at the start (status "running") and
again, complete, at the end; the last one holds.

The writer encodes blocks of messages at once with numpy: every field is always present
and fixed-size for a given replica count (packed repeated fields), which is valid protobuf
wire format. The reader decodes with the same layout after checking every tag and length
byte, and falls back to the protobuf decoder for any other layout. A log is written to
``PATH.partial`` (`log_target`) and renamed only once finalised; a failed run removes it. The reader
reads record by record with CRC checks, so a killed run's ``.partial`` gives every complete chunk.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory
from mcap_protobuf.schema import register_schema

from ..blocks import Pose, Stream
from ..errors import ConfigError, SimpilotError, SimulationError
from ..config import regular_file
from .log_target import MCAP_MAGIC, PARTIAL_SUFFIX, LogTarget, place, sync_folder
from .poses import POSES_TOPIC, WORLD_FRAME, FrameTransforms

_FD = descriptor_pb2.FieldDescriptorProto
_CODE = {_FD.TYPE_DOUBLE: (1, "<f8", 8), _FD.TYPE_FIXED32: (5, "<u4", 4)}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
SIGNALS_TOPIC = "/simpilot/signals"
TIMING_TOPIC = "/simpilot/timing"
STICK_TOPIC = "/simpilot/stick"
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


def _split(data: bytes, size: int, n: int) -> list[bytes]:
    """The `n` messages of `size` bytes an `_encode` gave."""
    return [data[i * size:(i + 1) * size] for i in range(n)]


def _encode(fields: list[Field], count: int, columns: dict[str, np.ndarray]) -> tuple[bytes, int, int]:
    """Many messages at once: columns[name] has one row per message. Returns bytes, size, n."""
    dtype, template = _layout(fields, count)
    n = len(next(iter(columns.values())))
    rec = np.repeat(template, n)
    for name, values in columns.items():
        rec[name] = values
    return rec.tobytes(), dtype.itemsize, n


#: bytes an MCAP message adds to its payload: its record (opcode, length, channel, sequence, two
#: times) and its entry in the chunk's message index
MESSAGE_OVERHEAD_BYTES = 31 + 16
MIN_CHUNK_BYTES, MAX_CHUNK_BYTES = 64 * 1024, 8 * 1024 * 1024


def _signal_fields(names: tuple[str, ...]) -> list[Field]:
    return [("time_s", _FD.TYPE_DOUBLE, False), ("replica", _FD.TYPE_FIXED32, True)] + [
        (name, _FD.TYPE_DOUBLE, True) for name in names]


def message_bytes(n_signals: int, n_replicas: int) -> int:
    """Bytes one tick of the signals topic takes in the file, before compression."""
    payload = _layout(_signal_fields(tuple(f"s{i}" for i in range(n_signals))), n_replicas)[0].itemsize
    return payload + MESSAGE_OVERHEAD_BYTES


@dataclass(frozen=True)
class Series:
    """Values of every tick kept during a run and written when its log is finalised (on `topic`, one
    message of `type_name` per tick: time_s and a double per column)."""

    topic: str
    type_name: str
    columns: dict[str, np.ndarray]  # field -> (n_ticks,)


class McapLog:
    """Loop sink writing every signal of the logged replicas (`replicas`, default all) at every
    `every`-th tick, with the vehicle's `poses` for the first `poses.MAX_POSE_REPLICAS` of them. The
    name is reserved when the sink is made (`LogTarget`: checked, locked, the next free name unless
    `overwrite`); `start` writes the run's metadata (`metadata()`, status "running")
    so that a killed run's log can be recovered; `finish` writes the final status and moves the
    finalised log into place; `abort` (or `close` before `finish`) removes it."""

    signals = None

    def __init__(self, path: str | Path, *, overwrite: bool = False, inputs: tuple[Path, ...] = (),
                 metadata: Callable[[], dict[str, str]] | None = None, every: int = 1,
                 replicas: slice | None = None, block_ticks: int = 100, poses: tuple[Pose, ...] = ()):
        self._target = LogTarget.reserve(path, overwrite=overwrite, inputs=inputs)
        self.path, self.partial = self._target.path, self._target.partial
        self._metadata = metadata or dict
        self.every, self.replicas, self.poses = every, replicas, poses
        self._block_ticks = block_ticks
        self._writer = None
        self._finished = self._keep = False
        self._last_tick = 0
        self._start_metadata: dict[str, str] = {}

    def start(self, stream: Stream) -> None:
        self.dt_s = stream.dt_s
        rows = np.arange(stream.n_replicas)[self.replicas or slice(None)]
        if rows.size == 0:
            raise SimulationError(f"--log-replicas {_span(self.replicas)} selects none of the run's "
                                  f"{stream.n_replicas} replica(s)")
        self._rows = None if rows.size == stream.n_replicas else rows
        self.n_logged = rows.size
        self._fields = _signal_fields(stream.names)
        self._replica_ids = rows.astype(np.uint32)
        self._transforms = FrameTransforms(self.poses, stream.names, rows) if self.poses else None
        self.signal_names = stream.names
        self._pending: list[tuple[int, np.ndarray]] = []
        self.n_ticks = 0
        chunk = min(MAX_CHUNK_BYTES, max(MIN_CHUNK_BYTES, self._block_ticks * message_bytes(len(stream.names), rows.size)))
        self._writer = Writer(self._target.file, chunk_size=chunk, compression=CompressionType.LZ4)
        self._writer.start(profile="", library="simpilot")
        self._channel = self._writer.register_channel(
            topic=SIGNALS_TOPIC, message_encoding=MessageEncoding.Protobuf,
            schema_id=register_schema(self._writer, _message_class("Signals", self._fields)),
            metadata={"values_per_field": str(rows.size), "repeated_fields": "one value per logged replica"},
        )
        if self._transforms is not None:
            self._pose_channel = self._writer.register_channel(
                topic=POSES_TOPIC, message_encoding=MessageEncoding.Protobuf,
                schema_id=register_schema(self._writer, FrameTransform),
                metadata={"parent_frame": WORLD_FRAME, "world_axes": "x north, y west, z up (ft)",
                          "child_frames": " ".join(self._transforms.child_frames),
                          "body_axes": "x forward, y left, z up"},
            )
        self._start_metadata = dict(self._metadata())
        self._start_metadata.update(log_every_ticks=str(self.every), logged_replicas=_span(self.replicas),
                                    status="running")
        self._writer.add_metadata(METADATA_NAME, self._start_metadata)
        self._sync(0)

    def record(self, k: int, signals: np.ndarray) -> None:
        self._last_tick = k
        if k % self.every:
            return
        rows = signals if self._rows is None else signals[self._rows]
        self._pending.append((k, rows.T.copy()))  # (signals, replicas): a field's values in a row
        if len(self._pending) >= self._block_ticks:
            self._flush()
            self._sync(k)

    def _sync(self, k: int) -> None:
        """Hand what is written to the OS, so that a killed run loses at most its open chunk."""
        try:
            self._target.file.flush()
        except OSError as exc:
            raise self._write_error(exc, k) from None

    def _write_error(self, exc: OSError, k: int) -> SimulationError:
        """A write that failed (a full disk): the run stops, the complete chunks stay for `recover`."""
        self._keep = True
        return SimulationError(
            f"{self.partial}: {exc.strerror or exc} at t = {k * self.dt_s:.2f} s; the run was stopped, its "
            f"complete chunks are kept (simpilot recover {self.partial}); free space, or log less "
            "(--log-every N, --log-replicas A:B, --no-log)")

    def _time_ns(self, ticks: np.ndarray) -> list[int]:
        """The sim time of each tick in ns: every message's log and publish time."""
        return [int(round(k * self.dt_s * 1e9)) for k in ticks.tolist()]

    def _write(self, channels: list[int], ticks: np.ndarray, payloads: list[bytes]) -> None:
        """Messages on `channels` at `ticks` (one each), stamped with the tick's time."""
        try:
            for channel, t_ns, data in zip(channels, self._time_ns(ticks), payloads):
                self._writer.add_message(channel_id=channel, log_time=t_ns, publish_time=t_ns, data=data)
        except OSError as exc:
            raise self._write_error(exc, int(ticks[-1])) from None

    def _flush(self) -> None:
        if not self._pending:
            return
        ticks = np.array([k for k, _ in self._pending])
        values = np.stack([s for _, s in self._pending])  # (ticks, signals, replicas)
        columns = {"time_s": ticks * self.dt_s,
                   "replica": np.broadcast_to(self._replica_ids, (len(ticks), self.n_logged))}
        columns.update({name: values[:, j] for j, name in enumerate(self.signal_names)})
        data, size, n = _encode(self._fields, self.n_logged, columns)
        signals = _split(data, size, n)
        if self._transforms is None:
            self._write([self._channel] * n, ticks, signals)
        else:  # each tick's poses right after its signals: the log stays in time order
            per = len(self._transforms.child_frames)
            poses = self._transforms.encode(self._time_ns(ticks), values)
            self._write([self._channel, *[self._pose_channel] * per] * n, np.repeat(ticks, 1 + per),
                        [m for i, s in enumerate(signals) for m in (s, *poses[i * per:(i + 1) * per])])
        self.n_ticks += len(ticks)
        self._pending.clear()

    def finish(self, status: str, metadata: dict[str, str] | None = None, series: tuple[Series, ...] = ()) -> Path:
        """Flush, write the `series` and the final metadata (the start's, `metadata`, status, n_ticks),
        finalise the MCAP and move it into place; returns its path."""
        last = self._last_tick
        self._flush()
        try:
            for one in series:
                n_ticks = len(next(iter(one.columns.values()), ()))
                if not n_ticks:
                    continue
                fields: list[Field] = [("time_s", _FD.TYPE_DOUBLE, False)] + [
                    (name, _FD.TYPE_DOUBLE, False) for name in one.columns]
                channel = self._writer.register_channel(
                    topic=one.topic, message_encoding=MessageEncoding.Protobuf,
                    schema_id=register_schema(self._writer, _message_class(one.type_name, fields)),
                )
                ticks = np.arange(n_ticks)
                data, size, n = _encode(fields, 1, {"time_s": ticks * self.dt_s, **one.columns})
                self._write([channel] * n, ticks, _split(data, size, n))
            meta = self._start_metadata | dict(metadata or {}) | {"status": status, "n_ticks": str(self.n_ticks)}
            self._writer.add_metadata(METADATA_NAME, meta)
            self._writer.finish()
        except OSError as exc:
            raise self._write_error(exc, last) from None
        try:
            self.path = self._target.commit()
        except OSError as exc:
            self._keep = True
            raise SimulationError(f"{self.path}: the finished log could not be put in place ({exc.strerror}); "
                                  f"it is kept whole as {self.partial}") from None
        self._finished = True
        return self.path

    def abort(self) -> None:
        """Drop the unfinished log: nothing half-written is left looking like a result."""
        self._target.discard()

    def close(self) -> None:
        """Abort a log that was not finished (keep it, for `recover`, after a failed write); nothing after
        `finish`."""
        if self._keep:
            self._target.release()
        elif not self._finished:
            self.abort()


def _span(rows: slice | None) -> str:
    return "all" if rows is None else f"{rows.start or 0}:{'' if rows.stop is None else rows.stop}"


@dataclass(frozen=True)
class RunLog:
    metadata: dict[str, str]
    time_s: np.ndarray  # (n_ticks,)
    signals: dict[str, np.ndarray]  # name -> (n_logged_replicas, n_ticks)
    lateness_s: np.ndarray | None
    replicas: np.ndarray  # the run's replica number of each row
    #: None for a finalised log; else what was recovered of an unfinished one (a killed run)
    recovered: str | None = None
    #: the per-tick series (`Series`) by topic: field -> (n_ticks,), e.g. series[STICK_TOPIC]["y_raw"]
    series: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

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


@dataclass
class _Records:
    """What a sequential read of an MCAP found: every record of its complete chunks, in order."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[Message]
    metadata: dict[str, str]
    finished: bool  # the footer was reached
    cut: str | None  # why the read stopped early


def _read_records(path: Path) -> _Records:
    """Read an MCAP record by record with CRC checks; a truncated or damaged tail (a killed run's
    open chunk) ends the read, keeping every complete chunk before it."""
    out = _Records({}, {}, [], {}, False, None)
    with open(path, "rb") as fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise SimpilotError(f"{path}: not a readable MCAP log (no MCAP magic)")
        fh.seek(0)
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Schema):
                    out.schemas[record.id] = record
                elif isinstance(record, Channel):
                    out.channels[record.id] = record
                elif isinstance(record, Message):
                    out.messages.append(record)
                elif isinstance(record, Metadata) and record.name == METADATA_NAME:
                    out.metadata = dict(record.metadata)  # the last one holds the final status
                elif isinstance(record, Footer):
                    out.finished = True
        except Exception as exc:  # the mcap library raises several types for a cut or damaged file
            out.cut = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    return out


def read_log(path: str | Path) -> RunLog:
    """Signals of a simpilot MCAP as numpy arrays by name, shaped (n_logged_replicas, n_ticks). An
    unfinished log (a ``.partial`` of a killed run, or a cut file) gives every complete chunk, with
    `recovered` saying so; `recover` makes a finalised log of it."""
    path = Path(path)
    regular_file(path, "a log", SimpilotError)
    try:
        rec = _read_records(path)
    except OSError as exc:
        raise SimpilotError(f"{path}: {exc.strerror}") from None
    if not rec.metadata:
        why = "" if rec.cut is None else f" ({rec.cut})"
        raise SimpilotError(f"{path}: not a readable MCAP log with '{METADATA_NAME}' metadata{why}")
    by_topic: dict[str, tuple[Schema, int, list[bytes]]] = {}
    for m in rec.messages:
        channel = rec.channels[m.channel_id]
        count = int(channel.metadata.get("values_per_field", "1"))
        by_topic.setdefault(channel.topic, (rec.schemas[channel.schema_id], count, []))[2].append(m.data)
    signals: dict[str, np.ndarray] = {}
    time_s, replicas = np.zeros(0), np.zeros(0, dtype=int)
    if SIGNALS_TOPIC in by_topic:
        columns = _decode(*by_topic[SIGNALS_TOPIC])
        time_s = columns.pop("time_s")
        replicas = columns.pop("replica")[0].astype(int)
        signals = {name: values.T for name, values in columns.items()}
    series = {topic: _decode(*found) for topic, found in by_topic.items() if topic not in (SIGNALS_TOPIC, POSES_TOPIC)}
    lateness = series[TIMING_TOPIC]["lateness_s"] if TIMING_TOPIC in series else None
    recovered = None
    if not rec.finished or rec.metadata.get("status") == "running":
        end = f"to t = {time_s[-1]:.2f} s" if time_s.size else "no ticks"
        recovered = (f"{path}: an unfinished log (its run was killed or is still running): {time_s.size} "
                     f"complete tick(s) recovered, {end}")
    return RunLog(rec.metadata, time_s, signals, lateness, replicas, recovered, series)


class LogReadError(SimpilotError):
    """A log `stream_log` cannot read whole: not an MCAP, not finalised (cut short, a killed run's
    ``.partial``) or damaged."""


#: the values a block of `LogStream.blocks` holds by default, and the raw messages decoded at once
STREAM_BLOCK_BYTES, STREAM_DECODE_BYTES = 32 * 1024 * 1024, 8 * 1024 * 1024


@dataclass(frozen=True)
class LogBlock:
    """Consecutive logged ticks: signals of the selected replicas, and their poses at those ticks."""

    time_s: np.ndarray  # (n,)
    signals: dict[str, np.ndarray]  # name -> (n_selected_replicas, n)
    #: frame -> (time_s (m,), translation (m, 3), quaternion (m, 4) as x, y, z, w), as `poses` wrote them
    poses: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]


def _cause(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


class LogStream:
    """A finalised log opened by `stream_log`, no message read yet: its final metadata, the signals in
    log order, the run's number of each selected replica, the ticks logged, the selected replicas' pose
    frames ("replica_R/FRAME") and the run's series topics (`Series`: the timing, a person's stick); `blocks`
    reads it block by block, `series` one series."""

    def __init__(self, path: Path, metadata: dict[str, str], names: tuple[str, ...], replicas: np.ndarray,
                 n_ticks: int, frames: tuple[str, ...], schema: Schema, count: int, rows: slice | np.ndarray,
                 series_topics: tuple[str, ...] = ()):
        self.path, self.metadata, self.names, self.replicas = path, metadata, names, replicas
        self.n_ticks, self.frames, self.series_topics = n_ticks, frames, series_topics
        self._schema, self._count, self._rows = schema, count, rows

    def series(self, topic: str) -> dict[str, np.ndarray]:
        """One series of the run (one row a tick, a run's one replica: small beside the signals), read alone."""
        if topic not in self.series_topics:
            raise SimpilotError(f"{self.path}: the log has no series {topic!r}")
        found = None
        with open(self.path, "rb") as fh:
            try:
                for schema, channel, message in make_reader(fh, validate_crcs=True).iter_messages(topics=[topic]):
                    if found is None:
                        found = (schema, int(channel.metadata.get("values_per_field", "1")), [])
                    found[2].append(message.data)
            except Exception as exc:  # a damaged chunk
                raise LogReadError(f"{self.path}: damaged in its series {topic} ({_cause(exc)})") from None
        return _decode(*found)

    def blocks(self, names: tuple[str, ...] | None = None, block_ticks: int | None = None) -> Iterator[LogBlock]:
        """Blocks of `block_ticks` ticks (default: about STREAM_BLOCK_BYTES of values) of the signals
        `names` (default all), with the poses: memory is bounded by a block whatever the log's size. A
        damaged chunk (they are CRC-checked as they are read) raises LogReadError naming the log."""
        kept = self.names if names is None else tuple(names)
        unknown = [n for n in kept if n not in self.names]
        if unknown:
            raise SimpilotError(f"{self.path}: the log has no signal {', '.join(map(repr, unknown))}")
        if block_ticks is None:
            block_ticks = max(1, STREAM_BLOCK_BYTES // (8 * max(1, len(kept)) * self.replicas.size))
        decode_ticks = max(1, STREAM_DECODE_BYTES // message_bytes(len(self.names), self._count))
        return self._read(kept, block_ticks, decode_ticks)

    def _read(self, kept: tuple[str, ...], block_ticks: int, decode_ticks: int) -> Iterator[LogBlock]:
        """Messages in log-time order (each tick's poses follow its signals), decoded `decode_ticks` at a time."""
        topics = [SIGNALS_TOPIC] + ([POSES_TOPIC] if self.frames else [])
        raw: list[bytes] = []
        parts: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
        poses: list[bytes] = []
        n, t_ns = 0, 0
        with open(self.path, "rb") as fh:
            messages = make_reader(fh, validate_crcs=True).iter_messages(topics=topics)
            while True:
                try:
                    item = next(messages, None)
                except Exception as exc:  # a damaged chunk: bad CRC, bad compression, bad record
                    raise LogReadError(f"{self.path}: damaged after t = {t_ns * 1e-9:.2f} s ({_cause(exc)})") from None
                if item is None:
                    break
                _, channel, message = item
                t_ns = message.log_time
                if channel.topic != SIGNALS_TOPIC:
                    poses.append(message.data)
                    continue
                if n == block_ticks:
                    yield self._block(parts + self._decode(raw, kept), kept, poses)
                    raw, parts, poses, n = [], [], [], 0
                raw.append(message.data)
                n += 1
                if len(raw) == decode_ticks:
                    parts += self._decode(raw, kept)
                    raw = []
        if n:
            yield self._block(parts + self._decode(raw, kept), kept, poses)

    def _decode(self, raw: list[bytes], kept: tuple[str, ...]) -> list[tuple[np.ndarray, dict[str, np.ndarray]]]:
        """The messages `raw` as [(time_s, {name: (n_selected, len(raw))})], [] for none."""
        if not raw:
            return []
        columns = _decode(self._schema, self._count, raw)
        return [(columns["time_s"], {name: columns[name][:, self._rows].T for name in kept})]

    def _block(self, parts: list, kept: tuple[str, ...], poses: list[bytes]) -> LogBlock:
        tracks: dict[str, list] = {}
        for data in poses:
            m = FrameTransform.FromString(data)
            if m.child_frame_id in self.frames:
                t, q = m.translation, m.rotation
                tracks.setdefault(m.child_frame_id, []).append(
                    (m.timestamp.ToNanoseconds() * 1e-9, (t.x, t.y, t.z), (q.x, q.y, q.z, q.w)))
        return LogBlock(np.concatenate([t for t, _ in parts]),
                        {name: np.concatenate([s[name] for _, s in parts], axis=1) for name in kept},
                        {frame: (np.array([t for t, _, _ in track]), np.array([p for _, p, _ in track]),
                                 np.array([q for _, _, q in track])) for frame, track in tracks.items()})


def stream_log(path: str | Path, replicas: slice | None = None) -> LogStream:
    """A finalised log opened for reading block by block (`LogStream.blocks`), the replicas whose run numbers
    lie in `replicas` (default all) selected: its summary section, final metadata record and first message
    read. A log that is not a finalised MCAP (cut short, a killed run's ``.partial``) raises LogReadError
    naming it."""
    path = Path(path)
    regular_file(path, "a log", SimpilotError)
    try:
        with open(path, "rb") as fh:
            if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise LogReadError(f"{path}: not an MCAP log (no MCAP magic)")
            fh.seek(0)
            reader = make_reader(fh, validate_crcs=True)
            try:
                summary = reader.get_summary()
                metadata = [dict(m.metadata) for m in reader.iter_metadata() if m.name == METADATA_NAME]
                first = next(reader.iter_messages(topics=[SIGNALS_TOPIC]), None)
            except Exception as exc:  # the mcap library raises several types for a cut or damaged file
                raise LogReadError(f"{path}: not a finalised MCAP log ({_cause(exc)}); a killed run's "
                                   f"NAME.partial is finalised by `simpilot recover NAME.partial`") from None
    except OSError as exc:
        raise SimpilotError(f"{path}: {exc.strerror}") from None
    if summary is None or not metadata:
        raise LogReadError(f"{path}: not a finalised simpilot log (no summary section or no "
                           f"'{METADATA_NAME}' metadata)")
    if first is None:
        raise LogReadError(f"{path}: the log holds no ticks")
    schema, channel, message = first
    count = int(channel.metadata.get("values_per_field", "1"))
    columns = _decode(schema, count, [message.data])
    names = tuple(n for n in columns if n not in ("time_s", "replica"))
    logged = columns["replica"][0].astype(int)
    keep = logged >= (0 if replicas is None else replicas.start or 0)
    if replicas is not None and replicas.stop is not None:
        keep &= logged < replicas.stop
    rows = np.flatnonzero(keep)
    if rows.size == 0:
        raise SimpilotError(f"{path}: replicas {_span(replicas)} selects none of the logged replicas "
                            f"{logged[0]}..{logged[-1]}")
    selected = set(logged[rows].tolist())
    frames = tuple(f for c in summary.channels.values() if c.topic == POSES_TOPIC
                   for f in c.metadata.get("child_frames", "").split()
                   if int(f.split("/")[0].removeprefix("replica_")) in selected)
    n_ticks = summary.statistics.channel_message_counts.get(channel.id, 0) if summary.statistics else 0
    series = tuple(sorted({c.topic for c in summary.channels.values() if c.topic not in (SIGNALS_TOPIC, POSES_TOPIC)}))
    return LogStream(path, metadata[-1], names, logged[rows], n_ticks, frames, schema, count,
                     slice(None) if rows.size == logged.size else rows, series)


def recover(partial: str | Path) -> tuple[Path, RunLog]:
    """Finalise what a killed run's ``NAME.partial`` holds as ``NAME`` (the next free name if taken),
    status "recovered", its complete chunks rewritten into a finalised MCAP (one that was already
    finalised, killed before its rename, is moved into place as it is); the ``.partial`` is removed.
    Its lock is held throughout: refused while a run is writing it."""
    partial = Path(partial)
    if partial.suffix != PARTIAL_SUFFIX:
        raise SimpilotError(f"{partial}: recover takes the NAME.mcap.partial an unfinished run left")
    regular_file(partial, "a log", SimpilotError)
    final = partial.with_name(partial.name.removesuffix(PARTIAL_SUFFIX))
    with open(partial, "rb") as held:
        try:
            fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SimpilotError(f"{partial}: a simpilot run is still writing this log") from None
        if os.fstat(held.fileno()).st_size == 0:
            raise SimpilotError(f"{partial}: empty (its run was killed before its first tick); remove it")
        rec = _read_records(partial)
        if not rec.metadata:
            raise SimpilotError(f"{partial}: nothing to recover (no '{METADATA_NAME}' metadata: not a simpilot log)")
        if rec.finished and rec.metadata.get("status") != "running":
            path = place(partial, final, own=partial)  # finalised, killed before its rename
            return path, read_log(path)
        fd, scratch = tempfile.mkstemp(prefix=final.name + ".", suffix=".recovering", dir=partial.parent)
        scratch = Path(scratch)
        try:
            with os.fdopen(fd, "wb") as fh:
                writer = Writer(fh, compression=CompressionType.LZ4)
                writer.start(profile="", library="simpilot")
                schema_ids = {i: writer.register_schema(s.name, s.encoding, s.data) for i, s in rec.schemas.items()}
                channel_ids = {i: writer.register_channel(c.topic, c.message_encoding, schema_ids[c.schema_id],
                                                          c.metadata) for i, c in rec.channels.items()}
                for m in rec.messages:
                    writer.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
                n_ticks = sum(rec.channels[m.channel_id].topic == SIGNALS_TOPIC for m in rec.messages)
                writer.add_metadata(METADATA_NAME, rec.metadata | {
                    "status": "recovered", "n_ticks": str(n_ticks), "recovered_from": partial.name,
                    "recovered_cut": rec.cut or "none"})
                writer.finish()
                fh.flush()
                os.fsync(fh.fileno())
            path = place(scratch, final, own=partial)
        except BaseException:
            scratch.unlink(missing_ok=True)
            raise
        partial.unlink()
    sync_folder(path.parent)
    return path, read_log(path)
