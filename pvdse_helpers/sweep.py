"""Sweeps at scale: one chapter executed for every combination of parameter values.

Each combination is its own papermill execution in its own folder
(``<out>/run-<k>/<notebook>.ipynb`` and ``<out>/run-<k>/claims/``), run in parallel on
the local cores (``concurrent.futures`` processes) or on a Dask distributed cluster
when a scheduler address is given. The claim records of every run are gathered into
one table with the parameter values as columns; a failed run is reported (notebook,
parameters, cell, error) and never stops or loses the others.

Examples
--------
>>> res = sweep("05_sparsity_sweep", {"seed": [0, 1, 2]}, fast=True)   # doctest: +SKIP
>>> res.table.to_csv("sweep.csv", index=False)                          # doctest: +SKIP
"""
from __future__ import annotations

import hashlib
import itertools
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from . import build as _build
from .validation import ParameterError, check

RECORD_COLUMNS = ("run", "notebook", "id", "value", "status", "note", "paper_value")


def expand(grid: dict) -> list:
    """Every combination of ``grid``'s values, as a list of dicts (the last name varies
    fastest).

    Parameters
    ----------
    grid : dict
        ``{name: [v1, v2, ...]}``; each list has at least one value.

    Raises
    ------
    ParameterError
        For an empty list, a non-list value, a bad name, or a name that clashes with a
        column of the gathered table.
    """
    if not isinstance(grid, dict):
        raise ParameterError(f"the sweep grid must be a mapping name -> values, got {grid!r}")
    for name, values in grid.items():
        if not isinstance(name, str) or not name.isidentifier():
            raise ParameterError(f"sweep parameter name {name!r} must be a Python identifier")
        if name in RECORD_COLUMNS:
            raise ParameterError(f"sweep parameter {name!r} clashes with a table column "
                                 f"{list(RECORD_COLUMNS)}")
        if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__") or not list(values):
            raise ParameterError(f"sweep parameter {name!r} needs a non-empty list of values, "
                                 f"got {values!r}")
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(list(grid[n]) for n in names))]


def notebook_parameters(notebook) -> dict:
    """The parameters declared in the notebook's ``parameters`` cell (papermill's view)."""
    import papermill

    return {name: info.get("default") for name, info in
            papermill.inspect_notebook(str(notebook)).items()}


def check_names(notebook, names):
    """Raise :class:`ParameterError` naming any parameter the notebook does not declare."""
    declared = notebook_parameters(notebook)
    unknown = [n for n in names if n not in declared]
    if unknown:
        raise ParameterError(f"{Path(notebook).name} has no parameter(s) {unknown}; "
                             f"its parameters: {sorted(declared)}")


def _run_one(task):
    """One sweep run (module level so that worker processes can import it)."""
    notebook, out_dir, params, cwd, timeout = task
    out_dir = Path(out_dir)
    res = _build.run_notebook(notebook, out_dir / Path(notebook).name, params, cwd=cwd,
                              claims_dir=out_dir / "claims", timeout=timeout,
                              log=out_dir / "papermill.log")
    res.name = out_dir.name
    return res


@dataclass
class SweepResult:
    """The runs of a sweep and their gathered records.

    Attributes
    ----------
    notebook : Path
    grid : dict
    runs : list of RunResult
        In combination order; ``name`` is the run folder, ``parameters`` its values.
    table : pandas.DataFrame
        One row per recorded claim per run (a failed run gives one row with status
        ``run-failed`` and the error in ``note``), parameter values as columns.
    out : Path
        The folder holding every run.
    """

    notebook: Path
    grid: dict
    runs: list
    table: object
    out: Path

    @property
    def failed(self) -> list:
        return [r for r in self.runs if not r.ok]


def gather(runs, grid_names, notebook_name) -> "object":
    """The table of every run's claim records, parameter values as leading columns."""
    import pandas as pd

    from .paper import load_records

    rows = []
    for r in runs:
        base = {n: r.parameters.get(n) for n in grid_names}
        if not r.ok:
            rows.append({**base, "run": r.name, "notebook": notebook_name, "id": None,
                         "value": None, "status": "run-failed", "note": r.error,
                         "paper_value": None})
            continue
        for rec in load_records(r.claims_dir):
            rows.append({**base, "run": r.name, "notebook": notebook_name,
                         **{k: rec.get(k) for k in ("id", "value", "status", "note", "paper_value")}})
    return pd.DataFrame(rows, columns=list(grid_names) + list(RECORD_COLUMNS))


