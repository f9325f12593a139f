"""identify() refuses degenerate data before any fitting, naming the variables."""
import numpy as np
import pytest

from pvdse_helpers.identify import identify
from pvdse_helpers.validation import ParameterError

from test_identify import DT, plant_data


@pytest.fixture(scope="module")
def record():
    return plant_data(n=400, seed=2)


def _fit(x, u, s):
    return identify(x, u, DT, s.states, s.inputs, compute_cond=False)


@pytest.mark.parametrize("value", [0.0, 42.0])
def test_constant_or_zero_state_is_named(record, value):
    x, u, _, s = record
    x = x.copy()
    x[:, s.states.index("Ioq")] = value
    with pytest.raises(ParameterError, match=r"state\(s\) \['Ioq'\] never vary"):
        _fit(x, u, s)


def test_linearly_dependent_variables_are_named(record):
    x, u, _, s = record
    x = x.copy()
    j, i = s.states.index("Voq"), s.states.index("Vod")
    x[:, j] = 2.0 * x[:, i] + 5.0          # Voq an affine copy of Vod: a rank-deficient library
    with pytest.raises(ParameterError, match=r"\['Vod', 'Voq'\] are linearly dependent"):
        _fit(x, u, s)


def test_the_record_itself_passes(record):
    x, u, _, s = record
    assert _fit(x, u, s).model.xi.shape[1] == len(s.states)
