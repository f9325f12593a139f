"""A content-addressed on-disk cache of identifications, for the build.

Several chapters identify the same plant from the same record with the same settings
(the estimation set-up of chapters 04 to 10). With ``PVDSE_IDENT_CACHE`` naming a folder
(the build sets ``build/ident-cache``), :func:`~pvdse_helpers.identify.identify` stores
each result there under the SHA-256 of everything it depends on:

- every argument, arrays by dtype, shape and bytes (a record differs in one sample, its
  key differs);
- the code: the syntax trees of ``pvdse_helpers/identify/*.py`` and
  ``pvdse_helpers/features.py`` without docstrings (:mod:`pvdse_helpers.codehash`), and
  the versions of numpy, scipy, scikit-learn and pysindy, so an edit or an upgrade
  starts afresh.

A stored entry is its payload's digest and the pickled result (cloudpickle, since the
pysindy library holds lambdas); one that does not match its digest or does not load is
computed again and replaced. The stored result leaves out the arrays pysindy keeps from
the fit on the ``SINDy`` object (the library matrix on its optimizer, the smoothed
states and stencil on its differentiation: about half an entry), which nothing reads
after the fit; everything :class:`~pvdse_helpers.identify.IdentifiedModel` holds of its
own is stored whole. The warnings the identification raised are stored with it
and raised again on every use, so a cached result warns as a fresh one does. Without the
variable nothing is stored or read: an identification outside the build runs as it is.
"""
from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import inspect
import os
import pickle
import tempfile
import warnings
from dataclasses import fields, is_dataclass, replace
from pathlib import Path

import cloudpickle
import numpy as np
import scipy

from ..codehash import python_digest

#: the environment variable naming the cache folder
CACHE_ENV = "PVDSE_IDENT_CACHE"
_MAGIC = b"pvdse-ident-1\n"


@functools.lru_cache(maxsize=1)
def code_key() -> bytes:
    """Digest of the identification's code and of the libraries it runs on."""
    # pysindy 2.9 s, scikit-learn 3.2 s (python -X importtime): only where a fit is cached (issue 29)
    import pysindy
    import sklearn

    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(here.glob("*.py")) + [here.parent / "features.py"]:
        h.update(path.name.encode() + b"\0" + python_digest(path.read_text(encoding="utf-8")))
    for mod in (np, scipy, sklearn, pysindy):
        h.update(f"{mod.__name__}={getattr(mod, '__version__', '?')}\0".encode())
    return h.digest()


def _feed(h, value) -> bool:
    """Add ``value`` to the hash; False for a value the key cannot name (no caching)."""
    if value is None or isinstance(value, (bool, int, float, str)):
        h.update(f"{type(value).__name__}:{value!r}\0".encode())
    elif isinstance(value, np.ndarray):
        if value.dtype == object:
            return False
        a = np.ascontiguousarray(value)
        h.update(f"array:{a.dtype.str}:{a.shape}\0".encode() + a.tobytes())
    elif isinstance(value, (list, tuple)):
        h.update(f"{type(value).__name__}[{len(value)}\0".encode())
        return all(_feed(h, v) for v in value)
    elif is_dataclass(value) and not isinstance(value, type):
        h.update(f"{type(value).__qualname__}(\0".encode())
        return all(_feed(h, getattr(value, f.name)) for f in fields(value))
    else:
        return False
    return True


def key_of(arguments: dict) -> str | None:
    """The cache key of one call's bound arguments, or None when one of them cannot be
    named by value (the call then runs uncached)."""
    h = hashlib.sha256(code_key())
    for name in sorted(arguments):
        h.update(name.encode() + b"=")
        if not _feed(h, arguments[name]):
            return None
    return h.hexdigest()


def _load(path: Path):
    data = path.read_bytes()
    if not data.startswith(_MAGIC):
        raise ValueError("not a cache entry")
    digest, payload = data[len(_MAGIC):len(_MAGIC) + 32], data[len(_MAGIC) + 32:]
    if hashlib.sha256(payload).digest() != digest:
        raise ValueError("digest mismatch")
    return pickle.loads(payload)


#: ``{attribute of the SINDy object: its fit-time arrays}`` left out of a stored result
_FIT_ARRAYS = {"optimizer": ("Theta_",), "differentiation_method": ("smoothed_x_", "stencil")}


def _lean(result):
    """``result`` with a shallow copy of its ``sindy`` that lacks :data:`_FIT_ARRAYS`."""
    sindy = getattr(result, "sindy", None)
    if sindy is None or not is_dataclass(result):
        return result
    sindy = copy.copy(sindy)
    for part_name, arrays in _FIT_ARRAYS.items():
        part = getattr(sindy, part_name, None)
        if part is not None and hasattr(part, "__dict__"):
            part = copy.copy(part)
            for name in arrays:
                part.__dict__.pop(name, None)
            setattr(sindy, part_name, part)
    return replace(result, sindy=sindy)


def _store(path: Path, entry):
    payload = cloudpickle.dumps(entry)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    with os.fdopen(fd, "wb") as fh:
        fh.write(_MAGIC + hashlib.sha256(payload).digest() + payload)
    os.replace(tmp, path)               # whole or not at all, also with two writers


def _log_use(folder: Path, what: str, key: str):
    """One line per use in ``folder/uses.log`` (``computed`` or ``reused``, the key, the
    process): what :func:`use_counts` sums for the build's figures."""
    try:
        with open(folder / "uses.log", "a", encoding="utf-8") as fh:   # appends are atomic
            fh.write(f"{what} {key} {os.getpid()}\n")
    except OSError:
        pass


def use_counts(folder) -> dict:
    """``{"computed": n, "reused": m}`` of the uses logged in ``folder/uses.log``."""
    out = {"computed": 0, "reused": 0}
    try:
        for line in (Path(folder) / "uses.log").read_text(encoding="utf-8").splitlines():
            what = line.split(" ", 1)[0]
            if what in out:
                out[what] += 1
    except OSError:
        pass
    return out


@contextlib.contextmanager
def disabled():
    """Identifications inside the block neither read nor write the cache: a fit whose time
    is measured must run, since a stored result loads in a few milliseconds (chapter 09's
    re-identification time on one record measured 2.2 ms CPU with the cache against
    39 ms without it). The variable is the process's: the block is for one thread's fits."""
    folder = os.environ.pop(CACHE_ENV, None)
    try:
        yield
    finally:
        if folder is not None:
            os.environ[CACHE_ENV] = folder


def cached(func):
    """``func`` (an identification: arrays and settings in, a result out) through the
    cache folder of :data:`CACHE_ENV`, when it is set."""
    signature = inspect.signature(func)

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        folder = os.environ.get(CACHE_ENV)
        if not folder:
            return func(*args, **kwargs)
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        key = key_of(bound.arguments)
        if key is None:
            return func(*args, **kwargs)
        path = Path(folder) / key[:2] / f"{key}.pkl"
        entry = None
        if path.exists():
            try:
                entry = _load(path)
            except Exception:            # damaged, truncated, or from another pickle: redo
                entry = None
        if entry is None:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                result = func(*args, **kwargs)
            entry = {"result": result,
                     "warnings": [(w.category, str(w.message)) for w in caught]}
            _store(path, {**entry, "result": _lean(result)})
            entry["fresh"] = True
        _log_use(Path(folder), "computed" if entry.get("fresh") else "reused", key)
        entry.pop("fresh", None)
        for category, message in entry["warnings"]:
            warnings.warn(message, category, stacklevel=2)
        return entry["result"]

    wrapper.uncached = func
    return wrapper
