"""Where a recorded number comes from: the chapter, its parameters, the code and the tools.

:func:`provenance` gathers, for one execution, the chapter's name, its parameters and
which of them differ from the chapter's defaults, the values it ran with (after fast
mode, each ``None`` resolved to the estimation default's value), the git commit and whether the tree
was dirty, the cache key (:func:`pvdse_helpers.build.input_hash`), the date and the
versions of the tools that computed it. The build stores it with every claim record and
prints it at the end of every chapter page and in the reproduction report
(:func:`render_markdown`).
"""
from __future__ import annotations

import datetime as _dt
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from .config import chapter as _chapter
from .validation import ParameterError

REPO_ROOT = Path(__file__).resolve().parents[1]
TOOLS = ("numpy", "scipy", "pysindy", "filterpy", "numba", "papermill", "jupyter-book")


def versions() -> dict:
    """``{"python": ..., "numpy": ..., ...}`` for :data:`TOOLS` (None when absent)."""
    out = {"python": platform.python_version()}
    for name in TOOLS:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_state(root=REPO_ROOT) -> dict:
    """``{"sha": commit or None, "dirty": bool or None}`` of the checkout at ``root``."""
    def git(*args):
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                              text=True, timeout=30)

    try:
        head = git("rev-parse", "HEAD")
        if head.returncode != 0:
            return {"sha": None, "dirty": None}
        status = git("status", "--porcelain", "--untracked-files=no")
        return {"sha": head.stdout.strip(),
                "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}
    except (OSError, subprocess.SubprocessError):
        return {"sha": None, "dirty": None}


def changed_parameters(parameters: dict, defaults: dict) -> list:
    """Names in ``parameters`` whose value differs from the chapter's default."""
    return [n for n, v in parameters.items() if n not in defaults or defaults[n] != v]


def provenance(chapter: str, parameters: dict, defaults: dict, input_hash: str,
               seconds=None, root=REPO_ROOT, date=None) -> dict:
    """The provenance of one execution of ``chapter``.

    Parameters
    ----------
    chapter : str
        The chapter notebook's name.
    parameters : dict
        The injected parameters.
    defaults : dict
        The chapter's defaults (:func:`pvdse_helpers.chapter_params.chapter_parameters`).
    input_hash : str
        The execution's cache key.
    seconds : float, optional
        Its run time.

    Returns
    -------
    dict
        ``chapter``, ``parameters`` (the inputs: defaults overlaid by the injected
        values), ``changed`` (names of inputs differing from the defaults),
        ``effective`` (what ran, :func:`effective_parameters`: ``values`` after fast
        mode with each ``None`` resolved, and ``adjusted``, the inputs they differ from
        and why; None for a chapter without a schema), ``git_sha``, ``git_dirty``,
        ``input_hash``, ``date`` (UTC, ISO 8601), ``seconds``, ``versions``.
    """
    git = git_state(root)
    merged = {**defaults, **parameters}
    return {"chapter": chapter, "parameters": merged,
            "changed": changed_parameters(parameters, defaults),
            "effective": effective_parameters(chapter, merged),
            "git_sha": git["sha"], "git_dirty": git["dirty"], "input_hash": input_hash,
            "date": date or _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "seconds": None if seconds is None else round(float(seconds), 1),
            "versions": versions()}


def effective_parameters(chapter, parameters: dict):
    """The values chapter ``chapter`` runs with for the inputs ``parameters``: its
    configuration (:meth:`pvdse_helpers.config.Chapter.effective`, the one validation the
    notebook runs too, so the same inputs give the same values); None for a name without
    a schema or inputs its configuration refuses (such a run stops at its second cell)."""
    try:
        schema = _chapter(str(chapter))
    except KeyError:
        return None
    try:
        return schema.effective({k: v for k, v in parameters.items() if k in schema.names})
    except ParameterError:
        return None


def paper_settings(prov: dict) -> bool:
    """True when the execution ran with every parameter at its default (the paper's)."""
    return bool(prov) and not prov.get("changed")


def _code(v) -> str:
    return "`" + repr(v).replace("`", "'").replace("|", "\\|") + "`"


def _none_meanings(chapter) -> dict:
    """``{knob: what None means}`` of a chapter's knobs (empty for an unknown chapter)."""
    try:
        return {k.name: k.none_means for k in _chapter(str(chapter)).knobs if k.none_means}
    except KeyError:
        return {}


def parameters_text(prov: dict) -> str:
    """The run's parameters for a reader: ``name = value`` separated by semicolons.

    With the effective values (``prov["effective"]``) each is the value that ran, and
    one that differs from its input says why: ``t_end = 0.6 (fast mode; given 1.5)``,
    ``gamma = 15.0 (the estimation default (15); none given)``. A provenance without
    them (an older record) shows the inputs, a ``None`` followed by what it means."""
    eff = prov.get("effective") or {}
    if eff.get("values"):
        parts = []
        for k, v in eff["values"].items():
            text = f"`{k}` = {_code(v)}"
            adj = (eff.get("adjusted") or {}).get(k)
            if adj:
                given = "none given" if adj["given"] is None else f"given {_code(adj['given'])}"
                text += f" ({adj['why']}; {given})"
            parts.append(text)
        return "; ".join(parts)
    meaning = _none_meanings(prov.get("chapter"))
    parts = []
    for k, v in (prov.get("parameters") or {}).items():
        text = f"`{k}` = {_code(v)}"
        if v is None and meaning.get(k):
            text += f", that is {meaning[k]}"
        parts.append(text)
    return "; ".join(parts)


def render_markdown(prov: dict, *, cached=None, seconds=None, table=True) -> str:
    """The provenance as a MyST table (``table=False``: a bulleted list, for pages whose
    tables are the claims alone).

    ``cached`` True/False says whether this build took the execution from its cache or
    ran it; ``seconds`` is the run time to show (default: the one recorded).
    """
    if not prov:
        return "No provenance was recorded for this execution.\n"
    changed = prov.get("changed") or []
    params = prov.get("parameters") or {}
    settings = ("the chapter's defaults, the paper's settings" if not changed else
                "changed from the defaults: " + ", ".join(f"`{n} = {params.get(n)!r}`"
                                                         for n in changed))
    secs = prov.get("seconds") if seconds is None else seconds
    run = "not recorded" if secs is None else f"{secs:.1f} s"
    if cached is True:
        how = f"taken from the build's cache (executed {prov.get('date')}, run time {run})"
    elif cached is False:
        how = f"executed by this build (run time {run})"
    else:
        how = f"executed {prov.get('date')} (run time {run})"
    sha = prov.get("git_sha") or "unknown"
    dirty = {True: " with uncommitted changes", False: "", None: " (tree state unknown)"}[
        prov.get("git_dirty")]
    vers = ", ".join(f"{k} {v}" for k, v in (prov.get("versions") or {}).items() if v)
    rows = [("chapter", f"`notebooks/{prov.get('chapter')}.ipynb`"),
            ("execution", how),
            ("settings", settings),
            ("parameters" if not (prov.get("effective") or {}).get("values")
             else "parameters (as run)", parameters_text(prov)),
            ("code", f"git `{sha[:12]}`{dirty}"),
            ("input hash", f"`{(prov.get('input_hash') or '')[:16]}`"),
            ("date", str(prov.get("date"))),
            ("versions", vers)]
    if not table:
        return "\n".join(f"- {k}: {v}" for k, v in rows) + "\n"
    lines = ["| provenance | |", "| --- | --- |"]
    lines += [f"| {k} | {v.replace(chr(10), ' ')} |" for k, v in rows]
    return "\n".join(lines) + "\n"


def summary_line(prov: dict, *, cached=None) -> str:
    """The provenance in one line, for the report's summary table: the settings, the
    commit, the date and whether this build took the run from its cache."""
    if not prov:
        return "no provenance recorded"
    changed = prov.get("changed") or []
    params = prov.get("parameters") or {}
    settings = ("paper's settings" if not changed else
                ", ".join(f"{n} = {params.get(n)!r}" for n in changed))
    # short enough for a table column: the chapter's own footer has the full commit and time
    sha = (prov.get("git_sha") or "unknown")[:8]
    dirty = {True: " (uncommitted changes)", False: "", None: ""}[prov.get("git_dirty")]
    how = {True: ", cached", False: ", executed", None: ""}[cached]
    return f"{settings}; git {sha}{dirty}; {str(prov.get('date'))[:10]}{how}"


__all__ = ["provenance", "effective_parameters", "parameters_text", "summary_line", "versions", "git_state", "changed_parameters", "paper_settings",
           "render_markdown", "TOOLS"]
