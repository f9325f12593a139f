"""What a chapter's execution depends on: its cache key (:func:`input_hash`) and whether
its cache entry is sound and current (:func:`cache_state`, :func:`is_cached`)."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..cache import cache_files, cache_problem
from ..codehash import file_digest, save_digests
from .contents import Page, Paths


def _hash_tree(h, path: Path):
    if path.is_dir():
        for p in sorted(path.rglob("*")):
            if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc",):
                h.update(str(p.relative_to(path)).encode())
                h.update(file_digest(p))
    elif path.is_file():
        h.update(path.name.encode())
        h.update(file_digest(path))


def input_hash(notebook, parameters: dict, hash_inputs=Paths.hash_inputs) -> str:
    """The cache key of one execution: sha256 over the notebook's code, its parameters
    (sorted JSON, ``fast`` included) and every file of ``hash_inputs``, each file by
    :func:`pvdse_helpers.codehash.file_digest` (Python by its syntax tree without
    docstrings, notebooks by their code cells without comments, others by their bytes)."""
    h = hashlib.sha256()
    h.update(file_digest(notebook))
    h.update(json.dumps(parameters, sort_keys=True, default=str).encode())
    for p in hash_inputs:
        _hash_tree(h, Path(p))
    save_digests()
    return h.hexdigest()


def cache_state(page: Page, paths: Paths, parameters) -> tuple:
    """``(hit, problem)``: ``hit`` when the cache entry is sound and its key matches the
    current inputs; ``problem`` names the damaged or missing file (None when the entry
    is sound or was never written)."""
    files = cache_files(page.name, paths)
    if not any(f.exists() for f in files):
        return False, None
    problem = cache_problem(page.name, paths)
    if problem:
        return False, problem
    manifest = json.loads(files[2].read_text(encoding="utf-8"))
    return manifest.get("key") == input_hash(page.source, parameters, paths.hash_inputs), None


def is_cached(page: Page, paths: Paths, parameters) -> bool:
    """True when the cache entry of ``page`` is sound and matches the current inputs."""
    return cache_state(page, paths, parameters)[0]
