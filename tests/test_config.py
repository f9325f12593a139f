"""The configuration layer: knobs, chapter schemas and their one validation."""
import ast

import pytest

from pvdse_helpers.config import CHAPTERS, Knob, chapter, configure, with_default
from pvdse_helpers.knobs import catalogue as C
from pvdse_helpers.validation import ParameterError


def test_knob_checks_and_normalises():
    k = Knob("dt", "float", 1e-4, unit="s", low=1e-6, high=1e-3)
    assert k.check(2e-4) == 2e-4
    assert type(Knob("r", "float", 1.0, low=0, high=2).check(1)) is float   # an int given becomes a float
    with pytest.raises(ParameterError, match=r"'dt' must be in \[1e-06, 0.001\]"):
        k.check(1e-2)
    with pytest.raises(ParameterError, match="'dt' must be a number"):
        k.check("1e-4")
    n = Knob("n", "int", 3, low=1, high=10)
    assert n.check(4.0) == 4 and isinstance(n.check(4.0), int)
    with pytest.raises(ParameterError, match="whole number"):
        n.check(2.5)


def test_knob_default_must_be_valid():
    with pytest.raises(ParameterError, match="'x'"):
        Knob("x", "float", 5.0, low=0, high=1)


def test_with_default_changes_the_named_fields_only():
    k = Knob("dt", "float", 1e-4, unit="s", low=1e-6, high=1e-3, paper=2e-4, meaning="step")
    k2 = with_default(k, 5e-4, paper=None)
    assert (k2.default, k2.paper, k2.unit, k2.low, k2.high, k2.meaning) == (5e-4, None, "s", 1e-6, 1e-3, "step")
    assert (k.default, k.paper) == (1e-4, 2e-4)
    assert with_default(k, 5e-4, name="dt_filter").name == "dt_filter"
    with pytest.raises(ParameterError, match="'dt'"):
        with_default(k, 1.0)
    with pytest.raises(TypeError, match="'meanings'"):
        with_default(k, 5e-4, meanings="a step")


def test_optional_knob_accepts_none_only_when_declared():
    assert C.GAMMA.check(None) is None
    with pytest.raises(ParameterError, match="'gamma'"):
        C.GAMMA.check(0.5)
    with pytest.raises(ParameterError):
        C.DT.check(None)


def test_list_knobs_name_the_element():
    with pytest.raises(ParameterError, match=r"'sigmas\[1\]' must be in \[0, 10\]"):
        configure("06_noise_sweep", sigmas=[0.1, 20.0])
    with pytest.raises(ParameterError, match=r"'systems\[0\]' must be one of"):
        configure("07_parameter_change", systems=["three_stage"])
    assert configure("07_parameter_change", systems="single_stage").systems == ["single_stage"]


def test_every_schema_configures_with_its_defaults_and_in_fast_mode():
    for name, schema in CHAPTERS.items():
        cfg = schema.configure()
        assert cfg.values() == {k: schema.knob(k).check(v) for k, v in schema.defaults.items()}
        assert cfg.changed() == {}
        fast = schema.configure(fast=True)
        assert fast.fast is True and "fast" in fast.changed()


def test_fast_mode_shortens_inside_the_one_validation():
    cfg = configure("04_ukf", fast=True, t_end=3.0)
    assert (cfg.t_end, cfg.n_seeds, cfg.consistency_horizon) == (0.6, 2, 0.3)
    assert cfg.pv_step_time == pytest.approx(0.3) and cfg.burn_in == 0.05
    # a value outside its range is refused even when fast mode would shorten it
    with pytest.raises(ParameterError, match="'t_estimate'"):
        configure("06_noise_sweep", fast=True, t_estimate=float("inf"))


def test_configuration_is_frozen_and_typed():
    cfg = configure("06_noise_sweep")
    with pytest.raises(Exception, match="cannot assign"):
        cfg.n_seeds = 3
    anns = type(cfg).__annotations__
    assert anns["n_seeds"] is int and anns["sigmas"] is list


def test_unknown_and_cross_parameter_errors_name_the_parameters():
    with pytest.raises(ParameterError, match=r"no parameter\(s\) \['n_seed'\].*n_seeds"):
        configure("06_noise_sweep", n_seed=3)
    with pytest.raises(ParameterError, match="'t_step'.*smaller than 't_end'"):
        configure("01_models", t_step=2.0, t_end=1.0)
    with pytest.raises(ParameterError, match="'variant' = 'paper' runs on engine 'numba' only"):
        configure("04_ukf", variant="paper", engine="filterpy")
    with pytest.raises(ParameterError, match="'savgol_order'"):
        configure("02_identification", savgol_window=5, savgol_order=5)
    with pytest.raises(ParameterError, match="'t_fail' must be in"):
        configure("08_microgrid", t_fail=20.0)


