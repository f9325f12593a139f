"""(e) The physics model, the bound of the comparison: the plant's exact Xi
(``true_model`` of ``pvdse_helpers/systems/``), nothing identified."""
from __future__ import annotations

import time

from ..systems import PVParams, get_system
from ..validation import check
from .base import MethodFit


def fit_physics(system, dt=1e-4, params: PVParams | None = None) -> MethodFit:
    """The exact model of ``system`` with ``params`` (default: the paper's)."""
    S = get_system(system)
    dt = check("dt", dt, low=0, low_open=True, high=1e-2)
    t0 = time.perf_counter()
    model = S.true_model(params or PVParams())
    return MethodFit("physics", model, time.perf_counter() - t0, dt, False,
                     info={"features": len(model.features)})
