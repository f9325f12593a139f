"""Command line: ``python -m pvdse_helpers build | run | sweep``.

build
    Execute every chapter (papermill, cached) and build the HTML book.
run NB -p NAME VALUE ...
    Rerun one chapter with new parameters into an output folder and print where.
sweep NB -p NAME V1 V2 ... [-p OTHER ...]
    Run a chapter for every combination of values and gather the recorded claims.

Values given with ``-p`` are read as YAML: ``15`` is an int, ``0.1`` a float,
``true`` a bool, ``"[5, 8]"`` a list, anything else a string.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

from . import build as _build
from .validation import ParameterError, check


def parse_value(text: str):
    """A command-line value read as YAML (numbers, bools, lists), else the text itself."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def read_params_file(path) -> dict:
    """Parameters from a YAML file (a mapping name -> value)."""
    import yaml

    data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file {path} must hold a mapping of name: value")
    return data


def resolve_notebook(name, notebooks_dir=None) -> Path:
    """``01_models``, ``01_models.ipynb`` or a path -> the notebook's path (must exist)."""
    notebooks_dir = Path(notebooks_dir) if notebooks_dir else _build.Paths().notebooks
    p = Path(name)
    candidates = [p, notebooks_dir / p.name, notebooks_dir / f"{p.name}.ipynb"]
    for c in candidates:
        if c.suffix == ".ipynb" and c.is_file():
            return c.resolve()
    found = sorted(q.stem for q in notebooks_dir.glob("*.ipynb"))
    raise ParameterError(f"notebook {name!r} not found in {notebooks_dir}; available: {found}")


def _parser():
    ap = argparse.ArgumentParser(prog="python -m pvdse_helpers", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)

    b = sub.add_parser("build", help="execute the chapters and build the HTML book")
    b.add_argument("--fast", action="store_true", help="quick build: fast=True in every chapter")
    b.add_argument("--force", action="store_true", help="re-execute notebooks despite the cache")
    b.add_argument("--jobs", type=int, default=2, help="parallel notebooks (>= 1, default 2)")
    b.add_argument("--only", nargs="+", metavar="NB", help="execute only these chapters")
    b.add_argument("--timeout", type=float, default=_build.DEFAULT_TIMEOUT,
                   help="per-notebook limit in s (> 0, default 1800)")
    b.add_argument("--strict", action="store_true", help="Sphinx warnings are errors")
    b.add_argument("--no-progress", action="store_true", help="no progress bars")
    b.add_argument("--book-dir", help="book sources (default book/)")
    b.add_argument("--notebooks-dir", help="chapter notebooks (default notebooks/)")
    b.add_argument("--build-dir", help="artefacts (default build/)")

    r = sub.add_parser("run", help="rerun one chapter with new parameters")
    r.add_argument("notebook", help="chapter name (e.g. 02_identification) or path")
    r.add_argument("-p", "--parameter", nargs=2, action="append", default=[],
                   metavar=("NAME", "VALUE"), help="a parameter (repeatable)")
    r.add_argument("-f", "--parameters-file", help="YAML file of parameters")
    r.add_argument("--fast", action="store_true", help="set fast=True")
    r.add_argument("--out", help="output folder (default build/runs/<notebook>-<hash>)")
    r.add_argument("--timeout", type=float, default=_build.DEFAULT_TIMEOUT)
    r.add_argument("--no-progress", action="store_true")

    s = sub.add_parser("sweep", help="run a chapter over every combination of values")
    s.add_argument("notebook")
    s.add_argument("-p", "--parameter", nargs="+", action="append", default=[],
                   metavar="NAME V1", help="a parameter and its values (repeatable)")
    s.add_argument("-f", "--parameters-file", help="YAML file of fixed parameters")
    s.add_argument("--fast", action="store_true")
    s.add_argument("--jobs", type=int, default=2, help="parallel runs (>= 1, default 2)")
    s.add_argument("--scheduler", help="address of a Dask distributed scheduler")
    s.add_argument("--connect-timeout", type=float, default=10.0,
                   help="limit for reaching the scheduler in s (> 0, default 10)")
    s.add_argument("--csv", help="write the gathered table to this CSV file")
    s.add_argument("--page", help="also write the table as a markdown page")
    s.add_argument("--out", help="folder of the runs (default build/sweeps/<notebook>-<hash>)")
    s.add_argument("--timeout", type=float, default=_build.DEFAULT_TIMEOUT)
    s.add_argument("--no-progress", action="store_true")
    return ap


