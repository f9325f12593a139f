"""Every random stream of the studies, derived in one place from a seed and a purpose.

A chapter has one seed (its knob ``seed``, and Monte-Carlo indices over ``n_seeds``).
What it draws for different purposes (an excitation, sensor noise, process noise, the
noise of an identification record, a filter's initial error, a record held out, ...)
must be independent of each other, and the same purpose with the same seed must give
the same draw wherever it is asked for, so that two chapters that mean the same record
get the same record. Offsets added to the seed (``seed + 100``, ``seed + 1000 + s``)
give neither: ``seed + 100`` at seed 0 is the sensor noise, and at seed 100 it is
another run's excitation.

Here each stream is numpy's :class:`~numpy.random.SeedSequence` of the seed, with the
purpose's code and the indices (a unit, a Monte-Carlo draw) as its spawn key, the way
numpy spawns independent child streams: streams of different purposes or indices are
independent by construction, whatever the seed. The functions that draw (``simulate``,
``measure``, ``Excitation``) take what this module gives them: a
:class:`~numpy.random.Generator` (:func:`rng`) or, where an int seed is stored (an
:class:`~pvdse_helpers.simulate.Excitation` is a frozen dataclass), :func:`derive`.

>>> a = rng(0, "sensor_noise").standard_normal()
>>> b = rng(0, "sensor_noise").standard_normal()
>>> c = rng(0, "process_noise").standard_normal()
>>> a == b, a == c
(True, False)
"""
from __future__ import annotations

from numbers import Integral

import numpy as np

from .validation import ParameterError

#: the purposes, each with its code in the spawn key. Codes are never reused or
#: renumbered (that would change every draw of the book): a new purpose takes a new code.
PURPOSES = {
    "ident_excitation": 1,     # an identification record's excitation (dither, steps)
    "truth_excitation": 2,     # a truth record's excitation (the filters' records)
    "sensor_noise": 3,         # the measurement noise v of the filter's y = x + v
    "process_noise": 4,        # the process noise w of a record
    "ident_noise": 5,          # the sensor noise on an identification record's states
    "initial_error": 6,        # a filter's initial estimate, drawn about the truth
    "source_excitation": 7,    # the microgrid's grid source
    "consistency_record": 8,   # a record of a filter-consistency (NEES/NIS) run
    "held_out_record": 9,      # a record held out of an identification
    "check_record": 10,        # a record that checks a re-identified model
    "event_record": 11,        # a record of a method comparison's event
    "robust_record": 12,       # a record of the robust-update study
    "gap_record": 13,          # a record with a long measurement gap
    "outliers": 14,            # where a record's dropouts and outliers are, and their sizes
    "bootstrap": 15,           # the resampled blocks of a bootstrap
    "ident_process_noise": 16, # the process noise of an identification record
    "bench_trajectory": 17,    # another trajectory of a benchmark record (its start, its excitation)
}


def _key(seed, purpose, index) -> tuple:
    if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
        raise ParameterError(f"parameter 'seed' must be an int >= 0, got {seed!r}")
    if purpose not in PURPOSES:
        raise ParameterError(f"parameter 'purpose' must be one of {sorted(PURPOSES)}, got {purpose!r}")
    for i in index:
        if isinstance(i, bool) or not isinstance(i, Integral) or i < 0:
            raise ParameterError(f"every index of a {purpose} stream must be an int >= 0, got {i!r}")
    return (PURPOSES[purpose],) + tuple(int(i) for i in index)


def sequence(seed: int, purpose: str, *index: int) -> np.random.SeedSequence:
    """The :class:`~numpy.random.SeedSequence` of ``purpose`` (a key of :data:`PURPOSES`)
    for ``seed`` and the indices ``index`` (a unit, a draw; ints >= 0)."""
    return np.random.SeedSequence(int(seed), spawn_key=_key(seed, purpose, index))


def rng(seed: int, purpose: str, *index: int) -> np.random.Generator:
    """A generator of the stream :func:`sequence` names."""
    return np.random.default_rng(sequence(seed, purpose, *index))


def derive(seed: int, purpose: str, *index: int) -> int:
    """An int seed (< 2**63) of the stream :func:`sequence` names, for what stores its
    seed as an int (an :class:`~pvdse_helpers.simulate.Excitation`) or derives further
    streams from it (a record's own excitation and noise)."""
    return int(sequence(seed, purpose, *index).generate_state(1, np.uint64)[0] >> np.uint64(1))
