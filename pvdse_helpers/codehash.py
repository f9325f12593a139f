"""Digests of what code does, not of how it is written: the build's cache key.

A change that touches only a docstring or a comment must re-execute nothing, so:

- a Python file is hashed by its syntax tree with docstrings removed
  (:func:`python_digest`; comments never reach the tree);
- a notebook by the sequence of its cell types, the tags of its code cells and their
  code without comments (:func:`notebook_digest`); markdown text is left out, and the
  build refreshes it in the page from the source (:func:`pvdse_helpers.build.stage`);
- any other file by its bytes.

A file that does not parse is hashed by its bytes (its next edit then counts).
"""
from __future__ import annotations

import ast
import hashlib
import io
import json
import sys
import tokenize
from pathlib import Path

from . import userstore


def _strip_docstrings(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(
                    getattr(body[0], "value", None), ast.Constant) and isinstance(
                    body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return tree


def python_digest(source: str) -> bytes:
    """The syntax tree of ``source`` without docstrings, as bytes (raw text on a
    syntax error)."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return source.encode()
    return ast.dump(_strip_docstrings(tree), include_attributes=False).encode()


def code_tokens(source: str) -> bytes:
    """The tokens of a cell's code without comments and blank lines (IPython magics
    included as tokens; the raw text when it does not tokenize)."""
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.ENCODING}
    try:
        toks = [(t.type, t.string) for t in tokenize.generate_tokens(io.StringIO(source).readline)
                if t.type not in skip]
    except (tokenize.TokenError, IndentationError, SyntaxError):
        return source.encode()
    return json.dumps(toks).encode()


def notebook_digest(nb: dict) -> bytes:
    """What a notebook computes: cell types in order, code cells' tags and code tokens."""
    parts = []
    for cell in nb.get("cells", []):
        kind = cell.get("cell_type")
        if kind == "code":
            src = cell.get("source", "")
            src = "".join(src) if isinstance(src, list) else src
            tags = sorted(cell.get("metadata", {}).get("tags", []))
            parts.append(["code", tags, code_tokens(src).decode()])
        else:
            parts.append([kind])
    kernel = nb.get("metadata", {}).get("kernelspec", {}).get("name")
    return json.dumps([kernel, parts]).encode()


#: (suffix, sha256 of the file's bytes) -> digest. A build hashes the same package files
#: once per chapter (each chapter's cache key covers them all), and parsing every Python
#: file each time cost about 10 s of a full build's CPU; hashing bytes is cheap, and a
#: file whose bytes changed is looked up under its new bytes.
_DIGESTS: dict = {}
#: whether _DIGESTS holds entries the store (:func:`store_path`) lacks; None before the
#: store is read
_UNSAVED = None
#: the most entries the store keeps (the newest): a few hundred per version of the sources
MAX_STORED = 5000


def store_path() -> Path:
    """Where the digests outlive a process (:func:`pvdse_helpers.userstore.folder`), so
    that a new command parses only the files whose bytes no earlier one has seen: a
    chapter's rerun spent 4 s of its 15 s parsing the package's 150 files again. One
    file per Python version, whose ``ast.dump`` text may differ. A digest is a function
    of the bytes alone, so a stale or foreign entry is never wrong, only unused."""
    return userstore.folder() / f"codehash-py{sys.version_info[0]}{sys.version_info[1]}.json"


def _load_store():
    global _UNSAVED
    _UNSAVED = False
    try:
        for stored_key, value in userstore.read(store_path()).items():
            suffix, _, key = stored_key.partition(":")
            _DIGESTS.setdefault((suffix, bytes.fromhex(key)), bytes.fromhex(value))
    except (ValueError, AttributeError, TypeError):
        pass                         # a damaged store: parse, then replace it


def save_digests():
    """Write the digests to :func:`store_path` when this process computed new ones (the
    newest :data:`MAX_STORED`; :func:`pvdse_helpers.userstore.write`: whole and renamed
    into place)."""
    global _UNSAVED
    if not _UNSAVED:
        return
    items = list(_DIGESTS.items())[-MAX_STORED:]
    if userstore.write(store_path(), {f"{suffix}:{key.hex()}": value.hex()
                                      for (suffix, key), value in items}):
        _UNSAVED = False


def file_digest(path) -> bytes:
    """sha256 (raw bytes) of one file by the rules of this module (remembered for the
    same bytes: a file read again unchanged, in this process or, once
    :func:`save_digests` has run, in another, is not parsed again)."""
    global _UNSAVED
    if _UNSAVED is None:
        _load_store()
    path = Path(path)
    data = path.read_bytes()
    key = (path.suffix, hashlib.sha256(data).digest())
    if key not in _DIGESTS:
        _DIGESTS[key] = _digest(path.suffix, data)
        _UNSAVED = True
    return _DIGESTS[key]


def _digest(suffix: str, data: bytes) -> bytes:
    if suffix == ".py":
        data = python_digest(data.decode("utf-8", errors="surrogateescape"))
    elif suffix == ".ipynb":
        try:
            data = notebook_digest(json.loads(data))
        except ValueError:
            pass
    return hashlib.sha256(data).digest()


__all__ = ["python_digest", "code_tokens", "notebook_digest", "file_digest", "save_digests"]
