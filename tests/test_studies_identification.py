"""The identification studies: their tables, at small sizes."""
import numpy as np
import pytest

from pvdse_helpers.studies import identification_choices as si
from pvdse_helpers.identify import ESTIMATION_EXCITATION
from pvdse_helpers.validation import ParameterError


def test_variant_record_noise_and_truth():
    x, run, truth, st = si.variant_record("single_50hz", seed=3, ident_noise_std=0.5, window=0.05)
    assert x.shape == run.x.shape == (501, 7)
    assert np.std(x - run.x) == pytest.approx(0.5, rel=0.05)
    assert truth.coefficient("I1q", "I1d") == pytest.approx(2 * np.pi * 50)


def test_selection_study_table_on_the_stiff_plant():
    df = si.selection_study(variants=["single_stiff_ac"], rules=("contribution", "stls_gamma15"),
                            progress=False)
    assert list(df.rule) == ["contribution", "stls_gamma15"]
    r = df.set_index("rule")
    assert r.loc["contribution", "exact"] and r.loc["contribution", "max_rel_error"] < 0.05
    assert not r.loc["stls_gamma15", "exact"] and r.loc["stls_gamma15", "missing"] > 0


def test_derivative_study_savgol_rows():
    df = si.derivative_study(noise_stds=(0.01, 1.0), methods=("savgol",), window=0.2,
                             progress=False)
    assert list(df.ident_noise_std) == [0.01, 1.0]
    assert (df.seconds > 0).all()
    # at noise 0.01 the exact support; a hundred times more noise is worse
    assert df.exact.iloc[0] and df.max_rel_error.iloc[0] < 0.05
    assert df.max_rel_error.iloc[1] > df.max_rel_error.iloc[0]


def test_decomposition_single_pass_against_refit_on_the_estimation_excitation():
    dec = si.decomposition_study(excitations={"estimation": ESTIMATION_EXCITATION},
                                 methods=("single", "stls"), noise_stds=(0.1,),
                                 savgol_windows=(51,), progress=False)
    df = dec.summary
    t2 = df[df.table == "table2"].set_index("method")
    assert t2.loc["stls", "agree"] == t2.loc["stls", "entries"] == 29
    assert t2.loc["single", "agree"] < t2.loc["stls", "agree"]
    assert t2.loc["contribution", "exact"]
    assert (df.vcd_std > 15).all()          # the estimation excitation: Vcd std about 18 V
    # the per-entry table holds every printed entry of each fit, and its counts are the summary's
    e = dec.entries
    per_fit = e.groupby(["method", e.id.str.split(".").str[0]])["agree"].sum()
    for r in df.itertuples():
        assert per_fit.loc[(r.method, r.table)] == r.agree


@pytest.mark.parametrize("call, name", [
    (lambda: si.selection_study(variants=["nope"]), "variants"),
    (lambda: si.selection_study(rules=("aic",)), "rules"),
    (lambda: si.selection_study(ident_noise_std=-1), "ident_noise_std"),
    (lambda: si.derivative_study(methods=("fft",)), "methods"),
    (lambda: si.derivative_study(noise_stds=(20.0,)), "noise_stds"),
    (lambda: si.decomposition_study(savgol_windows=(20,)), "savgol_windows"),
    (lambda: si.variant_record("single_50hz", seed=-1), "seed"),
])
def test_bad_parameters_are_named_before_any_simulation(call, name):
    with pytest.raises(ParameterError, match=name):
        call()
