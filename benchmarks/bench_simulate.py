"""Speed of the closed-loop simulator: steps per second and seconds for 25 s runs.

Run with ``python benchmarks/bench_simulate.py``; prints its figures, asserts nothing.
"""
import time


from pvdse_helpers.simulate import Event, Excitation, Scenario, simulate  # noqa: E402
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES


def main():
    t0 = time.perf_counter()
    simulate("single_stage", t_end=0.01, progress=False)
    simulate("two_stage", t_end=0.01, progress=False)
    print(f"first calls (numba compile or cache load): {time.perf_counter() - t0:.2f} s")
    scen = Scenario(events=[Event(8.0, "grid_voltage", value=0.8),
                            Event(20.0, "param", name="Rg", value=2.9)])
    for name in SYSTEM_NAMES:
        for label, kw in (("no noise", {}), ("excited + process noise", dict(
                excitation=Excitation(), process_noise=1e-3, seed=0))):
            t0 = time.perf_counter()
            res = simulate(name, t_end=25.0, dt=1e-4, scenario=scen, progress=False, **kw)
            sec = time.perf_counter() - t0
            steps = len(res.t) - 1
            print(f"{name:12s} 25 s ({steps} steps, {label:24s}): {sec:6.2f} s, "
                  f"{steps / sec:,.0f} steps/s")


if __name__ == "__main__":
    main()
