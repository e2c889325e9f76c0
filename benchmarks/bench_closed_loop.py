"""Speed of the closed-loop experiments (the paper's control chain).

The 40 s paper-fig10 (and paper-fig9) experiment with the built-in laws inside the
compiled loop, with ideal sensors and with the bench's measurement chain, median of 5
warm runs, as a real-time factor, at both integration steps the open-loop accuracy
check validated: h = Ts (the paper scenarios' step) and h = Ts/2 (the library's
default); and the generic Python path for comparison (median of 3).

Run: python benchmarks/bench_closed_loop.py
"""

from __future__ import annotations

from _timing import median_time

import pneumadrive as pn
from pneumadrive.experiments.scenario import build_controller
from pneumadrive.sensing.sensors import SensorChain


def main() -> None:
    print(f"{'scenario':<12} {'sensors':<8} {'path':<9} {'h':>5} {'wall [ms]':>10} {'x real time':>12}")
    for name in ("paper-fig10", "paper-fig9"):
        scn = pn.load_scenario(name)
        model, _ = pn.identify(scn.bench)
        ctrl = build_controller(scn, model)
        p_p, p_n, _ = pn.rest_pressures(scn.bench)
        initial = pn.InitialState(pressure_p=p_p, pressure_n=p_n)
        for sensors in (SensorChain(), SensorChain.ideal_sensors()):
            for substeps, compiled, runs in ((1, True, 5), (2, True, 5), (1, False, 3)):
                def run(scn=scn, ctrl=ctrl, substeps=substeps, initial=initial,
                        sensors=sensors, compiled=compiled):
                    return pn.simulate(scn.bench, ctrl, trajectory=scn.trajectory,
                                       substeps=substeps, initial=initial, sensors=sensors,
                                       compiled=compiled)
                run()  # compile or load the cache
                wall = median_time(run, runs)
                print(f"{name:<12} {'ideal' if sensors.ideal else 'bench':<8} "
                      f"{'compiled' if compiled else 'generic':<9} {'Ts/' + str(substeps):>5} "
                      f"{1e3 * wall:>10.1f} {scn.trajectory.end / wall:>12.0f}")
    # the whole experiment as the CLI runs it: identification, rest pressures, metrics
    scn = pn.load_scenario("paper-fig10")
    pn.run_scenario(scn)
    wall = median_time(lambda: pn.run_scenario(scn), 5)
    print(f"\nrun_scenario('paper-fig10') end to end (identify + simulate + metrics, bench "
          f"chain, h = Ts): {1e3 * wall:.0f} ms, {scn.trajectory.end / wall:.0f}x real time")


if __name__ == "__main__":
    main()
