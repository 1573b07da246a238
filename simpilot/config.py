"""Reading TOML data files with one clear message per mistake.

`Section` wraps a TOML table together with where it came from, so every
accessor can name the file and the key that is wrong. Every key an accessor asks
for is part of the table's schema; `Section.refuse_unknown` then refuses any
other key, in the table and in every table it handed out. Inside `recording`, every
accessor also notes what it asked for (`Field`: the key, its type, default and
allowed values): the file-format reference is generated from these notes
(`simpilot.schema`), so it cannot drift from what the loaders enforce.
"""

from __future__ import annotations

import copy
import errno
import functools
import math
import stat
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from difflib import get_close_matches
from pathlib import Path
from typing import Any, Iterable, Iterator

from .errors import ConfigError


#: the largest data file (task, aircraft, filter, stick, study) read: a run's log holds its files, within
#: the metadata budget of `resources.METADATA_BYTES`
MAX_DATA_FILE_BYTES = 256 * 1024
#: the longest name a data file may give (a task's, a signal's)
MAX_NAME_CHARS = 200
#: what a path is when it is not a regular file, by its stat mode
_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


@dataclass(frozen=True)
class Field:
    """What one accessor asked of a data file (`recording`): in the file `file`, the table at `table` (keys from
    the root; ``KEY[]`` an array of tables; an upper-case placeholder such as ``VARIANT`` stands for the names
    the file chooses, `Section.names`) holds `key` of type `kind` (``string``, ``number``, ``table``, ...);
    `default` None when it has none; `required` when its absence is refused; `allowed` its choices or bounds in
    words; `example` the file's value."""

    file: str | None
    table: tuple[str, ...]
    key: str
    kind: str
    default: Any = None
    required: bool = False
    allowed: str = ""
    example: Any = None  # the value in the file read, when there was one


#: the notes of the current `recording` (None: not recording)
_RECORDING: list[Field] | None = None


@contextmanager
def recording() -> Iterator[list[Field]]:
    """Every accessor's `Field` while the block runs (for the file-format reference)."""
    global _RECORDING
    outer, _RECORDING = _RECORDING, []
    try:
        yield _RECORDING
    finally:
        _RECORDING = outer


