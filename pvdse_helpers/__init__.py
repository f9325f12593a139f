"""pvdse: the reproducible companion to *Data-Driven Dynamic State Estimation of
Photovoltaic Systems via Sparse Regression Unscented Kalman Filter*.

The science lives in small modules: ``systems`` (the PV plants and their controllers),
``features`` (models as feature library times Xi), ``simulate``, ``identify``,
``observability``, ``estimate``, ``metrics``, ``microgrid``, ``studies``,
``paper`` (the claims), ``plots``; ``build`` runs the notebooks and the book.
"""
import hashlib as _hashlib
import os as _os
from pathlib import Path as _Path

__version__ = "0.1.0"


def _numba_cache_dir() -> str:
    """A numba cache folder keyed by the hash of this package's source.

    numba's own cache checks only the file of the function it compiled, so a kernel
    that calls a compiled function of another module (the microgrid calls the closed
    loop of ``systems.control``) would keep running stale code after an edit. Keying
    the folder by every source file of the package makes any edit start a fresh cache.
    """
    root = _Path(__file__).resolve().parent
    digest = _hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = _Path(_os.environ.get("XDG_CACHE_HOME", _Path.home() / ".cache")) / "pvdse" / "numba"
    return str(base / digest.hexdigest()[:16])


# Must be set before numba is first imported; a caller's own NUMBA_CACHE_DIR wins.
_os.environ.setdefault("NUMBA_CACHE_DIR", _numba_cache_dir())
