"""A chapter's parameters as the command line sees them: names, defaults, values.

``run``, ``sweep`` and ``-f`` files accept only the names of the chapter's cell tagged
``parameters`` (read by papermill's own :func:`papermill.inspect_notebook`, its answers
kept per notebook: :func:`inspected`); values are read as YAML 1.2 scalars (``1e-4`` a
float, ``010`` the integer 10, ``-1e-4`` a value); a parameter file with YAML tags is
refused; a book chapter's values are then validated by its schema
(:mod:`pvdse_helpers.config`) before any kernel starts.

:func:`chapter_parameters` is the one place that says what a chapter accepts; a typed
schema (units, ranges) can extend the dictionaries it returns.

Examples
--------
>>> parse_value("1e-4"), parse_value("010"), parse_value("[1, 2]")
(0.0001, 10, [1, 2])
"""
from __future__ import annotations

import ast
import hashlib
import re
from importlib import metadata
from pathlib import Path

import yaml

from . import userstore
from .config import CHAPTERS
from .validation import ParameterError

# PyYAML implements YAML 1.1 only (``1e-4`` is a string there, ``010`` octal 8) and no
# YAML 1.2 library is in environment.txt, so the safe loader gets the YAML 1.2 core
# schema's int, float and bool rules (https://yaml.org/spec/1.2.2/#1032-tag-resolution).
_INT = re.compile(r"^[-+]?[0-9]+$|^0o[0-7]+$|^0x[0-9a-fA-F]+$")
_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$"
                    r"|^[-+]?\.(inf|Inf|INF)$|^\.(nan|NaN|NAN)$")
_BOOL = re.compile(r"^(true|True|TRUE|false|False|FALSE)$")
_NULL = re.compile(r"^(~|null|Null|NULL|)$")


def _loader():
    class Yaml12Loader(yaml.SafeLoader):
        """Safe loader with the YAML 1.2 core schema's implicit scalars."""

    Yaml12Loader.yaml_implicit_resolvers = {}
    for tag, regexp, first in (
            ("tag:yaml.org,2002:bool", _BOOL, "tTfF"),
            ("tag:yaml.org,2002:int", _INT, "-+0123456789"),
            ("tag:yaml.org,2002:float", _FLOAT, "-+0123456789."),
            ("tag:yaml.org,2002:null", _NULL, ["~", "n", "N", ""])):
        Yaml12Loader.add_implicit_resolver(tag, regexp, list(first))

    def construct_int(loader, node):
        text = loader.construct_scalar(node)
        if text.startswith(("0o", "0x")):
            return int(text, 0)
        return int(text, 10)                     # "010" is ten, never octal

    def construct_bool(loader, node):
        return loader.construct_scalar(node).lower() == "true"

    Yaml12Loader.add_constructor("tag:yaml.org,2002:int", construct_int)
    Yaml12Loader.add_constructor("tag:yaml.org,2002:bool", construct_bool)
    return Yaml12Loader


def _refuse_tags(text: str, where: str):
    """One-line refusal of any explicit YAML tag (``!!python/...``, ``!!str``, ``!x``)."""
    try:
        for token in yaml.scan(text):
            if isinstance(token, yaml.TagToken):
                line = token.start_mark.line + 1
                raise ParameterError(f"{where}: line {line}: YAML tags such as "
                                     f"{''.join(token.value)!r} are not accepted; write plain values")
    except yaml.YAMLError as err:
        raise ParameterError(f"{where}: not valid YAML ({str(err).splitlines()[0]})") from None


def parse_value(text: str):
    """A command-line value read as a YAML 1.2 value; text that is not YAML stays text.

    ``15`` is an int, ``010`` is 10, ``1e-4`` and ``-1e-4`` are floats, ``true`` a bool,
    ``"[5, 8]"`` a list, ``null`` None. Tags are refused (:class:`ParameterError`).
    """
    _refuse_tags(text, f"value {text!r}")
    try:
        return yaml.load(text, Loader=_loader())
    except yaml.YAMLError:
        return text