def regular_file(path: Path, what: str, error: type[Exception] = ConfigError) -> int:
    """The size of `path`, a regular file (symbolic links followed); else one `error` saying what it is instead
    (missing, a folder, a pipe or device, a loop of links, unreadable). `what` names the expected file."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except OSError as exc:
        why = "a loop of symbolic links" if exc.errno == errno.ELOOP else exc.strerror or str(exc)
        raise error(f"{path}: {why}") from None
    for test, kind in _KINDS:
        if test(info.st_mode):
            raise error(f"{path}: is {kind}, not {what}")
    return info.st_size


@functools.lru_cache(maxsize=32)
def _parsed(text: str) -> dict:
    """tomllib's parse of a file's text, kept for the next read of the same text (a task's vehicle file is read by
    the design plant, the signal map and every run's block)."""
    return tomllib.loads(text)


def read_toml(path: str | Path) -> tuple["Section", str]:
    """Parse a TOML file; return its root section and its text (for run metadata)."""
    path = Path(path)
    size = regular_file(path, "a TOML file")
    if size > MAX_DATA_FILE_BYTES:
        raise ConfigError(f"{path}: {size:,} bytes, larger than a data file may be ({MAX_DATA_FILE_BYTES:,} bytes: "
                          "a run's log keeps a copy of it)")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    text = text.replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as text-mode reading gives
    try:
        data = copy.deepcopy(_parsed(text))  # a fresh copy: a task's variant and overrides edit theirs
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed TOML: arrays or tables nested too deeply") from None
    return Section(data, str(path), path.parent, str(path)), text


#: simpilot's data files by the table that marks them, for a message when one is given where another is wanted
_FILE_KINDS = (("task", "a task file"), ("jsbsim", "a JSBSim pursuit (aircraft) file"),
               ("noises", "a disturbance filter file"), ("model", "an aircraft (linear model) file"),
               ("axes", "a stick file"), ("cases", "a table of Hess's structural pilots"))


def file_kind(data: dict) -> str | None:
    """What kind of simpilot data file a parsed TOML is ("a task file", ...), or None."""
    return next((kind for key, kind in _FILE_KINDS if key in data), None)


def label(key: str) -> str:
    """A key of the file as a message shows it: as written when printable on one line, else quoted."""
    return key if key.isprintable() else repr(key)


def did_you_mean(word: str, options: Iterable[str]) -> str:
    """The hint "; did you mean 'x'?" for the option closest to `word`, or "" when none is close."""
    close = get_close_matches(word, list(options), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


@dataclass(frozen=True)
class Section:
    """One TOML table, its location for messages, and the folder relative paths start from.

    It remembers the keys its accessors asked for (present or not: the table's schema) and the
    child tables it handed out, for `refuse_unknown`."""

    data: dict[str, Any]
    where: str
    folder: Path
    file: str | None = field(default=None, compare=False)  # the file read, for `recording`
    table: tuple[str, ...] = field(default=(), compare=False)  # keys from the root, for `recording`
    _known: set[str] = field(default_factory=set, init=False, repr=False, compare=False)
    #: the placeholder of a table whose keys are names the file chooses (`names`)
    _placeholder: list[str] = field(default_factory=list, init=False, repr=False, compare=False)
    _tables: dict[str, "Section"] = field(default_factory=dict, init=False, repr=False, compare=False)
    _arrays: dict[str, list["Section"]] = field(default_factory=dict, init=False, repr=False, compare=False)

    def _note(self, key: str, kind: str, default: Any = None, required: bool = False, allowed: str = "") -> None:
        if _RECORDING is not None:
            named = bool(self._placeholder) and (key in self.data or key == self._placeholder[0])
            _RECORDING.append(Field(self.file, self.table, self._placeholder[0] if named else key, kind, default,
                                    required and not named, allowed, self.data.get(key)))

    def _child(self, key: str) -> tuple[str, ...]:
        return self.table + ((self._placeholder[0] if self._placeholder and key in self.data else key),)

    def names(self, placeholder: str, kind: str = "table") -> list[str]:
        """The keys of a table whose keys are names the file chooses (variants, outputs, columns), each of
        them part of its schema; `placeholder` (``VARIANT``) and `kind` describe them in the reference."""
        if not self._placeholder:
            self._placeholder.append(placeholder)
        self._note(placeholder, kind)
        self._known.update(self.data)
        return list(self.data)

    def _missing(self, key: str) -> ConfigError:
        return ConfigError(f"{self.where}: missing key '{key}'{self.misspelling(key)}")

    def misspelling(self, key: str) -> str:
        """For a message that `key` is absent: " (is 'kye' a misspelling of it?)" naming the closest key of the
        table not asked for so far, or "" when none is close."""
        close = get_close_matches(key, [k for k in self.data if k not in self._known], n=1)
        return f" (is {close[0]!r} a misspelling of it?)" if close else ""

    def accept(self, *keys: str) -> None:
        """Keys of the schema no accessor reads here (documentation such as ``source``)."""
        for key in keys:
            self._note(key, "any")
        self._known.update(keys)

    def refuse_unknown(self, children: bool = True) -> None:
        """One ConfigError for the first key, of this table or (`children`) of a table it handed out, that is not
        in its schema, with the closest key of that schema."""
        for key, value in self.data.items():
            if key not in self._known:
                what = ("table" if isinstance(value, dict) else
                        "array of tables" if isinstance(value, list) and value and all(isinstance(v, dict) for v in value)
                        else "key")
                absent = [k for k in self._known if k not in self.data]
                hint = did_you_mean(key, absent) or did_you_mean(key, self._known) or (
                    f" (known: {', '.join(sorted(self._known))})" if self._known else " (the table takes no keys)")
                raise ConfigError(f"{self.where}: unknown {what} {key!r}{hint}")
        if children:
            for sec in [*self._tables.values(), *(s for array in self._arrays.values() for s in array)]:
                sec.refuse_unknown()

    def has(self, key: str) -> bool:
        self._note(key, "optional")
        self._known.add(key)
        return key in self.data

    def get(self, key: str, default: Any = None) -> Any:
        """The raw value (checked by the caller)."""
        self._note(key, "any", default)
        self._known.add(key)
        return self.data.get(key, default)

    def section(self, key: str, default_empty: bool = False) -> "Section":
        self._note(key, "table", required=not default_empty)
        self._known.add(key)
        value = self.data.get(key)
        if value is None and not default_empty:
            raise self._missing(key)
        if value is not None and not isinstance(value, dict):
            raise ConfigError(f"{self.where}: '{key}' must be a table")
        if key not in self._tables:
            self._tables[key] = Section(value or {}, f"{self.where}.{label(key)}", self.folder, self.file,
                                        self._child(key))
        return self._tables[key]

    def sections(self, key: str) -> list["Section"]:
        """An array of tables (``[[key]]``); empty when absent."""
        self._note(key, "array of tables")
        self._known.add(key)
        value = self.data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ConfigError(f"{self.where}: '{key}' must be an array of tables ([[{key}]])")
        if key not in self._arrays:
            self._arrays[key] = [Section(v, f"{self.where}.{key}[{i}]", self.folder, self.file,
                                         self._child(key)[:-1] + (f"{self._child(key)[-1]}[]",))
                                 for i, v in enumerate(value)]
        return list(self._arrays[key])

    def string(self, key: str, default: str | None = None, _kind: str = "string") -> str:
        self._note(key, _kind, default, default is None)
        value = self.get(key, default)
        if value is None:
            raise self._missing(key)
        if not isinstance(value, str):
            raise ConfigError(f"{self.where}: '{key}' must be a string, got {value!r}")
        return value

    def name(self, key: str) -> str:
        """A name (of a task, a signal, a row, a case): a string printable on one line, of at most
        `MAX_NAME_CHARS`."""
        value = self.string(key, _kind="name")
        if len(value) > MAX_NAME_CHARS:
            raise ConfigError(f"{self.where}: '{key}' is a name of {len(value):,} characters; at most "
                              f"{MAX_NAME_CHARS} (it is printed and logged)")
        if not value or not value.isprintable():
            raise ConfigError(f"{self.where}: '{key}' must be a name on one line, got {value!r}")
        return value

    def choice(self, key: str, options: tuple[str, ...], default: str | None = None) -> str:
        self._note(key, "string", default, default is None, "one of " + ", ".join(f"``{o}``" for o in options))
        value = self.string(key, default)
        if value not in options:
            raise ConfigError(
                f"{self.where}: '{key}' = {value!r} is not one of {', '.join(options)}"
            )
        return value

    def boolean(self, key: str, default: bool) -> bool:
        self._note(key, "boolean", default)
        value = self.get(key, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self.where}: '{key}' must be true or false, got {value!r}")
        return value

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float:
        self._note(key, "number", default, default is None, "> 0" if positive else ">= 0" if nonnegative else "")
        value = self.get(key, default)
        if value is None:
            raise self._missing(key)
        return check_number(value, f"{self.where}: '{key}'", positive=positive, nonnegative=nonnegative)

    def integer(self, key: str, default: int | None = None, *, minimum: int | None = None) -> int:
        self._note(key, "integer", default, default is None, "" if minimum is None else f">= {minimum}")
        value = self.get(key, default)
        if value is None:
            raise self._missing(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{self.where}: '{key}' must be an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise ConfigError(f"{self.where}: '{key}' = {value} must be >= {minimum}")
        return value

    def strings(self, key: str) -> list[str]:
        """A list of names (strings printable on one line)."""
        self._note(key, "list of strings", required=True)
        value = self.get(key)
        if value is None:
            raise self._missing(key)
        if not isinstance(value, list) or not all(isinstance(v, str) and v.isprintable() for v in value):
            raise ConfigError(f"{self.where}: '{key}' must be a list of strings (names on one line)")
        return list(value)

    def numbers(self, key: str) -> list[float]:
        """A non-empty list of finite numbers."""
        self._note(key, "list of numbers", required=True, allowed="non-empty")
        value = self.get(key)
        if value is None:
            raise self._missing(key)
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{self.where}: '{key}' must be a list of numbers")
        return [check_number(v, f"{self.where}: '{key}' entry") for v in value]

    def path(self, key: str) -> Path:
        """A file path, relative to the folder of the file that names it."""
        self._note(key, "path", required=True, allowed="relative to this file's folder")
        return (self.folder / self.string(key)).resolve()

    def numbers_except(self, reserved: tuple[str, ...]) -> dict[str, float]:
        """All keys but the reserved ones, as name -> finite number (matrix-row style tables); every key
        of the table is then part of its schema."""
        self.names("NAME", "number")
        for key in reserved:
            self._note(key, "any")
        return {
            key: check_number(value, f"{self.where}: entry {key!r}")
            for key, value in self.data.items()
            if key not in reserved
        }


def check_number(
    value: Any, what: str, *, positive: bool = False, nonnegative: bool = False
) -> float:
    """A finite real number, else one ConfigError naming `what`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{what} is not finite ({value})")
    if positive and value <= 0:
        raise ConfigError(f"{what} = {value} must be > 0")
    if nonnegative and value < 0:
        raise ConfigError(f"{what} = {value} must be >= 0")
    return value
