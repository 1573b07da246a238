"""A campaign's tidy table: one row per replica, written chunk by chunk as the chunks finish.

``NAME.csv`` has the columns task, variant, disturbance, pilot, point, one per swept key (its dotted key),
seed, chunks, chunk, replica (within the point), run_in_s, window_s, ``rms_SIGNAL`` per score (the
replica's RMS over the window) and ``chunk_sha256``: the SHA-256 of its chunk's rows (every other cell, in
replica order), the same on each of them. Floats are written in their shortest exact form, so a table read
back gives the numbers to the last bit. ``NAME.json`` beside it holds the campaign's definition: a table is
resumed only by the same campaign, and only its complete chunks whose rows match their digest are kept (a
chunk cut by a kill, or edited since, is run again). When the campaign ends the table is put in order and
``NAME.parquet`` is written too if pyarrow is installed.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .errors import ConfigError, SimulationError

SCORE_PREFIX = "rms_"
LEADING = ("task", "variant", "disturbance", "pilot", "point")
TRAILING = ("seed", "chunks", "chunk", "replica", "run_in_s", "window_s")
INTEGERS = ("point", "chunks", "chunk", "replica")
DIGEST = "chunk_sha256"


def chunk_digest(rows: list[list[str]]) -> str:
    """The SHA-256 of a chunk's rows, as written (without their digest cells)."""
    text = "\n".join(",".join(row) for row in rows)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def cell(value: Any) -> str:
    """A value as the table writes it: floats exactly (repr), booleans and arrays as TOML/JSON would."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, str, np.integer)):
        return str(value)
    if value is None:
        return ""
    return json.dumps(value, sort_keys=True, default=str)


def free_path(path: Path) -> Path:
    """`path`, or the first ``STEM-1.csv``, ``STEM-2.csv``, ... whose table and definition do not exist yet."""
    candidate, i = path, 0
    while candidate.exists() or candidate.with_suffix(".json").exists():
        i += 1
        candidate = path.with_name(f"{path.stem}-{i}{path.suffix}")
    return candidate


def differences(stored: dict, definition: dict) -> list[str]:
    """The entries in which a table's stored definition and a campaign's differ."""
    normal = json.loads(json.dumps(definition, sort_keys=True, default=str))
    return sorted(k for k in set(stored) | set(normal) if stored.get(k) != normal.get(k))


def find_table(folder: Path, definition: dict) -> Path | None:
    """The most recently written table in `folder` of the campaign `definition` (None when there is none)."""
    found = []
    for path in folder.glob("*.csv"):
        try:
            stored = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(stored, dict) and not differences(stored, definition):
            found.append((path.stat().st_mtime_ns, path))
    return max(found)[1] if found else None


class ResultsTable:
    """The table of one campaign: `create` a new one, or `resume` one whose definition is the campaign's."""

    def __init__(self, path: Path, definition: dict, keys: tuple[str, ...], scores: tuple[str, ...]):
        if path.suffix != ".csv":
            raise ConfigError(f"{path}: a campaign table is a .csv file")
        self.path, self.definition, self.keys, self.scores = path, definition, keys, scores
        self.columns = LEADING + keys + TRAILING + tuple(SCORE_PREFIX + s for s in scores) + (DIGEST,)
        #: (point, pilot, chunk) -> {score: per-replica values} of the chunks the table holds
        self.done: dict[tuple[int, str, int], dict[str, np.ndarray]] = {}
        #: (point, pilot, chunk) of the complete chunks a resumed table held whose rows did not match their digest
        self.mismatched: list[tuple[int, str, int]] = []
        self._file = None

    @property
    def definition_path(self) -> Path:
        return self.path.with_suffix(".json")

    @classmethod
    def create(cls, path: Path, definition: dict, keys, scores) -> "ResultsTable":
        table = cls(path, definition, tuple(keys), tuple(scores))
        path.parent.mkdir(parents=True, exist_ok=True)
        table.definition_path.write_text(json.dumps(definition, indent=1, sort_keys=True, default=str) + "\n",
                                         encoding="utf-8")
        table._file = path.open("x", encoding="utf-8", newline="")
        table._write([table.columns])
        return table

    @classmethod
    def resume(cls, path: Path, definition: dict, keys, scores, sizes: list[int]) -> "ResultsTable":
        """The table at `path` with its complete chunks (`sizes`: replicas per chunk) in `done`, rewritten with
        those alone; refused when its definition is not `definition`."""
        table = cls(path, definition, tuple(keys), tuple(scores))
        if not path.is_file():
            raise ConfigError(f"{path}: no campaign table to resume")
        try:
            stored = json.loads(table.definition_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: no campaign table to resume ({table.definition_path.name} is missing)") from None
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{table.definition_path}: not a campaign definition: {exc}") from None
        differ = differences(stored, definition)
        if differ:
            raise ConfigError(f"{path} was written by another campaign: it differs in {', '.join(differ)} "
                              f"(run the same command with --resume, or start a new table)")
        table._replace(table._read_rows(sizes))
        table._file = path.open("a", encoding="utf-8", newline="")
        return table

    def _read_rows(self, sizes: list[int]) -> list[list[str]]:
        """The rows of complete chunks whose rows match their digest (each chunk's rows, in replica order, once)."""
        try:
            with self.path.open(encoding="utf-8", newline="") as f:
                lines = list(csv.reader(f))
        except FileNotFoundError:
            raise ConfigError(f"{self.path}: no campaign table to resume") from None
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ConfigError(f"{self.path}: not a campaign table: {exc}") from None
        if not lines or tuple(lines[0]) != self.columns:
            raise ConfigError(f"{self.path}: its columns are not this campaign's")
        col = {c: i for i, c in enumerate(self.columns)}
        chunks: dict[tuple[int, str, int], list[list[str]]] = {}
        for row in lines[1:]:
            if len(row) != len(self.columns):
                continue  # a line cut by a kill
            try:
                key = (int(row[col["point"]]), row[col["pilot"]], int(row[col["chunk"]]))
            except ValueError:
                continue
            chunks.setdefault(key, []).append(row)
        kept = []
        for key, rows in chunks.items():
            point, pilot, chunk = key
            if not 0 <= chunk < len(sizes) or [r[col["replica"]] for r in rows] != \
                    [str(sum(sizes[:chunk]) + j) for j in range(sizes[chunk])]:
                continue  # incomplete (or repeated): run again
            if {r[-1] for r in rows} != {chunk_digest([r[:-1] for r in rows])}:
                self.mismatched.append(key)  # edited or damaged since it was written: run again
                continue
            try:
                self.done[key] = {s: np.array([float(r[col[SCORE_PREFIX + s]]) for r in rows]) for s in self.scores}
            except ValueError:
                continue
            kept += rows
        return kept

    def append(self, fixed: dict[str, Any], point_values: dict[str, Any], chunk: int, first_replica: int,
               trailing: dict[str, Any], scores: dict[str, np.ndarray]) -> None:
        """One finished chunk's rows, handed to the disk before this returns."""
        n = len(next(iter(scores.values())))
        rows = []
        for j in range(n):
            values = {**fixed, **point_values, **trailing, "chunk": chunk, "replica": first_replica + j,
                      **{SCORE_PREFIX + s: v[j] for s, v in scores.items()}}
            rows.append([cell(values.get(c)) for c in self.columns[:-1]])
        digest = chunk_digest(rows)
        self._write([row + [digest] for row in rows])

    def _replace(self, rows: list[list[str]]) -> None:
        """The table rewritten with its header and `rows`, on the disk before it replaces the old one."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", encoding="utf-8", newline="") as out:
            csv.writer(out, lineterminator="\n").writerows([self.columns, *rows])
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, self.path)

    def _write(self, rows: Iterable[list]) -> None:
        try:
            csv.writer(self._file, lineterminator="\n").writerows(rows)
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:  # a full disk: the chunks written before are whole, and kept
            raise SimulationError(f"{self.path}: cannot write the table ({exc.strerror or exc})") from None

    def close(self) -> None:
        if self._file is not None:
            # every chunk was flushed and synced as it was written; a flush failing here is one `_write` reported
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None

    def finish(self, pilots: tuple[str, ...]) -> Path | None:
        """A complete campaign's table in order (point, pilot, replica), and as ``NAME.parquet`` with typed
        columns when pyarrow is installed (its path, else None)."""
        self.close()
        with self.path.open(encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
        rows.sort(key=lambda r: (int(r["point"]), pilots.index(r["pilot"]), int(r["replica"])))
        self._replace([[r[c] for c in self.columns] for r in rows])
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            return None
        data = {c: [r[c] for r in rows] if c == DIGEST else
                _typed([r[c] for r in rows], c in INTEGERS or c == "seed",
                       c in ("run_in_s", "window_s") or c.startswith(SCORE_PREFIX)) for c in self.columns}
        out = self.path.with_suffix(".parquet")
        pq.write_table(pa.table(data), out)
        return out


def _typed(texts: list[str], integer: bool, real: bool) -> list:
    """A column's values typed: integers (as text when they do not fit 64 bits), floats (blank: missing),
    else numbers where every entry is one, else text."""
    if integer:
        values = [int(t) for t in texts]
        return values if all(-2**63 <= v < 2**63 for v in values) else texts
    if real:
        return [float(t) if t else None for t in texts]
    for kind in (int, float):
        try:
            return [kind(t) for t in texts]
        except ValueError:
            pass
    return texts
