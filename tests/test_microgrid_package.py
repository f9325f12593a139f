"""The microgrid package's shape: its re-exports, its names, its imports, its numba cache."""
import ast
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

import microgrid_cases as cases
import pvdse_helpers
from pvdse_helpers import microgrid as mg
from pvdse_helpers import simulate

PACKAGE = Path(mg.__file__).resolve().parent
#: every public name of the single module pvdse_helpers/microgrid.py had, but its
#: Excitation, renamed FeederExcitation (simulate.py has a class of that name), its
#: KINDS, the systems' names (``knobs.catalogue.SYSTEM_NAMES``, the one tuple of them), and
#: its figures, which moved to plots.ch08_microgrid
FORMER_NAMES = (
    "Bus", "CURRENTS", "Events", "FEEDER_FILE", "Feeder", "LocalFilter",
    "LocalIdentification", "LocalModels", "MG_CACHE", "Microgrid", "MicrogridRun", "NO_EVENTS",
    "NU", "NZ", "Network", "SHARED_SETTINGS", "UnitSpec", "error_table", "estimate_units",
    "euler_residual_cov", "identify_units", "load_feeder", "nees_summary", "only",
    "sag_seen", "settling_time",
    "support_vs_noise")


def test_every_former_name_is_re_exported():
    from pvdse_helpers.plots import ch08_microgrid as figs

    assert all(hasattr(figs, n) for n in ("plot_estimates", "plot_feeder", "plot_nees"))
    missing = [n for n in FORMER_NAMES if not hasattr(mg, n)]
    assert not missing, missing
    assert set(FORMER_NAMES) <= set(mg.__all__)
    assert all(hasattr(mg, n) for n in mg.__all__)


def test_no_two_excitation_classes_share_a_name():
    assert mg.FeederExcitation.__name__ != simulate.Excitation.__name__
    assert not hasattr(mg, "Excitation")


def _function_imports(path):
    """(line, function) of every import statement inside a function of ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, (ast.Import, ast.ImportFrom)):
                    found.append((inner.lineno, node.name))
    return found


@pytest.mark.parametrize("path", sorted(PACKAGE.glob("*.py")), ids=lambda p: p.name)
def test_no_imports_inside_functions(path):
    assert _function_imports(path) == []


def test_the_function_import_check_can_fail(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def g():\n    import os\n    return os\n")
    assert _function_imports(f) == [(2, "g")]


def test_compiled_kernels_are_cached():
    """The coupled loop's kernels write numba's on-disk cache (into NUMBA_CACHE_DIR,
    which pvdse_helpers/__init__.py sets unless the caller did)."""
    assert mg.MG_CACHE
    cases.grid().simulate(0.001, progress=False)         # compiles or loads the kernels
    cache_dir = Path(os.environ["NUMBA_CACHE_DIR"])
    assert list(cache_dir.rglob("kernels._rk4_chunk-*.nbi")), cache_dir


def test_cache_folder_changes_with_a_subpackage_file(tmp_path):
    """The cache folder is keyed by every source file, those of subpackages included:
    an edit of microgrid/kernels.py (whose kernels inline systems/control.py's) must
    start a fresh cache. Checked on a copy of the package's __init__.py."""
    root = tmp_path / "pkg"
    (root / "microgrid").mkdir(parents=True)
    (root / "__init__.py").write_text(Path(pvdse_helpers.__file__).read_text())
    kernel = root / "microgrid" / "kernels.py"
    kernel.write_text("X = 1\n")
    spec = importlib.util.spec_from_file_location("pkg_copy", root / "__init__.py")
    copy = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(copy)
    before = copy._numba_cache_dir()
    assert copy._numba_cache_dir() == before              # deterministic
    kernel.write_text("X = 2\n")
    assert copy._numba_cache_dir() != before


def test_reading_the_feeder_imports_no_science_or_plotting():
    """The re-exports are lazy: mg.load_feeder imports neither the identification
    (pysindy), the filters (filterpy) nor matplotlib; mg.identify_units brings the
    identification. The figures live in plots.ch08_microgrid, not here."""
    code = ("import sys\n"
            "from pvdse_helpers import microgrid as mg\n"
            "mg.load_feeder()\n"
            "heavy = ('pysindy', 'filterpy', 'matplotlib')\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n"
            "mg.identify_units\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n")
    env = dict(os.environ, PYTHONPATH=str(PACKAGE.parents[1]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True).stdout.split("\n")
    assert out[0] == "[]", out
    assert "'pysindy'" in out[1], out
    assert not hasattr(mg, "plot_nees")


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="Excitation"):
        mg.Excitation
    assert set(mg.__all__) <= set(dir(mg))
