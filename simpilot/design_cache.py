"""Design steps kept on disk between runs: a sum of sines from its filter, a crossover pilot by McRuer's rules.

Both are pure functions of numbers, and both search with scipy.optimize, whose import alone costs a run more than
the whole design. A result is kept as JSON under a key that hashes every input (arrays by dtype, shape and bytes;
dataclasses field by field), the source of the whole simpilot package, and the versions of Python, numpy and
scipy: any edit of simpilot or an upgrade misses, and a miss computes afresh. A computed result goes through the
same JSON as a kept one, so a hit and a miss give the same numbers bit for bit (floats keep every digit in
JSON). The directory is ``$SIMPILOT_CACHE_DIR``, else ``$XDG_CACHE_HOME/simpilot``, else ``~/.cache/simpilot``;
``SIMPILOT_CACHE_DIR=off`` turns the cache off. A file that cannot be read or written is a miss, never an
error: the cache only saves time.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, TypeVar

import numpy as np

#: the environment variable naming the cache's directory ("off": no cache)
CACHE_ENV = "SIMPILOT_CACHE_DIR"

T = TypeVar("T")


def directory() -> Path | None:
    """The cache's directory (not created here), or None when the cache is off."""
    named = os.environ.get(CACHE_ENV)
    if named is not None:
        return None if named.strip().lower() in ("", "off") else Path(named)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "simpilot"


@lru_cache(maxsize=1)
def code_version() -> str:
    """A hash of every Python source file of the simpilot package and of Python's, numpy's and scipy's versions."""
    import scipy

    h = hashlib.sha256(f"{sys.version}|{np.__version__}|{scipy.__version__}".encode())
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _feed(h: "hashlib._Hash", value: Any) -> None:
    """Hash `value` with its type and structure (arrays, dataclasses, containers, scalars; nothing else)."""
    if isinstance(value, np.ndarray):
        h.update(f"array{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(f"<{type(value).__module__}.{type(value).__qualname__}".encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _feed(h, getattr(value, f.name))
        h.update(b">")
    elif isinstance(value, (tuple, list)):
        h.update(f"{type(value).__name__}{len(value)}(".encode())
        for v in value:
            _feed(h, v)
        h.update(b")")
    elif isinstance(value, dict):
        h.update(f"dict{len(value)}(".encode())
        for k in sorted(value, key=repr):
            _feed(h, k)
            _feed(h, value[k])
        h.update(b")")
    elif value is None or isinstance(value, (bool, int, float, complex, str, np.number, np.bool_)):
        h.update(f"{type(value).__name__}:{value!r}".encode())
    else:
        raise TypeError(f"design_cache cannot key a {type(value).__qualname__}")


def key(kind: str, *inputs: Any) -> str:
    """The key of `kind`'s result for these inputs under this code."""
    h = hashlib.sha256(f"{kind}|{code_version()}".encode())
    for value in inputs:
        _feed(h, value)
    return h.hexdigest()


def cached(kind: str, inputs: tuple, compute: Callable[[], T], encode: Callable[[T], Any],
           decode: Callable[[Any], T]) -> T:
    """decode(the kept JSON of `kind` for `inputs`), or decode(encode(compute())) kept for the next run."""
    where = directory()
    try:
        path = None if where is None else where / kind / f"{key(kind, *inputs)}.json"
    except OSError:  # simpilot's source cannot be read (code_version): no cache
        path = None
    if path is not None:
        try:
            return decode(json.loads(path.read_text()))
        except (OSError, ValueError, KeyError, TypeError, IndexError):
            pass
    text = json.dumps(encode(compute()))
    if path is not None:
        _keep(path, text)
    return decode(json.loads(text))


def _keep(path: Path, text: str) -> None:
    """Write `text` to `path` whole or not at all (a temporary file renamed, also with two runs writing at once);
    a folder that cannot be written is left as it is."""
    part = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, suffix=".part", delete=False) as f:
            part = f.name
            f.write(text)
        os.replace(part, path)
    except OSError:
        if part is not None:
            Path(part).unlink(missing_ok=True)