def read_params_file(path) -> dict:
    """Parameters from a YAML file (a mapping name -> value), read like :func:`parse_value`.

    Raises
    ------
    ParameterError
        For a missing file, YAML tags, invalid YAML or a document that is not a mapping.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"parameter file {path} does not exist")
    text = path.read_text(encoding="utf-8")
    _refuse_tags(text, str(path))
    try:
        data = yaml.load(text, Loader=_loader())
    except yaml.YAMLError as err:
        raise ParameterError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    data = {} if data is None else data
    if not isinstance(data, dict) or not all(isinstance(k, str) for k in data):
        raise ParameterError(f"parameter file {path} must hold a mapping of name: value")
    return data


def _literal(text):
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return text


def chapter_parameters(notebook) -> dict:
    """The parameters of a chapter's ``parameters`` cell, in cell order.

    Returns
    -------
    dict
        ``{name: {"default": value, "default_text": str, "type": str, "help": str}}``:
        the default as a Python literal (the source text when it is not one), papermill's
        inferred type name and the line's comment (which states the allowed range).
    """
    out = {}
    for name, info in inspected(notebook).items():
        text = str(info.get("default", ""))
        out[name] = {"default": _literal(text), "default_text": text,
                     "type": info.get("inferred_type_name", ""), "help": info.get("help", "")}
    return out


#: the most notebooks' answers :func:`inspected` keeps (the newest)
MAX_INSPECTED = 200


def inspected_store() -> Path:
    """Where :func:`inspected` keeps papermill's answers (the user's cache folder)."""
    return userstore.folder() / "parameters.json"


def inspected(notebook) -> dict:
    """``papermill.inspect_notebook(notebook)``, kept per notebook bytes and papermill
    version in :func:`inspected_store`.

    Importing papermill costs about 1.1 s, the largest fixed cost of a rerun from the
    preload server, whose command needs papermill for nothing else; its answer is a
    function of the notebook's bytes and papermill's version, so a command reads it back
    once any command has asked about the same file."""
    data = Path(notebook).read_bytes()
    key = f"{metadata.version('papermill')}:{hashlib.sha256(data).hexdigest()}"
    stored = userstore.read(inspected_store())
    if isinstance(stored.get(key), dict):
        return stored[key]
    # papermill takes 1.1 s to import (python -X importtime), which a stored answer spares
    import papermill

    answer = {name: dict(info) for name, info in papermill.inspect_notebook(str(notebook)).items()}
    stored.pop(key, None)
    userstore.write(inspected_store(), dict([*list(stored.items())[-(MAX_INSPECTED - 1):],
                                             (key, answer)]))
    return answer


def check_names(notebook, names, *, where="-p"):
    """Refuse any name the chapter's ``parameters`` cell does not declare.

    Raises
    ------
    ParameterError
        Naming the unknown names and listing the valid ones.
    """
    declared = chapter_parameters(notebook)
    unknown = [n for n in names if n not in declared]
    if unknown:
        raise ParameterError(f"{Path(notebook).stem} has no parameter(s) "
                             f"{', '.join(repr(n) for n in unknown)} (from {where}); "
                             f"valid names: {', '.join(declared)}")
    return declared


def check_parameters(notebook, params: dict, *, where="-p") -> dict:
    """Every check the command line makes before execution: the names, then, for a book
    chapter, its schema's own validation of the values (ranges, the rules between
    parameters, the memory its records need: :mod:`pvdse_helpers.config`), the one the
    chapter runs again in its configuration cell.

    Returns the chapter's declared parameters (:func:`chapter_parameters`).
    """
    declared = check_names(notebook, list(params), where=where)
    schema = CHAPTERS.get(Path(notebook).stem)
    if schema is not None:
        schema.configure(params)
    return declared


__all__ = ["parse_value", "read_params_file", "chapter_parameters", "check_names",
           "check_parameters"]
