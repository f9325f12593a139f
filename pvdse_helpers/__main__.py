"""Command line: ``python -m pvdse_helpers build | run | sweep``.

build
    Execute every chapter (papermill, cached) and build the HTML book.
run NB -p NAME VALUE ...
    Rerun one chapter with new parameters into an output folder and print where.
    ``run NB --help`` lists the chapter's parameters: type, unit, range, default.
sweep NB -p NAME V1 V2 ... [-p OTHER ...]
    Run a chapter for every combination of values and gather the recorded claims.

Only the names of the chapter's ``parameters`` cell are accepted (by ``-p`` and in
``-f`` files). Values are read as YAML 1.2: ``15`` and ``010`` are ints (ten, not
octal), ``1e-4`` and ``-1e-4`` floats, ``true`` a bool, ``"[5, 8]"`` a list, anything
else a string; YAML tags are refused.
"""
from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import sys
import time
from pathlib import Path

from . import build as _build
from . import guard, preload
from .chapter_params import chapter_parameters, check_parameters, parse_value, read_params_file
from .config import CHAPTERS
from .validation import ParameterError, check

PARAM_FLAGS = ("-p", "--parameter")


def split_parameters(argv, command) -> tuple:
    """Take the ``-p`` groups out of ``argv`` before argparse sees them.

    argparse reads a value such as ``-1e-4`` or ``-.inf`` as an unknown option (its
    negative-number rule covers ``-1`` and ``-.5`` only), so the groups are cut here:
    for ``run`` the two words after ``-p``, for ``sweep`` every word up to the next
    option of the sweep command.

    Returns
    -------
    (list, list of list)
        The remaining arguments and the groups (``[name, value, ...]``).
    """
    options = _parser().sweep_options
    rest, groups, i = [], [], 0
    argv = list(argv)
    while i < len(argv):
        word = argv[i]
        if word in PARAM_FLAGS and command in ("run", "sweep"):
            if command == "run":
                group = argv[i + 1:i + 3]
                if len(group) < 2:
                    raise ParameterError("-p needs a NAME and a VALUE, e.g. -p dt 1e-4")
                i += 3
            else:
                j = i + 1
                while j < len(argv) and argv[j] not in options:
                    j += 1
                group = argv[i + 1:j]
                if len(group) < 2:
                    raise ParameterError(f"-p {' '.join(group)} needs a name and at least one "
                                         "value, e.g. -p gamma 8 15")
                i = j
            groups.append(group)
        else:
            rest.append(word)
            i += 1
    return rest, groups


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
    b.add_argument("--wait", action="store_true",
                   help="wait for another build of this checkout instead of exiting")
    b.add_argument("--pdf", action="store_true",
                   help="also build build/pdf/pvdse.pdf (needs TeX, see the README)")

    r = sub.add_parser("run", help="rerun one chapter with new parameters")
    r.add_argument("notebook", help="chapter name (e.g. 02_identification) or path")
    r.add_argument("-p", "--parameter", nargs=2, action="append", default=[],
                   metavar=("NAME", "VALUE"), help="a parameter (repeatable)")
    r.add_argument("-f", "--parameters-file", help="YAML file of parameters")
    r.add_argument("--fast", action="store_true", help="set fast=True")
    r.add_argument("--out", help="output folder (default build/runs/<notebook>-<hash>); "
                                 "never inside the build's own folders")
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
    ap.sweep_options = {o for a in s._actions for o in a.option_strings}

    sub.add_parser("serve", help="keep the chapters' libraries imported for run and sweep "
                                 "(until Ctrl-C)")
    return ap


def attached_server(paths=None):
    """The preload server ``serve`` left running for this checkout, or None (saying why
    on stderr when one was recorded but cannot be used)."""
    pre, why = preload.attach(_build.server_record_dir(paths))
    if why:
        print(f"note: {why}; starting cold", file=sys.stderr)
    return pre


