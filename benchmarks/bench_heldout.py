"""The held-out check of the contribution rule: how often it flags right and wrong models.

Usage: python benchmarks/bench_heldout.py [--seeds 6 7] [--noises 0 0.1 1]

For every system of chapter 12's suite (:data:`pvdse_helpers.studies.benchmark.BENCHMARK_SYSTEMS`:
the book's 8 plants and pysindy's systems), seed and noise level (std in A or V for the
plants, a fraction of each signal's std for pysindy's systems), it fits
:class:`~pvdse_helpers.identify.ContributionSelection` to the record and sorts each
equation by whether its support is the plant's (right) or not (wrong) and whether the
held-out check flagged it (:class:`~pvdse_helpers.identify.UnsupportedModelWarning`).
It prints, per family and noise: right equations and how many were flagged (false
alarms), wrong equations and how many were flagged (caught), and among the wrong ones
not flagged, the largest share of the held-out variance the selected model lost
against the whole library. Also the largest loss of a right equation, which the margin
(``heldout_margin``, default 0.01) must exceed.
"""
import argparse
import warnings
from collections import defaultdict

import numpy as np
from tqdm import tqdm

from pvdse_helpers.identify import ContributionSelection
from pvdse_helpers.studies import benchmark as B


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, nargs="+", default=[6, 7])
    ap.add_argument("--noises", type=float, nargs="+", default=[0.0, 0.1, 1.0])
    a = ap.parse_args()
    tally = defaultdict(lambda: dict(right=0, right_flagged=0, wrong=0, wrong_flagged=0,
                                     right_loss=0.0, wrong_unflagged_loss=0.0))
    jobs = [(s, n, seed) for s in B.BENCHMARK_SYSTEMS for n in a.noises for seed in a.seeds]
    for name, noise, seed in tqdm(jobs, desc="held-out check"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rec = B.record(name, seed=seed, noise=noise)
            opt = ContributionSelection().fit(rec.theta, rec.xdot)
        row = tally[("pv" if name in B.PV_SYSTEMS else "ode", noise)]
        for j, coef in enumerate(opt.coef_):
            right = np.array_equal(coef != 0, rec.truth[j] != 0)
            e_full, e_sel = opt.heldout_error_[j]
            kind = "right" if right else "wrong"
            row[kind] += 1
            row[kind + "_flagged"] += int(opt.unsupported_[j])
            if right:
                row["right_loss"] = max(row["right_loss"], e_sel - e_full)
            elif not opt.unsupported_[j]:
                row["wrong_unflagged_loss"] = max(row["wrong_unflagged_loss"], e_sel - e_full)
    print(f"seeds {a.seeds}; per equation; loss = held-out error of the selected model minus "
          "the whole library's, as a share of the held-out variance")
    print(f"{'family':6s} {'noise':>5s} {'right':>6s} {'flagged':>8s} {'max loss':>9s} "
          f"{'wrong':>6s} {'flagged':>8s} {'max loss unflagged':>19s}")
    for (fam, noise), r in sorted(tally.items()):
        print(f"{fam:6s} {noise:5.2g} {r['right']:6d} {r['right_flagged']:8d} {r['right_loss']:9.2g} "
              f"{r['wrong']:6d} {r['wrong_flagged']:8d} {r['wrong_unflagged_loss']:19.2g}")


if __name__ == "__main__":
    main()
