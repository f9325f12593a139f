"""A user's record: the CSV reader's checks, one bad file at a time (each a small file the
test writes), and a round trip simulate -> write -> read -> identify."""
import numpy as np
import pytest

from pvdse_helpers.record import Record, RecordError, read_record, write_record

S1 = ("I1d", "I1q", "Iod", "Ioq", "Vod", "Voq", "Vdc")
U1 = ("Vcd", "Vcq", "Vgd", "Vgq", "w0", "Ipv")


def _signals(n=400, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-4
    sig = {s: 100 + j + rng.standard_normal(n) for j, s in enumerate(S1 + U1)}   # independent
    sig["w0"] = np.full(n, 377.0)
    return t, sig


def _units(names):
    from pvdse_helpers.record import SIGNAL_UNITS

    return {s: SIGNAL_UNITS[s] for s in names}


@pytest.fixture
def good(tmp_path):
    t, sig = _signals()
    path = tmp_path / "good.csv"
    write_record(path, t, sig, _units(sig))
    return path, t, sig


def test_two_constant_inputs_read_as_a_list_in_words(tmp_path):
    t, sig = _signals()
    sig["Vgq"] = np.zeros(len(t))
    path = tmp_path / "two.csv"
    write_record(path, t, sig, _units(sig))
    rec = read_record(path, S1, U1, measured=("Vod", "Voq", "Vdc"), check_data=False)
    assert "the inputs Vgq and w0 never vary: they enter the model only as constants" in rec.notes


def _edit(path, fn):
    lines = path.read_text().splitlines()
    lines = fn(lines)
    path.write_text("\n".join(lines) + "\n")


def test_a_good_file_reads_into_a_typed_record(good):
    path, t, sig = good
    rec = read_record(path, S1, U1, measured=("Vod", "Voq", "Vdc"))
    assert isinstance(rec, Record) and len(rec) == len(t)
    assert rec.states == S1 and rec.inputs == U1 and rec.dt == pytest.approx(1e-4)
    np.testing.assert_allclose(rec.x[:, S1.index("Vdc")], sig["Vdc"], rtol=1e-15)
    np.testing.assert_allclose(rec.y, rec.x[:, 4:7])
    assert rec.units["w0"] == "rad/s" and len(rec.sha256) == 64
    assert "the input w0 never varies: it enters the model only as a constant" in rec.notes   # allowed
    fit, held = rec.split(0.75)
    assert len(fit) == 300 and len(held) == 100 and held.t[0] == rec.t[300]


def test_column_mapping_names_the_users_columns(tmp_path):
    t, sig = _signals()
    renamed = {("v_pcc_d" if s == "Vod" else s): v for s, v in sig.items()}
    units = {**_units(sig), "v_pcc_d": "V"}
    path = tmp_path / "mapped.csv"
    write_record(path, t, renamed, units)
    rec = read_record(path, S1, U1, columns={"Vod": "v_pcc_d"})
    np.testing.assert_array_equal(rec.x[:, 4], sig["Vod"])
    with pytest.raises(RecordError, match=r"mapped.csv, column 'Vod': missing, line 1"):
        read_record(path, S1, U1)


def test_missing_and_duplicated_columns(good, tmp_path):
    path, t, sig = good
    with pytest.raises(RecordError, match=r"without.csv, column 'Ipv': missing, line 1"):
        read_record(_without(path, tmp_path, "Ipv"), S1, U1)
    _edit(path, lambda ls: [ls[0].replace("Voq [V]", "Vod [V]")] + ls[1:])
    with pytest.raises(RecordError, match=r"column 'Vod': it appears 2 times \(columns \[6, 7\]\), line 1"):
        read_record(path, S1, U1)


def _without(path, tmp_path, name):
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    j = [h.split(" [")[0] for h in head].index(name)
    out = tmp_path / "without.csv"
    out.write_text("\n".join(",".join(c for i, c in enumerate(l.split(",")) if i != j) for l in lines) + "\n")
    return out


def test_units_missing_converted_or_refused(good):
    path, t, sig = good
    text = path.read_text()
    path.write_text(text.replace("Vdc [V]", "Vdc", 1))
    with pytest.raises(RecordError, match=r"column 8 \('Vdc'\), line 1: the header names no unit"):
        read_record(path, S1, U1)
    # kV where V is expected: converted, and said so
    lines = text.splitlines()
    j = lines[0].split(",").index("Vdc [V]")
    rows = [lines[0].replace("Vdc [V]", "Vdc [kV]")]
    for l in lines[1:]:
        c = l.split(",")
        c[j] = repr(float(c[j]) / 1e3)
        rows.append(",".join(c))
    path.write_text("\n".join(rows) + "\n")
    rec = read_record(path, S1, U1)
    np.testing.assert_allclose(rec.x[:, S1.index("Vdc")], sig["Vdc"], rtol=1e-12)
    assert "Vdc: converted from kV to V (x 1000)" in rec.notes
    path.write_text(text.replace("Vdc [V]", "Vdc [A]", 1))
    with pytest.raises(RecordError, match=r"column 'Vdc \[A\]': signal 'Vdc' is expected in 'V', got 'A'"):
        read_record(path, S1, U1)


def test_time_not_increasing_repeated_or_uneven(good):
    path, t, sig = good
    text = path.read_text()

    def set_time(line_no, value):
        ls = text.splitlines()
        c = ls[line_no - 1].split(",")
        c[0] = repr(float(value))
        ls[line_no - 1] = ",".join(c)
        path.write_text("\n".join(ls) + "\n")

    set_time(12, t[9])                                  # line 12 holds sample 10: repeats 9
    with pytest.raises(RecordError, match=r"column 't \[s\]': time repeats at line 12"):
        read_record(path, S1, U1)
    set_time(12, t[5])
    with pytest.raises(RecordError, match=r"time decreases at line 12"):
        read_record(path, S1, U1)
    set_time(12, t[10] + 3e-5)                          # 30 % of a step late
    with pytest.raises(RecordError, match=r"not evenly spaced, the step at line 1[23] .* pass resample=True"):
        read_record(path, S1, U1)
    rec = read_record(path, S1, U1, resample=True)
    assert np.allclose(np.diff(rec.t), 1e-4) and any("resampled" in n for n in rec.notes)


def test_bad_cells_are_located_and_counted(good):
    path, t, sig = good
    ls = path.read_text().splitlines()
    j = ls[0].split(",").index("Iod [A]")
    for line_no, cell in ((20, ""), (31, "nan"), (40, "x1")):
        c = ls[line_no - 1].split(",")
        c[j] = cell
        ls[line_no - 1] = ",".join(c)
    path.write_text("\n".join(ls) + "\n")
    with pytest.raises(RecordError, match=r"column 'Iod \[A\]': 3 bad cell\(s\) \(1 empty, 1 NaN or "
                                          r"infinite, 1 non-numeric\), the first at line 20"):
        read_record(path, S1, U1)


def test_too_short_and_degenerate_records(tmp_path):
    t, sig = _signals(n=50)
    path = tmp_path / "short.csv"
    write_record(path, t, sig, _units(sig))
    with pytest.raises(RecordError, match=r"short.csv: 50 samples, at least 100 needed"):
        read_record(path, S1, U1)
    t, sig = _signals()
    sig["Iod"] = np.full(len(t), 4.0)                  # a state that never varies
    path = tmp_path / "flat.csv"
    write_record(path, t, sig, _units(sig))
    with pytest.raises(RecordError, match=r"flat.csv: parameter 'x': state\(s\) \['Iod'\] never vary"):
        read_record(path, S1, U1)
    t, sig = _signals()
    sig["Vcq"] = 2 * sig["Vcd"] + 1                     # linearly dependent inputs
    path = tmp_path / "dependent.csv"
    write_record(path, t, sig, _units(sig))
    with pytest.raises(RecordError, match=r"linearly dependent"):
        read_record(path, S1, U1)


def test_bad_arguments_are_named(good):
    path, _, _ = good
    with pytest.raises(RecordError, match="no such file"):
        read_record(path.with_name("nope.csv"), S1, U1)
    with pytest.raises(Exception, match="'measured': 'Vcd' is not a state"):
        read_record(path, S1, U1, measured=("Vcd",))
    with pytest.raises(Exception, match="unit of signal 'foo' is unknown"):
        read_record(path, S1 + ("foo",), U1)


@pytest.mark.filterwarnings("ignore:input 'w0' never varies")
def test_round_trip_simulate_write_read_identify(tmp_path):
    """A plant no chapter shows (the two-stage plant on a 50 Hz grid), its excited record
    with sensor noise of std 0.1, written and read back, identified with the package's
    default rule (the contribution rule, the estimation set-up's smoothing): the plant's
    support, every kept entry within 5 %."""
    from pvdse_helpers import identify as idf
    from pvdse_helpers import simulate as sim
    from pvdse_helpers.identify.compare import compare_summary
    from pvdse_helpers.systems import get_system
    from pvdse_helpers.systems.variants import VARIANTS

    v = VARIANTS["two_50hz"]
    S = get_system(v.system)
    s = idf.ESTIMATION_DEFAULTS[v.system]
    run = sim.identification_run(v.system, params=v.params, window=s.ident_window, settle=s.settle,
                                 seed=3, excitation=s.excitation_for(3), progress=False,
                                 operating_point=v.operating_point, controller=v.controller)
    path = tmp_path / "plant.csv"
    x_meas = s.add_noise(run.x, 3)
    write_record(path, run.t, {**{n: x_meas[:, j] for j, n in enumerate(S.states)},
                               **{n: run.u[:, j] for j, n in enumerate(S.inputs)}}, S.units)
    rec = read_record(path, S.states, S.inputs, measured=S.measured)
    np.testing.assert_allclose(rec.x, x_meas, rtol=1e-15)
    np.testing.assert_allclose(rec.u, run.u, rtol=1e-15)
    fit = idf.identify(rec.x, rec.u, rec.dt, rec.states, rec.inputs, library=s.library,
                       savgol_window=s.savgol_window)
    summary = compare_summary(fit.model, v.true_model(), rtol=0.05)
    assert summary["missing"] == 0 and summary["spurious"] == 0 and summary["off"] == 0, summary


# ------------------------------------------------------------ chapter 11's study
def test_columns_knob_parses_and_refuses():
    from pvdse_helpers.studies.own_record import parse_columns
    from pvdse_helpers.validation import ParameterError

    assert parse_columns(["Vod=v_pcc_d", " Voq = v_q "]) == {"Vod": "v_pcc_d", "Voq": "v_q"}
    assert parse_columns([]) == {}
    for bad in (["Vod"], ["Vod=a=b"], ["=x"], ["Vod=a", "Vod=b"]):
        with pytest.raises(ParameterError, match="'columns'"):
            parse_columns(bad)


def test_free_text_and_name_list_knobs():
    from pvdse_helpers.knobs.knob import Knob
    from pvdse_helpers.validation import ParameterError

    k = Knob("record", "str", "a.csv", meaning="a file")
    assert k.check("b.csv") == "b.csv" and k.range_text() == "text"
    with pytest.raises(ParameterError, match="'record' must be text"):
        k.check(3)
    names = Knob("states", "strs", ["x"], meaning="names")
    assert names.check(["a", "b"]) == ["a", "b"] and names.check("a") == ["a"]
    assert names.range_text() == "a list of names"
    with pytest.raises(ParameterError, match="list of names"):
        names.check([1, 2])
    with pytest.raises(ParameterError, match="at least 1"):
        names.check([])
    assert Knob("columns", "strs", [], min_len=0).check([]) == []


def test_bootstrap_brackets_a_known_linear_system():
    """x' = -a x + b u on a noisy record: the bootstrap interval of each coefficient holds
    the true value, and its std shrinks with a longer record."""
    from scipy.integrate import solve_ivp

    from pvdse_helpers import identify as idf
    from pvdse_helpers.studies.own_record import bootstrap

    def fit_of(n, seed):
        rng = np.random.default_rng(seed)
        dt, a, b = 1e-3, 5.0, 2.0
        t = np.arange(n) * dt
        uf = lambda tt: np.sin(2 * np.pi * 3 * tt) + 0.5 * np.sin(2 * np.pi * 7 * tt + 1)
        sol = solve_ivp(lambda tt, z: -a * z + b * uf(tt), (0, t[-1]), [0.0], t_eval=t,
                        rtol=1e-10, atol=1e-12)
        u, x = uf(t), sol.y[0]
        xm = x + rng.normal(0, 1e-3, n)
        return idf.identify(xm[:, None], u[:, None], dt, ["x"], ["u"], library="linear",
                            selection="gamma", gamma=50, method="stls", savgol_window=21)

    short, long_ = bootstrap(fit_of(2000, 0), 60, seed=1), bootstrap(fit_of(8000, 0), 60, seed=1)
    for table in (short, long_):
        row = table.set_index("feature")
        assert row.loc["x", "q2.5"] < -5.0 < row.loc["x", "q97.5"], row
        assert row.loc["u", "q2.5"] < 2.0 < row.loc["u", "q97.5"], row
        assert (table["std"] > 0).all()
    assert long_.set_index("feature").loc["x", "std"] < short.set_index("feature").loc["x", "std"]