def _cmd_serve(a) -> int:
    paths = _build.Paths()
    if not preload.available():
        print("serve: this platform cannot fork preloaded processes", file=sys.stderr)
        return 1
    pre = _build.start_preloader(paths)
    if pre is None:
        return 1
    try:
        with guard.stop_on_signals():
            pre.wait()
            preload.write_record(_build.server_record_dir(paths), pre)
            print(f"preload server ready: imports took {pre.seconds:.1f} s (pid {pre.proc.pid}); "
                  "run and sweep of this checkout start from it. Ctrl-C ends it.", file=sys.stderr)
            while pre.alive():
                time.sleep(1.0)
    except (guard.Interrupted, KeyboardInterrupt):
        pass
    except preload.PreloadError as err:
        print(f"serve: {err}", file=sys.stderr)
        return 1
    finally:
        pre.close()
        record = _build.server_record_dir(paths) / preload.SERVER_RECORD
        try:
            if json.loads(record.read_text()).get("folder") == str(pre.folder):
                record.unlink()                  # ours: no other serve replaced it
        except (OSError, ValueError):
            pass
    return 0


def _cmd_build(a) -> int:
    d = _build.Paths()
    paths = _build.Paths(book=Path(a.book_dir) if a.book_dir else d.book,
                         notebooks=Path(a.notebooks_dir) if a.notebooks_dir else d.notebooks,
                         build=Path(a.build_dir) if a.build_dir else d.build)
    try:
        res = _build.build(paths, fast=a.fast, force=a.force, jobs=a.jobs, only=a.only,
                           timeout=a.timeout, strict=a.strict, progress=not a.no_progress,
                           wait=a.wait, pdf=a.pdf)
    except guard.Interrupted as stop:
        print(f"build {stop}: its notebooks were ended, nothing unfinished was promoted, "
              "its scratch folders are removed", file=sys.stderr)
        return stop.exit_code
    except (_build.BuildError, ParameterError, guard.LockHeld) as err:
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


def chapter_arguments(nb, groups, params_file, fast, *, sweep=False) -> dict:
    """The parameters of a ``run`` (``{name: value}``) or the grid of a ``sweep``
    (``{name: [values]}``) from the ``-p`` groups and the ``-f`` file, checked against the
    chapter's ``parameters`` cell (:func:`pvdse_helpers.chapter_params.check_parameters`).

    Returns
    -------
    (dict, dict)
        The ``-p`` values (lists for a sweep) and the ``-f`` file's values.
    """
    fixed = read_params_file(params_file) if params_file else {}
    if fixed:
        check_parameters(nb, fixed, where=f"-f {params_file}")
    given = {}
    for name, *values in groups:
        given[name] = [parse_value(v) for v in values] if sweep else parse_value(values[0])
    check_parameters(nb, {**fixed, **{n: (v[0] if sweep else v) for n, v in given.items()}},
                     where="-p")
    if sweep:
        for combo in _combinations(given):
            check_parameters(nb, {**fixed, **combo, **({"fast": True} if fast else {})})
    return given, fixed


def _combinations(grid):
    names = list(grid)
    return [dict(zip(names, c)) for c in itertools.product(*(grid[n] for n in names))]


def refuse_protected_out(out: Path, paths=None):
    """Refuse an output folder inside the build's own folders (``build/executed``, ...)."""
    paths = paths or _build.Paths()
    target = out.resolve()
    for d in paths.protected():
        d = d.resolve()
        if target == d or d in target.parents or target in d.parents:
            raise ParameterError(f"--out {out} would write into or delete from {d}, which only "
                                 "the build writes; choose a folder elsewhere (default "
                                 f"{paths.build / 'runs'})")