def sweep(notebook, grid: dict, *, fixed=None, fast=False, jobs=2, scheduler=None, out=None,
          timeout=_build.DEFAULT_TIMEOUT, cwd=None, progress=True) -> SweepResult:
    """Run ``notebook`` for every combination of ``grid`` and gather the claim records.

    Parameters
    ----------
    notebook : path
        The chapter notebook.
    grid : dict
        ``{name: [values]}``; see :func:`expand`.
    fixed : dict, optional
        Parameters common to every run.
    fast : bool
        Inject ``fast=True`` into every run.
    jobs : int
        Local worker processes (>= 1); ignored with a scheduler (the cluster decides).
    scheduler : str, optional
        Address of a Dask distributed scheduler (e.g. ``tcp://10.0.0.5:8786``).
    out : path, optional
        Folder of the runs; default ``build/sweeps/<notebook>-<hash>``.
    timeout : float
        Per-run limit, s (> 0).
    cwd : path, optional
        Kernel working directory (default: the notebook's folder).
    progress : bool
        A tqdm bar over runs.

    Returns
    -------
    SweepResult
    """
    from tqdm.auto import tqdm

    notebook = Path(notebook).resolve()
    if not notebook.is_file():
        raise ParameterError(f"notebook {notebook} does not exist")
    combos = expand(grid)
    fixed = dict(fixed or {})
    check_names(notebook, list(grid) + list(fixed))
    jobs = check("jobs", jobs, low=1, integer=True)
    timeout = check("timeout", timeout, low=0, low_open=True)
    key = hashlib.sha256(json.dumps([grid, fixed, bool(fast)], sort_keys=True,
                                    default=str).encode()).hexdigest()[:10]
    out = Path(out) if out else _build.Paths().build / "sweeps" / f"{notebook.stem}-{key}"
    out.mkdir(parents=True, exist_ok=True)
    cwd = str(cwd or notebook.parent)
    tasks = []
    for k, combo in enumerate(combos):
        params = {**fixed, **combo}
        if fast:
            params["fast"] = True
        tasks.append((str(notebook), str(out / f"run-{k:03d}"), params, cwd, timeout))
    _build.ensure_kernel()
    results = [None] * len(tasks)
    bar = tqdm(total=len(tasks), desc=f"sweep {notebook.stem}", unit="run", disable=not progress)

    def done(i, res):
        results[i] = res
        bar.set_postfix_str(f"{sum(r is not None and not r.ok for r in results)} failed")
        bar.update()

    if scheduler:
        from distributed import Client, as_completed as dask_completed

        with Client(scheduler) as client:
            futures = {client.submit(_run_one, t, pure=False, key=f"pvdse-{key}-{i}"): i
                       for i, t in enumerate(tasks)}
            for fut in dask_completed(list(futures)):
                i = futures[fut]
                try:
                    done(i, fut.result())
                except Exception as err:  # a worker lost: report it, keep the others
                    done(i, _lost(tasks[i], err))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=ctx) as pool:
            futures = {pool.submit(_run_one, t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    done(i, fut.result())
                except Exception as err:
                    done(i, _lost(tasks[i], err))
    bar.close()
    table = gather(results, list(grid), notebook.stem)
    return SweepResult(notebook, dict(grid), results, table, out)


def _lost(task, err):
    notebook, out_dir, params, _, _ = task
    return _build.RunResult(Path(out_dir).name, False, None, 0.0, False,
                            f"notebook {Path(notebook).stem}: the run was lost ({err!r})",
                            params, Path(out_dir) / "claims")


def render_page(res: SweepResult) -> str:
    """The gathered table as a markdown page (for the book or a report)."""
    names = list(res.grid)
    lines = [f"# Sweep of {res.notebook.stem}", "",
             "Parameters: " + ", ".join(f"`{n}` in {res.grid[n]}" for n in names) + ".",
             f"{len(res.runs)} runs, {len(res.failed)} failed.", ""]
    cols = names + ["id", "value", "status", "note"]
    lines += ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for _, row in res.table.iterrows():
        cells = [str(row[c]) if row[c] is not None else "" for c in cols]
        lines.append("| " + " | ".join(c.replace("|", "\\|").replace("\n", " ") for c in cells) + " |")
    if res.failed:
        lines += ["", "## Failed runs", ""]
        lines += [f"- `{r.name}` {r.parameters}: {r.error}" for r in res.failed]
    return "\n".join(lines) + "\n"


__all__ = ["sweep", "expand", "gather", "render_page", "check_names", "notebook_parameters",
           "SweepResult"]
