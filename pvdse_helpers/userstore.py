"""Small JSON files in the user's cache folder that let a new command skip work an earlier
one did: what a value is a pure function of (a file's bytes, a tool's version) is its
key, so a stale or foreign entry is never wrong, only unused.

Readers get ``{}`` for a missing or damaged file (the caller computes again and the next
write replaces it); writers write the whole file and rename it into place, so a reader
never sees half a file and of two writers the last one's file stands; a read-only home
only means the next command computes again.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def folder() -> Path:
    """``$XDG_CACHE_HOME/pvdse``, else ``~/.cache/pvdse`` (not created here)."""
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "pvdse"


def read(path) -> dict:
    """The JSON object stored at ``path``; ``{}`` when there is none or it is damaged."""
    try:
        stored = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return stored if isinstance(stored, dict) else {}


def write(path, obj: dict) -> bool:
    """Write ``obj`` as JSON to ``path``, whole and renamed into place; False when the
    folder cannot be written."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(obj, f)
        os.replace(tmp, path)
        return True
    except OSError:
        return False


__all__ = ["folder", "read", "write"]