def test_infeasible_memory_is_refused_with_its_estimate():
    with pytest.raises(ParameterError, match=r"'t_end' = 100 s and 'dt' = 1e-06 s of 04_ukf need about .* GiB"):
        configure("04_ukf", dt=1e-6, t_end=100.0)
    configure("04_ukf", dt=1e-5, t_end=5.0)          # 5e5 steps fit
    need = C.memory_need("04_ukf", 20.0, 1e-6)
    with pytest.raises(ParameterError, match="more than 50% of the 1.0 GiB available"):
        C.check_record_memory({"dt": 1e-6, "t_end": 20.0}, "04_ukf", available=2 ** 30)
    assert need > 2 ** 30 / 2


def test_one_quantity_one_name():
    """The identification noise, the window and the measurement noise have one name
    across all chapters, with one range."""
    seen = {}
    for schema in CHAPTERS.values():
        for k in schema.knobs:
            seen.setdefault(k.name, set()).add((k.kind, k.unit, k.low, k.high, k.low_open, k.high_open,
                                                k.choices if k.name != "gamma" else None))
    for old in ("noise_std", "train_noise", "ident_noise", "R_meas", "window"):
        assert old not in seen, f"{old} is still a parameter name"
    for name in ("ident_noise_std", "ident_window", "R_var", "dt", "seed", "savgol_window"):
        assert len(seen[name]) == 1, f"{name} is declared with different units or ranges: {seen[name]}"


def test_parameters_cell_round_trips_through_the_schema():
    for schema in CHAPTERS.values():
        src = schema.parameters_cell()
        tree = ast.parse(src)
        values = {t.id: ast.literal_eval(n.value) for n in tree.body for t in n.targets}
        assert values == schema.defaults
        for line, knob in zip(src.splitlines(), schema.knobs):
            assert line.startswith(f"{knob.name} = ") and "#" in line
            if knob.name != "fast":
                assert knob.range_text() in line
            if knob.paper is not None:
                assert "the paper:" in line


def test_help_text_lists_units_ranges_defaults():
    text = chapter("04_ukf").help_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("R_var "))
    assert "V^2" in line and "(0, 100]" in line and "0.01" in line
    with pytest.raises(KeyError, match="no chapter"):
        chapter("09_nothing")


def test_run_help_lists_the_schema(capsys):
    from pvdse_helpers.__main__ import main

    assert main(["run", "04_ukf", "--help"]) == 0
    out = capsys.readouterr().out
    for knob in chapter("04_ukf").knobs:
        line = next(ln for ln in out.splitlines() if ln.strip().startswith(knob.name + " "))
        assert knob.range_text() in line and (knob.unit or "-") in line