def _cmd_run(a) -> int:
    paths = _build.Paths()
    try:
        nb = resolve_notebook(a.notebook)
        params, fixed = chapter_arguments(nb, a.groups, a.parameters_file, a.fast)
        params = {**fixed, **params}
        if a.fast:
            params["fast"] = True
        timeout = check("timeout", a.timeout, low=0, low_open=True)
        key = hashlib.sha256(json.dumps(params, sort_keys=True, default=str).encode()
                             ).hexdigest()[:10]
        out = Path(a.out) if a.out else paths.build / "runs" / f"{nb.stem}-{key}"
        refuse_protected_out(out, paths)
    except ParameterError as err:
        print(f"run: {err}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    paths.logs.mkdir(parents=True, exist_ok=True)
    log = paths.logs / f"run-{nb.stem}-{key}.log"
    _build.ensure_kernel()
    server = attached_server(paths)
    print(f"running {nb.name} with {params or 'default parameters'} (log: {log}"
          f"{', from the preload server' if server else ''}) ...", file=sys.stderr)
    try:
        with guard.stop_on_signals():
            res = _build.run_notebook(nb, out / nb.name, params, cwd=nb.parent,
                                      claims_dir=out / "claims", timeout=timeout, log=log,
                                      progress=not a.no_progress, preloader=server)
    except guard.Interrupted as stop:
        print(f"run {stop}: its kernel was ended", file=sys.stderr)
        return stop.exit_code
    if not res.ok:
        if res.error_name == "ParameterError":
            evalue = _build.error_output(json.loads(res.output.read_text(encoding="utf-8"))
                                         ).get("evalue", res.error)
            print(f"run: {evalue} (full log: {log})", file=sys.stderr)
            return 2
        print(f"FAILED: {res.error}\nexecuted notebook: {res.output}\nfull log: {log}",
              file=sys.stderr)
        return 1
    prov = _build.chapter_provenance(nb, params, _build.input_hash(nb, params), res.seconds)
    _build.stamp_records(out / "claims", prov)
    print(f"executed notebook: {res.output}")
    print(f"claim records: {out / 'claims'}")
    return 0


def _cmd_sweep(a) -> int:
    # the sweep module imports pandas (0.57 s, python -X importtime), which --help and run do not need
    from . import sweep

    try:
        nb = resolve_notebook(a.notebook)
        grid, fixed = chapter_arguments(nb, a.groups, a.parameters_file, a.fast, sweep=True)
        if a.out:
            refuse_protected_out(Path(a.out))
        res = sweep.sweep(nb, grid, fixed=fixed, fast=a.fast, jobs=a.jobs,
                          scheduler=a.scheduler, out=a.out, timeout=a.timeout,
                          progress=not a.no_progress, connect_timeout=a.connect_timeout)
    except (ParameterError, ValueError) as err:
        print(f"sweep: {err}", file=sys.stderr)
        return 2
    except sweep.SweepError as err:
        print(f"sweep: {err}", file=sys.stderr)
        return 1
    for r in res.runs:              # each run's records carry their provenance, as run's do
        if r.ok and r.claims_dir is not None:
            _build.stamp_records(r.claims_dir, _build.chapter_provenance(
                nb, r.parameters, _build.input_hash(nb, r.parameters), r.seconds))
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


def chapter_help(command, argv) -> str | None:
    """``run NB --help`` / ``sweep NB --help``: the command's options and the chapter's
    parameters from its schema (type, unit, allowed range, default, the paper's value)."""
    if command not in ("run", "sweep") or not {"-h", "--help"} & set(argv):
        return None
    words = [w for w in argv[argv.index(command) + 1:] if not w.startswith("-")]
    if not words:
        return None
    nb = resolve_notebook(words[0])
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = sub.choices[command].format_help()
    schema = CHAPTERS.get(nb.stem)
    if schema is None:
        table = "\n".join(f"  {n} = {d['default']!r}  {d['help']}" for n, d in chapter_parameters(nb).items())
    else:
        table = "\n".join("  " + line for line in schema.help_text().splitlines())
    return f"{text}\nparameters of {nb.stem} (-p NAME VALUE):\n{table}\n"


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((w for w in argv if not w.startswith("-")), None)
    try:
        text = chapter_help(command, argv)
    except ParameterError as err:
        print(f"{command}: {err}", file=sys.stderr)
        return 2
    if text is not None:
        print(text)
        return 0
    try:
        rest, groups = split_parameters(argv, command)
    except ParameterError as err:
        print(f"{command}: {err}", file=sys.stderr)
        return 2
    a = _parser().parse_args(rest)
    a.groups = groups
    return {"build": _cmd_build, "run": _cmd_run, "sweep": _cmd_sweep,
            "serve": _cmd_serve}[a.command](a)


if __name__ == "__main__":
    sys.exit(main())
