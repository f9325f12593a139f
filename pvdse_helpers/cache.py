"""The build's cache entries, one per chapter, in ``build/executed/``.

An entry is the executed notebook ``<nb>.ipynb``, its claim records ``<nb>.claims.json``
(every record carrying the execution's provenance, :mod:`pvdse_helpers.provenance`), the
audit of its figures ``<nb>.figures.jsonl`` (:func:`audit_file`) and the manifest
``<nb>.hash``: the cache key and the sha256 of the other files. An entry is
sound (:func:`cache_problem`) only when its files read and the digests match, so a
deleted, damaged or edited file is found and named. ``paths`` is any object with an
``executed`` folder (:class:`pvdse_helpers.build.Paths`).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .chapter_params import chapter_parameters
from .provenance import provenance


class RecordsError(ValueError):
    """A run's claim records cannot be read (the message names the file)."""


MANIFEST_VERSION = 1


def cache_files(name, paths) -> tuple:
    """(executed notebook, its claim records, its manifest) of chapter ``name``."""
    return (paths.executed / f"{name}.ipynb", paths.executed / f"{name}.claims.json",
            paths.executed / f"{name}.hash")


def audit_file(name, paths) -> Path:
    """The figure audit of chapter ``name``'s cached execution: one JSON line per Axes
    of every figure it rendered (:mod:`pvdse_helpers.figure_audit`), kept beside the
    executed notebook so that a chapter taken from the cache keeps its audit."""
    return paths.executed / f"{name}.figures.jsonl"


def sha256(path) -> str:
    """The hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def gather_records(claims_dir: Path) -> list:
    """Every record the run saved (all ``*.json`` of its claims folder).

    Raises
    ------
    RecordsError
        Naming a file that is not a JSON list of records.
    """
    out = []
    for f in sorted(Path(claims_dir).glob("*.json")):
        out += gather_records_file(f)
    return out


def stamp_records(claims_dir, prov: dict) -> list:
    """Add ``provenance`` to every record of every ``*.json`` file of ``claims_dir``
    (a ``run``'s records); returns the files."""
    files = sorted(Path(claims_dir).glob("*.json"))
    for f in files:
        write_records(gather_records_file(f), prov, f)
    return files


def gather_records_file(f: Path) -> list:
    """The records of one claims file (see :func:`gather_records`)."""
    try:
        data = json.loads(Path(f).read_text(encoding="utf-8"))
    except ValueError as err:
        raise RecordsError(f"{f}: the run's claim records are not valid JSON ({err})") from None
    if not isinstance(data, list) or not all(isinstance(r, dict) for r in data):
        raise RecordsError(f"{f}: the run's claim records must be a JSON list of records")
    return data


def write_records(records, prov: dict, dest: Path) -> Path:
    """Write ``records``, each carrying ``provenance``, to ``dest`` (atomically)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.name + ".tmp")
    tmp.write_text(json.dumps([{**r, "provenance": prov} for r in records], indent=1,
                              allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, dest)
    return dest


def chapter_provenance(notebook, parameters, key, seconds=None) -> dict:
    """The provenance of one execution of ``notebook`` (:mod:`pvdse_helpers.provenance`)."""
    defaults = {n: d["default"] for n, d in chapter_parameters(notebook).items()}
    return provenance(Path(notebook).stem, parameters, defaults, key, seconds)


def cache_problem(name: str, paths):
    """What is wrong with chapter ``name``'s cache entry (None when it is sound).

    Sound means: the manifest ``<nb>.hash`` reads, and the executed notebook and its
    claim records ``<nb>.claims.json`` exist, parse and match the manifest's digests,
    and so does the figure audit when the manifest lists one.
    """
    nb_path, rec_path, man_path = cache_files(name, paths)
    try:
        manifest = json.loads(man_path.read_text(encoding="utf-8"))
        if not isinstance(manifest, dict) or manifest.get("version") != MANIFEST_VERSION:
            raise ValueError
    except FileNotFoundError:
        return f"its manifest {man_path} is missing"
    except (ValueError, OSError):
        return f"its manifest {man_path} is damaged or from an older build"
    for path, digest, what in ((nb_path, "notebook_sha256", "executed notebook"),
                               (rec_path, "claims_sha256", "claim records")):
        if not path.exists():
            return f"its {what} {path} is missing"
        try:
            json.loads(path.read_text(encoding="utf-8"))
        except (ValueError, OSError):
            return f"its {what} {path} is damaged (not valid JSON)"
        if sha256(path) != manifest.get(digest):
            return f"its {what} {path} was changed after the build wrote it"
    audit = audit_file(name, paths)
    if "figures_sha256" in manifest:            # entries written with their figure audit
        if not audit.exists():
            return f"its figure audit {audit} is missing"
        if sha256(audit) != manifest["figures_sha256"]:
            return f"its figure audit {audit} was changed after the build wrote it"
    return None


def cached_manifest(name: str, paths) -> dict:
    """The manifest of a sound cache entry ({} when there is none or it is damaged)."""
    if cache_problem(name, paths):
        return {}
    return json.loads(cache_files(name, paths)[2].read_text(encoding="utf-8"))


def chapter_records(paths, name: str) -> list:
    """The promoted claim records of chapter ``name`` (``build/executed/<nb>.claims.json``);
    [] when its cache entry is not sound."""
    if cache_problem(name, paths):
        return []
    path = cache_files(name, paths)[1]
    return [{**r, "_file": path.name} for r in json.loads(path.read_text(encoding="utf-8"))]


def write_manifest(name, paths, key: str, prov: dict) -> Path:
    """Write the manifest of chapter ``name``'s entry (key, digests, provenance) last,
    atomically, once its notebook, records and figure audit (when there is one) are in
    place."""
    nb_path, rec_path, man_path = cache_files(name, paths)
    manifest = {"version": MANIFEST_VERSION, "key": key, "notebook_sha256": sha256(nb_path),
                "claims_sha256": sha256(rec_path), "provenance": prov}
    if audit_file(name, paths).exists():
        manifest["figures_sha256"] = sha256(audit_file(name, paths))
    tmp = man_path.with_name(man_path.name + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, man_path)
    return man_path


__all__ = ["cache_files", "audit_file", "cache_problem", "cached_manifest", "chapter_records",
           "gather_records", "gather_records_file", "stamp_records", "write_records",
           "write_manifest", "chapter_provenance", "sha256", "RecordsError", "MANIFEST_VERSION"]