def test_command_line_refuses_a_value_before_any_kernel_starts(capsys, tmp_path):
    from pvdse_helpers.__main__ import main

    out = tmp_path / "o"
    assert main(["run", "06_noise_sweep", "-p", "n_seeds", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "'n_seeds' must be in [1, 1000], got 0" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
    assert main(["run", "04_ukf", "-p", "variant", "paper", "-p", "engine", "filterpy",
                 "--out", str(out)]) == 2
    assert "runs on engine 'numba' only" in capsys.readouterr().err


def test_the_parameters_table_says_what_none_means():
    from pvdse_helpers.config import configure

    frame = configure("08_microgrid", {}).frame()
    assert frame.loc["gamma", "value"] == "None: the estimation default (15)"
    assert frame.loc["gamma", "default"] == frame.loc["gamma", "value"]
    assert frame.loc["R_var", "value"] == "0.01"          # other values as before
    frame = configure("08_microgrid", {"gamma": 8.0}).frame()
    assert frame.loc["gamma", "value"] == "8.0" and frame.loc["gamma", "changed"] == "yes"


def test_effective_values_are_what_runs_fast_mode_and_none_resolved():
    """``effective()`` holds the values after fast mode and with each None replaced by
    the estimation default's value, and names the inputs they differ from and why."""
    from pvdse_helpers.config import chapter, configure
    from pvdse_helpers.identify import ESTIMATION_DEFAULTS

    schema = chapter("04_ukf")
    full, quick = configure("04_ukf", {}), configure("04_ukf", {"fast": True})
    eff = quick.effective()
    shortened = {n for n in schema.names if getattr(quick, n) != getattr(full, n)} - {"fast"}
    assert shortened and {n for n, a in eff["adjusted"].items() if a["why"] == "fast mode"} == shortened
    for n in shortened:
        assert eff["values"][n] == getattr(quick, n)
        assert eff["adjusted"][n]["given"] == getattr(full, n)
    default = ESTIMATION_DEFAULTS["single_stage"]
    assert full.gamma is None and eff["values"]["gamma"] == default.gamma
    assert eff["values"]["ident_window"] == default.ident_window
    assert eff["adjusted"]["gamma"] == {"given": None, "why": schema.knob("gamma").none_means}
    # a value given explicitly is what runs, nothing adjusted; the full run adjusts only Nones
    assert "gamma" not in configure("04_ukf", {"gamma": 8.0}).effective()["adjusted"]
    assert {a["given"] for a in full.effective()["adjusted"].values()} == {None}
    # the same from the schema, and as plain JSON
    import json

    assert schema.effective({"fast": True}) == eff
    json.dumps(eff, allow_nan=False)


def test_the_page_shows_parameter_values_in_words_and_the_changed_ones_in_bold():
    import re

    from pvdse_helpers.config import configure

    def cells(cfg):
        import html as h

        html = cfg.table().to_html()
        return [h.unescape(re.sub(r"<[^>]+>", "", c))
                for c in re.findall(r"<td[^>]*>(.*?)</td>", html, flags=re.S)], html

    got, html = cells(configure("05_sparsity_sweep", {}))
    row = got[got.index("gammas"):got.index("gammas") + 6]
    assert row[2] == row[5] == "5, 8, 10, 15, 20, 25, 30"            # no [5.0, 8.0, ...] reprs
    assert row[1].strip()                                             # what the knob sets
    assert "'stls'" not in got and 'the estimation default ("stls")' in got
    assert "font-weight: bold" not in html and "(the chapter's defaults)" in html
    got, html = cells(configure("05_sparsity_sweep", {"method": "single", "n_seeds": 3}))
    assert "single" in got and "(2 changed from the chapter's defaults, in bold)" in html
    assert "<code>single</code>" in html and "<code>gammas</code>" in html   # names a reader types
    style = html[:html.index("</style>")]
    assert len(re.findall(r"#T_\w+_row\d+_col2", style)) == 2          # the two values, bold
    assert "changed" not in [c.strip() for c in re.findall(r">([^<>]*)</th>", html)]


def test_glued_parameters_say_what_none_stands_for(monkeypatch):
    """The prose reads a parameter's value through its glue; a None reads as what it
    stands for, not as "None"."""
    import myst_nb

    glued = {}
    monkeypatch.setattr(myst_nb, "glue", lambda name, v, display=True: glued.__setitem__(name, v))
    from pvdse_helpers.config import configure

    configure("05_sparsity_sweep", {}).glue()
    assert glued["p_method"] == 'the estimation default ("stls")'
    assert glued["p_gammas"] == "5, 8, 10, 15, 20, 25, 30" and glued["p_n_seeds"] == 5
    configure("05_sparsity_sweep", {"method": "single"}).glue()
    assert glued["p_method"] == "single"


def test_glue_values_glues_each_fact_under_its_name_without_showing_it(monkeypatch):
    import myst_nb

    calls = []
    monkeypatch.setattr(myst_nb, "glue", lambda name, v, display=True: calls.append((name, v, display)))
    from pvdse_helpers.config import glue_values

    glue_values({"n_plants": 8, "verdict": "every record"})
    assert calls == [("n_plants", 8, False), ("verdict", "every record", False)]


def test_the_library_knob_names_every_library_and_nothing_else():
    from pvdse_helpers.identify import LIBRARIES

    assert C.LIBRARY_NAMES == tuple(LIBRARIES)


def test_the_benchmark_knobs_name_every_system_and_rule_and_nothing_else():
    from pvdse_helpers.studies import benchmark as B

    assert C.BENCHMARK_SYSTEMS == B.PV_SYSTEMS + tuple(B.ODE_SYSTEMS)
    assert C.BENCHMARK_METHODS == tuple(m for m in B.BENCHMARK_METHOD_WORDS if m not in B.SCRIPT_ONLY)
    assert set(B.SCRIPT_ONLY) <= set(B.BENCHMARK_METHOD_WORDS)


def test_configuring_a_chapter_imports_no_identification_or_filter_library():
    """The configuration layer reads the knobs, the systems' names and the methods'
    names; pysindy, scikit-learn, pydmd and filterpy load only in the chapters that use them."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from pvdse_helpers.config import configure\n"
            "configure('04_ukf', {'fast': True})\n"
            "print(sorted(m for m in ('pysindy', 'sklearn', 'pydmd', 'filterpy') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


@pytest.mark.parametrize("methods", [["sr3"], ["contribution", "sr3"], ["algorithm1"]])
def test_the_benchmark_chapter_needs_the_books_two_rules(methods):
    with pytest.raises(ParameterError, match="'bench_methods' must include"):
        configure("12_identification_benchmark", {"bench_methods": methods})
    assert configure("12_identification_benchmark",
                     {"bench_methods": ["contribution", "algorithm1"]}).bench_methods == ["contribution", "algorithm1"]
