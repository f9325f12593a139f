"""The package layout by concern: every subpackage re-exports its public names, the old
module names are gone, and no two classes share a name."""
import importlib
import inspect
import pkgutil

import pytest

import pvdse_helpers

SUBPACKAGES = ("identify", "paper", "studies", "plots")

#: what ``identify.py`` offered before the split, minus the Table 1/2 helpers that moved
#: to ``claimdata.tables``: ``from pvdse_helpers.identify import X`` keeps working for these
IDENTIFY_NAMES = ("LIBRARIES", "LibrarySpec", "Library", "Algorithm1", "IdentifiedModel",
                  "build_library", "identify", "threshold_relative", "constant_columns",
                  "compare_models", "compare_summary", "gamma_sweep", "condition_number",
                  "conditioning_table", "IdentificationSettings", "ESTIMATION_DEFAULTS",
                  "ESTIMATION_EXCITATION", "estimation_settings", "settings_table",
                  "identify_system", "FeatureModel")


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_every_public_name_resolves(name):
    mod = importlib.import_module(f"pvdse_helpers.{name}")
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert missing == []


def test_identify_keeps_its_names():
    import pvdse_helpers.identify as idf

    assert [n for n in IDENTIFY_NAMES if n not in idf.__all__ or not hasattr(idf, n)] == []
    assert idf.identify.__module__ == "pvdse_helpers.identify.fit"
    assert idf.Algorithm1.__module__ == "pvdse_helpers.identify.algorithm1"


@pytest.mark.parametrize("old", ["claims", "casestudies"])
def test_old_modules_are_gone(old):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(f"pvdse_helpers.{old}")


def test_no_two_classes_share_a_name():
    seen = {}
    for info in pkgutil.walk_packages(pvdse_helpers.__path__, "pvdse_helpers."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for cname, cls in inspect.getmembers(mod, inspect.isclass):
            if cls.__module__ == info.name:
                seen.setdefault(cname, set()).add(info.name)
    assert {c: m for c, m in seen.items() if len(m) > 1} == {}


def test_recording_a_claim_imports_no_identification():
    """A chapter that only records (and the tiny chapters of the build's tests, started
    cold) imports the recorder, not the paper's tables and rules: those bring pysindy and
    scikit-learn. ``paper.tables`` brings them when it is first used."""
    import os
    import subprocess
    import sys

    code = ("import sys\n"
            "from pvdse_helpers.paper import Recorder, load_ledger, criterion_text\n"
            "heavy = ('pysindy', 'sklearn', 'pvdse_helpers.claimdata.tables', 'pvdse_helpers.paper.sparsity')\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n"
            "from pvdse_helpers import paper\n"
            "paper.paper_label\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n")
    env = dict(os.environ, PYTHONPATH=str(pvdse_helpers.__path__[0].rsplit("/", 1)[0]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout.split("\n")
    assert out[0] == "[]", out
    assert "'pysindy'" in out[1] and "'pvdse_helpers.claimdata.tables'" in out[1], out
    paper = importlib.import_module("pvdse_helpers.paper")
    with pytest.raises(AttributeError, match="no_such_rule"):
        paper.no_such_rule
    assert set(paper.__all__) <= set(dir(paper))


def test_the_preload_server_imports_every_claim_module():
    """pvdse_helpers.paper loads its tables and rules on first use: the preload server must
    import each of them, or every chapter of the build would import it cold after the fork."""
    from pvdse_helpers import preload

    modules = [info.name for pkg in ("paper", "claimdata")
               for info in pkgutil.iter_modules(importlib.import_module(f"pvdse_helpers.{pkg}").__path__,
                                                f"pvdse_helpers.{pkg}.")]
    assert "pvdse_helpers.paper.report" in modules
    assert [m for m in modules if m not in preload.MODULES] == []
