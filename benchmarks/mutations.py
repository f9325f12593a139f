"""Deliberate bugs (mutations) run against the tests that must catch them.

Each mutation names a snippet of source that occurs exactly once in the files under
``pvdse_helpers/`` (searched across all of them, so that a mutation keeps working when a
module is moved or split into a package), its replacement, the test files that cover
it and the test written for it. For each mutation the repository is copied to a
temporary folder, the snippet is replaced in the copy (the working tree is never
touched), the test files run there with pytest, and one line is printed::

    caught   <name>  <seconds> s  own: <its test> FAILED; <n> other test(s) failed
    survived <name>  <seconds> s

then a summary line. An unmutated copy is run first (the baseline): a mutation only
counts as caught when the same tests pass without it.

Usage (from the repository root)::

    python benchmarks/mutations.py                  # every mutation, whole test files
    python benchmarks/mutations.py --own-tests      # only each mutation's own tests
    python benchmarks/mutations.py --only no-edge-trim sweep-key-shared
    python benchmarks/mutations.py --list
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "pvdse_helpers"
# the tests of tests/test_build.py that build the whole real book (minutes) are left out
#: every test that builds the real book carries the marker real_book (tests/conftest.py)
NOT_REAL_BOOK = "not real_book"


@dataclass(frozen=True)
class Mutation:
    """One deliberate bug: ``snippet`` (unique under pvdse_helpers/) -> ``replacement``."""

    name: str
    what: str
    snippet: str
    replacement: str
    files: tuple
    own: tuple
    k: str = ""                 # a marker expression (pytest -m) narrowing its test files
    slow_own: tuple = ()        # its own tests among those marked slow (run with --slow)


MUTATIONS = (
    # ---- the four that passed the tests before (issue 15), and the shifted derivative
    Mutation("cache-key-without-helpers",
             "the helper sources left out of the default cache key (Paths.hash_inputs)",
             'hash_inputs: tuple = (PACKAGE_DIR, REPO_ROOT / "data", REPO_ROOT / "environment.txt")',
             'hash_inputs: tuple = (REPO_ROOT / "data", REPO_ROOT / "environment.txt")',
             ("tests/test_build.py",),
             ("test_default_cache_key_covers_helper_sources_data_and_environment",),
             k=NOT_REAL_BOOK),
    Mutation("no-edge-trim", "the Savitzky-Golay edge trim 0 instead of window // 2",
             'trim = savgol_window // 2 if derivative == "savgol" else 0',
             'trim = 0 if derivative == "savgol" else 0',
             ("tests/test_identify.py",), ("test_default_trim_drops_the_filter_edges",)),
    Mutation("derivative-shifted", "the derivative one sample ahead of the states",
             "xs, us, xd, t = xs[sl], us[sl], xd[sl], t[sl]",
             "xs, us, xd, t = xs[sl], us[sl], xd[trim + 1:N - trim + 1], t[sl]",
             ("tests/test_identify.py",), ("test_derivatives_states_and_inputs_stay_aligned",)),
    Mutation("sv-not-normalised", "the Kalman test's singular values not divided by the largest",
             "sv = sv / sv[0] if sv[0] > 0 else sv", "sv = sv",
             ("tests/test_observability.py",),
             ("test_rank_counts_singular_values_relative_to_the_largest",)),
    Mutation("rank-by-matrix-rank", "the Kalman test's rank by numpy's matrix_rank (its own tolerance)",
             "rank = int(np.sum(sv > rtol))", "rank = int(np.linalg.matrix_rank(O))",
             ("tests/test_observability.py",), ("test_rank_follows_the_stated_tolerance",)),
    Mutation("trajectory-sv-not-normalised",
             "the trajectory test's singular values not divided by the largest",
             "        sv = sv / sv[0]\n        ranks.append", "        ranks.append",
             ("tests/test_observability.py",),
             ("test_trajectory_rank_is_unchanged_by_a_common_change_of_units",)),
    # ---- sweeps (issue 15, items 1-3)
    Mutation("sweep-key-shared", "the old task key: grid only, no notebook, folder or token",
             "keys = [task_key(notebook, out, grid, fixed, fast, token, i) for i in range(len(tasks))]",
             'keys = [f"pvdse-{key}-{i}" for i in range(len(tasks))]',
             ("tests/test_sweep.py",), ("test_concurrent_sweeps_on_one_cluster_keep_their_results",)),
    Mutation("sweep-orphans", "a dead worker's run leaves its papermill and kernel running",
             "    _end_descendants()\n    os._exit(3)", "    os._exit(3)",
             ("tests/test_sweep.py",), ("test_a_dead_worker_takes_its_papermill_and_kernel_with_it",),
             slow_own=("test_real_cluster_sweep_survives_a_killed_worker",)),
    Mutation("sweep-failure-replaces", "a failed attempt replaces the run folder",
             "if not res.ok and run_dir.exists():", "if False:",
             ("tests/test_sweep.py",), ("test_stale_run_folders_are_replaced_only_by_a_success",)),
    Mutation("sweep-attempts-left", "the folders of lost attempts are not cleared",
             "        _clear_attempts(out, results)\n", "",
             ("tests/test_sweep.py",), ("test_local_sweep_with_a_failing_run",)),
    Mutation("sweep-no-folder-lock", "two sweeps may write into one folder",
             # the sweep's lock (the build's, in guard.py, is followed by its retry loop)
             "fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)\n    except BlockingIOError:\n        fh.close()",
             "None\n    except BlockingIOError:\n        fh.close()",
             ("tests/test_sweep.py",), ("test_a_second_sweep_into_a_busy_folder_is_refused",)),
    Mutation("sweep-connect-timeout-ignored", "the scheduler connection ignores --connect-timeout",
             "return Client(scheduler, timeout=timeout)", "return Client(scheduler)",
             ("tests/test_sweep.py",), ("test_unreachable_scheduler_is_one_line_within_the_timeout",)),
    Mutation("sweep-connect-traceback", "an unreachable scheduler raises distributed's OSError",
             "except (OSError, TimeoutError, ValueError, TypeError) as err:",
             "except (ValueError, TypeError) as err:",
             ("tests/test_sweep.py",), ("test_unreachable_scheduler_is_one_line_within_the_timeout",)),
    Mutation("sweep-no-own-server", "a local sweep's runs start cold instead of forking from its server",
             "        server_dir = (None if client is not None or len(combos) < 2 else",
             "        server_dir = (None if True else",
             ("tests/test_sweep.py",), ("test_local_sweep_with_a_failing_run",)),
    # ---- where people wait (issue 29)
    Mutation("parameters-kept-by-name", "a chapter's parameters kept by papermill's version alone, not the notebook's bytes",
             "    key = f\"{metadata.version('papermill')}:{hashlib.sha256(data).hexdigest()}\"",
             "    key = f\"{metadata.version('papermill')}\"",
             ("tests/test_notebooks.py",), ("test_parameters_are_read_back_per_notebook_without_papermill",)),
    Mutation("audit-layout-not-restored", "the audit of a written figure leaves its layout engine off",
             "        if engine is not None:\n            fig.set_layout_engine(engine)\n",
             "        pass\n",
             ("tests/test_figure_audit.py",),
             ("test_the_audit_of_a_written_figure_keeps_its_layout_and_finds_what_a_fresh_one_does",)),
    Mutation("lean-ridge-strided", "the lean ridge regression solves a strided X without scikit-learn's C-ordered copy",
             "    X = np.ascontiguousarray(X)             # check_array",
             "    X = X                                   # check_array",
             ("tests/test_identify_lean.py",),
             ("test_the_lean_ridge_equals_scikit_learns_to_the_bit",)),
    Mutation("lean-lstsq-with-intercept", "the lean least squares taken for a fit with an intercept",
             "if sample_weight is not None or self.fit_intercept or self.positive",
             "if sample_weight is not None or self.positive",
             ("tests/test_identify_lean.py",),
             ("test_other_least_squares_fits_are_scikit_learns",)),
    # ---- the knobs' declared bounds (issue 27)
    Mutation("knob-open-bound-closed", "a knob's open lower bound checked as closed (R_var = 0 accepted)",
             "return dict(low=self.low, high=self.high, low_open=self.low_open,",
             "return dict(low=self.low, high=self.high, low_open=False,",
             ("tests/test_knob_bounds.py",), ("test_each_bound_is_what_the_declaration_says",)),
    Mutation("cache-key-without-the-record", "the identification cache's key leaves out the record",
             "        h.update(f\"array:{a.dtype.str}:{a.shape}\\0\".encode() + a.tobytes())",
             "        h.update(f\"array:{a.dtype.str}:{a.shape}\\0\".encode())",
             ("tests/test_identify_cache.py",), ("test_another_argument_or_sample_is_another_entry",)),
    Mutation("at-most-strict", "a claim's \"at most\" judged as \"less than\"",
             "ok = all(v <= p for v, p in nums)", "ok = all(v < p for v, p in nums)",
             ("tests/test_claim_rules_boundaries.py",),
             ("test_a_bound_on_its_limit_is_met_and_one_step_past_it_is_not",)),
    Mutation("audit-presence-only", "a cached figure audit checked for presence, not its digest",
             '        if sha256(audit) != manifest["figures_sha256"]:',
             '        if False:',
             ("tests/test_cache_damage.py",), ("test_every_damage_is_named",)),
    Mutation("pmu-claim-any-stream", "the PMU claim judged by its period alone, on any stream",
             "    if cfg.stream == PAPER_STREAM:\n        return rec.record(\"sim.pmu_period\"",
             "    if True:\n        return rec.record(\"sim.pmu_period\"",
             ("tests/test_paper_rules.py",), ("test_the_pmu_claim_needs_the_papers_stream_and_rate",)),
    Mutation("residual-cov-step-end", "the Euler residual's derivative taken at the step's end",
             "    r = x[1:] - x[:-1] - dt * model.rhs(x[:-1], np.asarray(u, float)[:-1])",
             "    r = x[1:] - x[:-1] - dt * model.rhs(x[1:], np.asarray(u, float)[1:])",
             ("tests/test_properties.py",), ("test_euler_residual_covariance_is_its_defining_formula",)),
)


def copy_repo(dest: Path) -> Path:
    """The working tree without build artefacts, git data and caches, into ``dest``."""
    anywhere = shutil.ignore_patterns(".git", "__pycache__", ".pytest_cache", ".benchmarks",
                                      "*.pyc")

    def ignore(folder, names):
        # the artefacts are the top-level build/ only: pvdse_helpers/build/ is source
        top = {"build"} if Path(folder) == ROOT else set()
        return anywhere(folder, names) | (top & set(names))

    shutil.copytree(ROOT, dest, ignore=ignore)
    return dest


def apply(m: Mutation, repo: Path) -> Path:
    """Replace ``m.snippet`` in the one file of ``repo/pvdse_helpers`` that holds it.

    Raises
    ------
    SystemExit
        When the snippet occurs nowhere or more than once (the mutation needs updating).
    """
    hits = []
    for path in sorted((repo / PACKAGE).rglob("*.py")):
        n = path.read_text(encoding="utf-8").count(m.snippet)
        hits += [path] * n
    if len(hits) != 1:
        raise SystemExit(f"mutation {m.name}: its snippet occurs {len(hits)} times under "
                         f"{PACKAGE}/ (must be once): {m.snippet!r}")
    path = hits[0]
    path.write_text(path.read_text(encoding="utf-8").replace(m.snippet, m.replacement),
                    encoding="utf-8")
    return path


def run_tests(repo: Path, targets, k: str, slow: bool, timeout: float):
    """pytest in ``repo``: (return code, failed test names, seconds)."""
    env = dict(os.environ)
    env.update(PYTHONPATH=str(repo), OPENBLAS_NUM_THREADS="1",
               XDG_CACHE_HOME=str(repo / ".cache"))          # numba's cache, per copy
    cmd = [sys.executable, "-m", "pytest", *targets, "-q", "-rfE", "-p", "no:cacheprovider",
           "-W", "ignore::ResourceWarning"]
    marks = [] if slow else ["not slow"]
    if k:
        marks.append(k)
    if marks:
        cmd += ["-m", " and ".join(marks)]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True,
                              timeout=timeout)
        rc, text = proc.returncode, proc.stdout + proc.stderr
    except subprocess.TimeoutExpired as err:
        rc, text = -1, (err.stdout or b"").decode(errors="replace") if isinstance(
            err.stdout, bytes) else (err.stdout or "")
    failed = sorted(set(re.findall(r"^(?:FAILED|ERROR) \S+?::(\S+)", text, re.M)))
    return rc, failed, time.perf_counter() - t0, text


def own_tests(m: Mutation, slow: bool) -> tuple:
    return m.own + (m.slow_own if slow else ())


def targets_of(m: Mutation, own_only: bool, slow: bool):
    if own_only:
        return [f"{f}::{name}" for f in m.files for name in own_tests(m, slow)], ""
    return list(m.files), m.k


def describe(m: Mutation, failed, slow: bool) -> str:
    """Whether each own test failed, and how many others did."""
    own = own_tests(m, slow)
    mine = ", ".join(f"{n} {'FAILED' if any(f.split('[')[0] == n for f in failed) else 'passed'}"
                     for n in own)
    others = [f for f in failed if f.split("[")[0] not in own]
    return f"own: {mine}" + (f"; {len(others)} other test(s) failed" if others else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    ap.add_argument("--own-tests", action="store_true",
                    help="run only each mutation's own test(s), not the whole files")
    ap.add_argument("--slow", action="store_true", help="include the tests marked slow")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    ap.add_argument("--timeout", type=float, default=1200.0, help="per pytest run, s")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    a = ap.parse_args(argv)
    chosen = list(MUTATIONS)
    if a.only:
        names = {m.name for m in MUTATIONS}
        unknown = sorted(set(a.only) - names)
        if unknown:
            ap.error(f"unknown mutation(s) {unknown}; known: {sorted(names)}")
        chosen = [m for m in MUTATIONS if m.name in a.only]
    if a.list:
        for m in chosen:
            print(f"{m.name:<32} {m.what}  [{', '.join(m.files)}]")
        return 0
    with tempfile.TemporaryDirectory(prefix="pvdse-mutations-") as tmp:
        tmp = Path(tmp)
        for m in chosen:                       # every snippet found once, before any run
            apply(m, copy_repo(tmp / "check"))
            shutil.rmtree(tmp / "check")
        if not a.no_baseline:
            groups = {}
            for m in chosen:
                t, k = targets_of(m, a.own_tests, a.slow)
                groups.setdefault(k, set()).update(t)
            base = copy_repo(tmp / "baseline")
            for k, targets in groups.items():
                rc, failed, sec, text = run_tests(base, sorted(targets), k, a.slow, a.timeout)
                print(f"baseline {' '.join(sorted(targets))}{f' -k {k!r}' if k else ''}: "
                      f"{'passed' if rc == 0 else 'FAILED ' + ', '.join(failed)} ({sec:.0f} s)",
                      flush=True)
                if rc != 0:
                    print(text[-3000:], file=sys.stderr)
                    print("the unmutated tests fail: fix them before judging mutations",
                          file=sys.stderr)
                    return 2
            shutil.rmtree(base)
        caught = survived = broken = 0
        for m in chosen:
            repo = copy_repo(tmp / m.name)
            path = apply(m, repo)
            targets, k = targets_of(m, a.own_tests, a.slow)
            rc, failed, sec, text = run_tests(repo, targets, k, a.slow, a.timeout)
            where = path.relative_to(repo)
            if rc == 0:
                survived += 1
                print(f"survived {m.name:<30} {sec:4.0f} s  ({where}: {m.what})", flush=True)
            elif rc == 1:
                caught += 1
                print(f"caught   {m.name:<30} {sec:4.0f} s  {describe(m, failed, a.slow)}",
                      flush=True)
            else:
                broken += 1
                print(f"broken   {m.name:<30} {sec:4.0f} s  pytest exit {rc} (the mutation "
                      f"stops the test run itself): {text.strip().splitlines()[-1:]}", flush=True)
            shutil.rmtree(repo, ignore_errors=True)
    print(f"{len(chosen)} mutations: {caught} caught, {survived} survived, "
          f"{broken} broke the test run")
    return 0 if survived == 0 and broken == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
