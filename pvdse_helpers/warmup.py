"""Compile every numba kernel the chapters use, once, into numba's on-disk cache.

Each chapter runs in its own kernel process, and numba compiles a ``cache=True``
function on its first use in a process unless its cache already holds it. From a clean
checkout the cache is empty, so without this step every chapter that filters or
simulates would compile the same kernels again, several at the same time. The build
(:func:`pvdse_helpers.build.execute`) runs the groups below first, in parallel
processes sharing ``NUMBA_CACHE_DIR`` with the chapters' kernels, which then only load
them.

``python -m pvdse_helpers.warmup GROUP`` compiles (or loads) one group and prints its
seconds; groups run side by side, each after those it needs (:data:`NEEDS`), and each
chapter starts once the groups it uses are in the cache (:data:`CHAPTER_GROUPS`).
"""
from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from .knobs.catalogue import SYSTEM_NAMES
from .systems import PVParams, get_system


def _plants():
    """The closed loops of both PV systems (:mod:`pvdse_helpers.systems.control`)."""
    # each group imports only what it compiles (python -X importtime: simulate 1.3 s,
    # estimate 1.6 s, microgrid.dynamics 1.1 s, methods.prediction 0.4 s)
    from .simulate import simulate

    for name in SYSTEM_NAMES:
        simulate(get_system(name), t_end=2e-3, progress=False)


def _ukf():
    """The single-filter and the batched engine (:mod:`pvdse_helpers.estimate`)."""
    # estimate takes 1.6 s (python -X importtime): only the group that compiles it imports it
    from .estimate import warm_up

    warm_up()


def _microgrid():
    """The microgrid's coupled loop and the methods' free run."""
    # microgrid.dynamics 1.1 s, methods.prediction 0.4 s (python -X importtime): this group only
    from . import microgrid as mg
    from .methods.prediction import free_run

    mg.Microgrid().simulate(1e-3, progress=False)
    m = get_system("single_stage").true_model(PVParams())
    free_run(m, np.ones(7), np.ones((3, 6)), 1e-4)


#: name -> what it compiles. With two processes the build compiles the first alone and
#: the others in order in the second: measured cold on a quiet 2-core machine, the UKF
#: took 9.5 s (one specialisation of its loop, shared by the single and the batched
#: engine), the plants 13.8 s, the microgrid 9.7 s after the plants (20.7 s before them:
#: it calls their compiled controllers, so it must follow them)
GROUPS = {"ukf": _ukf, "plants": _plants, "microgrid": _microgrid}

#: group -> the groups it must follow (their kernels are in what it compiles)
NEEDS = {"microgrid": ("plants",)}

#: chapter -> the groups whose kernels it uses: the build starts a chapter as soon as
#: these are compiled (a chapter not listed waits for all). Measured: each chapter, run
#: on a numba cache holding only its groups, wrote nothing new into the cache (it
#: compiled nothing); a chapter that needs more only compiles it itself, slower.
CHAPTER_GROUPS = {
    "01_models": ("plants",),
    "02_identification": ("plants",),
    "03_observability": ("plants",),
    "04_ukf": ("plants", "ukf"),
    "05_sparsity_sweep": ("plants", "ukf"),
    "06_noise_sweep": ("plants", "ukf"),
    "07_parameter_change": ("plants", "ukf"),
}


def compile_group(name) -> float:
    """Compile (or load from the cache) one group; returns its seconds."""
    if name not in GROUPS:
        raise ValueError(f"parameter 'group' must be one of {list(GROUPS)}, got {name!r}")
    t0 = time.perf_counter()
    with warnings.catch_warnings():          # a few steps' health verdicts say nothing
        warnings.simplefilter("ignore")
        GROUPS[name]()
    return time.perf_counter() - t0


def main(argv=None):
    names = list(argv if argv is not None else sys.argv[1:]) or list(GROUPS)
    for name in names:
        print(f"{name}: {compile_group(name):.1f} s", flush=True)


if __name__ == "__main__":
    main()
