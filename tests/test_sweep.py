"""Sweeps: expansion of the grid, gathering of the records, a failing run that neither
stops nor loses the others, locally and on a Dask LocalCluster."""
import pytest

from pvdse_helpers import sweep as S
from pvdse_helpers.__main__ import main
from pvdse_helpers.validation import ParameterError

from conftest import write_tiny_notebook


def test_expand_is_the_cartesian_product():
    combos = S.expand({"a": [1, 2], "b": ["x", "y", "z"]})
    assert len(combos) == 6
    assert combos[0] == {"a": 1, "b": "x"} and combos[-1] == {"a": 2, "b": "z"}
    assert S.expand({"a": [[5, 8], [10]]}) == [{"a": [5, 8]}, {"a": [10]}]


@pytest.mark.parametrize("grid,message", [
    ({"a": []}, "'a' needs a non-empty list"),
    ({"a": 3}, "'a' needs a non-empty list"),
    ({"a b": [1]}, "must be a Python identifier"),
    ({"status": [1]}, "clashes with a table column"),
])
def test_expand_rejects_bad_grids(grid, message):
    with pytest.raises(ParameterError, match=message):
        S.expand(grid)


@pytest.fixture
def sweep_notebook(tmp_path):
    """A chapter whose ``fail`` parameter makes it raise, and which records a claim."""
    return write_tiny_notebook(tmp_path / "01_models.ipynb")


def test_unknown_parameter_named_before_running(sweep_notebook, tmp_path):
    with pytest.raises(ParameterError, match=r"no parameter\(s\) \['gamma'\].*'fail'"):
        S.sweep(sweep_notebook, {"gamma": [1, 2]}, out=tmp_path / "o", progress=False)
    with pytest.raises(ParameterError, match="parameter 'jobs'"):
        S.sweep(sweep_notebook, {"fail": [False]}, jobs=0, out=tmp_path / "o", progress=False)


def _check_result(res, n_runs):
    assert len(res.runs) == n_runs
    failed = res.failed
    assert len(failed) == 1 and failed[0].parameters["fail"] is True
    assert "failed in cell 2" in failed[0].error and "asked to fail" in failed[0].error
    table = res.table
    ok = table[table["status"] != "run-failed"]
    assert len(ok) == n_runs - 1
    assert set(ok["id"]) == {"model.b_columns"}
    assert list(table.columns[:1]) == ["fail"]
    bad = table[table["status"] == "run-failed"]
    assert len(bad) == 1 and bool(bad["fail"].iloc[0]) is True
    assert "asked to fail" in bad["note"].iloc[0]


def test_local_sweep_with_a_failing_run(sweep_notebook, tmp_path):
    res = S.sweep(sweep_notebook, {"fail": [False, True, False]}, fast=True, jobs=2,
                  out=tmp_path / "runs", progress=False)
    _check_result(res, 3)
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["run-000", "run-001", "run-002"]
    assert (tmp_path / "runs" / "run-001" / "01_models.ipynb").exists()
    page = S.render_page(res)
    assert "## Failed runs" in page and "model.b_columns" in page
    assert all(r.parameters["fast"] is True for r in res.runs)


def test_dask_sweep_with_a_failing_run(sweep_notebook, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        res = S.sweep(sweep_notebook, {"fail": [True, False]}, fast=True,
                      scheduler=cluster.scheduler_address, out=tmp_path / "d", progress=False)
    _check_result(res, 2)


def test_sweep_command_writes_csv_and_exits_nonzero(sweep_notebook, tmp_path, capsys):
    import pandas as pd

    csv = tmp_path / "t.csv"
    page = tmp_path / "t.md"
    rc = main(["sweep", str(sweep_notebook), "-p", "fail", "false", "true", "--fast",
               "--out", str(tmp_path / "c"), "--csv", str(csv), "--page", str(page),
               "--no-progress"])
    assert rc == 1
    table = pd.read_csv(csv)
    assert set(table["status"]) == {"reproduced", "run-failed"}
    assert page.read_text().startswith("# Sweep of 01_models")
    assert "FAILED {'fail': True" in capsys.readouterr().err


# ------------------------------------------------------------ a real chapter
def _chapter_sweep(tmp_path, **kw):
    """Chapter 06 over n_seeds = [0, 1]: 0 is refused by its validation cell (naming the
    parameter), 1 runs (fast, 0.05 s records) and records the noise claims."""
    from pathlib import Path

    nb = Path(__file__).resolve().parents[1] / "notebooks" / "06_noise_sweep.ipynb"
    return S.sweep(nb, {"n_seeds": [0, 1]}, fixed={"t_estimate": 0.05, "sigmas": [0.001, 1.0]},
                   fast=True, progress=False, out=tmp_path / "runs", **kw)


def _check_chapter_result(res):
    assert [r.parameters["n_seeds"] for r in res.runs] == [0, 1]
    bad, good = res.runs
    assert not bad.ok and "n_seeds" in bad.error and "ParameterError" in bad.error
    assert good.ok
    table = res.table
    ok = table[table.status != "run-failed"]
    assert set(ok.id) == {"noise.sigma_set", "noise.error_grows", "noise.max_error"}
    assert (ok.n_seeds == 1).all()
    # the sigma set is the one given, so it differs from the paper's
    assert ok.set_index("id").loc["noise.sigma_set", "status"] == "differs"
    failed = table[table.status == "run-failed"]
    assert len(failed) == 1 and failed.n_seeds.iloc[0] == 0 and "n_seeds" in failed.note.iloc[0]


@pytest.mark.slow
def test_chapter_sweep_with_a_failing_run_locally(tmp_path):
    _check_chapter_result(_chapter_sweep(tmp_path, jobs=2))


@pytest.mark.slow
def test_chapter_sweep_with_a_failing_run_on_dask(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        _check_chapter_result(_chapter_sweep(tmp_path, scheduler=cluster.scheduler_address))