def _cmd_build(a) -> int:
    d = _build.Paths()
    paths = _build.Paths(book=Path(a.book_dir) if a.book_dir else d.book,
                         notebooks=Path(a.notebooks_dir) if a.notebooks_dir else d.notebooks,
                         build=Path(a.build_dir) if a.build_dir else d.build)
    try:
        res = _build.build(paths, fast=a.fast, force=a.force, jobs=a.jobs, only=a.only,
                           timeout=a.timeout, strict=a.strict, progress=not a.no_progress)
    except (_build.BuildError, ParameterError) as err:
        print(f"build failed: {err}", file=sys.stderr)
        return 1
    ran = [r for r in res.runs if not r.cached]
    for r in res.runs:
        state = "cached" if r.cached else ("ok" if r.ok else "FAILED")
        print(f"  {r.name:<24} {state:<7} {r.seconds:7.1f} s")
    print(f"{len(ran)} notebook(s) executed, {len(res.runs) - len(ran)} cached, "
          f"{len(res.failed)} failed; {len(res.warnings)} warning(s); {res.seconds:.0f} s")
    print(f"book: {res.index_html}")
    return 1 if res.failed else 0


def _cmd_run(a) -> int:
    try:
        nb = resolve_notebook(a.notebook)
        params = read_params_file(a.parameters_file) if a.parameters_file else {}
        params.update({name: parse_value(v) for name, v in a.parameter})
        if a.fast:
            params["fast"] = True
        timeout = check("timeout", a.timeout, low=0, low_open=True)
    except ParameterError as err:
        print(f"run: {err}", file=sys.stderr)
        return 2
    key = hashlib.sha256(json.dumps(params, sort_keys=True, default=str).encode()).hexdigest()[:10]
    out = Path(a.out) if a.out else _build.Paths().build / "runs" / f"{nb.stem}-{key}"
    out.mkdir(parents=True, exist_ok=True)
    _build.ensure_kernel()
    print(f"running {nb.name} with {params or 'default parameters'} ...", file=sys.stderr)
    res = _build.run_notebook(nb, out / nb.name, params, cwd=nb.parent,
                              claims_dir=out / "claims", timeout=timeout,
                              progress=not a.no_progress)
    if not res.ok:
        print(f"FAILED: {res.error}\nexecuted notebook: {res.output}", file=sys.stderr)
        return 1
    print(f"executed notebook: {res.output}")
    print(f"claim records: {out / 'claims'}")
    return 0


def _cmd_sweep(a) -> int:
    from . import sweep

    try:
        nb = resolve_notebook(a.notebook)
        grid = {}
        for item in a.parameter:
            if len(item) < 2:
                raise ParameterError(f"-p {item[0]} needs at least one value")
            grid[item[0]] = [parse_value(v) for v in item[1:]]
        fixed = read_params_file(a.parameters_file) if a.parameters_file else {}
        res = sweep.sweep(nb, grid, fixed=fixed, fast=a.fast, jobs=a.jobs,
                          scheduler=a.scheduler, out=a.out, timeout=a.timeout,
                          progress=not a.no_progress, connect_timeout=a.connect_timeout)
    except (ParameterError, ValueError) as err:
        print(f"sweep: {err}", file=sys.stderr)
        return 2
    except sweep.SweepError as err:
        print(f"sweep: {err}", file=sys.stderr)
        return 1
    table = res.table
    if a.csv:
        table.to_csv(a.csv, index=False)
        print(f"table: {a.csv}")
    if a.page:
        Path(a.page).write_text(sweep.render_page(res), encoding="utf-8")
        print(f"page: {a.page}")
    print(f"{len(res.runs)} run(s), {len(res.failed)} failed; runs in {res.out}")
    if not a.csv and len(table):
        print(table.to_string(index=False, max_colwidth=40))
    for r in res.failed:
        print(f"FAILED {r.parameters}: {r.error}", file=sys.stderr)
    return 1 if res.failed else 0


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    a = _parser().parse_args(argv)
    return {"build": _cmd_build, "run": _cmd_run, "sweep": _cmd_sweep}[a.command](a)


if __name__ == "__main__":
    sys.exit(main())
