"""A co-simulation in libcosim (through libcosimpy), a master of another kind than fmpy:
it steps every FMU over the same interval and exchanges values between steps (Jacobi),
run in a process of its own by test_fmi.py.

    python cosim_master.py closed LOOP.fmu DURATION OUT.npy
    python cosim_master.py split DRIVE.fmu CONTROLLER.fmu DURATION OUT.npy

``closed``: the closed-loop FMU alone; ``split``: the drive FMU and the controller FMU
(following the scenario's own trajectory) connected by name. OUT holds t [s], y [m],
p_N [Pa] and u_P [V] at each step libcosim's observer recorded.
"""

import os
import sys

import numpy as np
from fmpy import read_model_description
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

TS_NS = 1_000_000  # 1 ms


def _refs(path):
    return {v.name: v.valueReference for v in read_model_description(path).modelVariables}


def run(kind, paths, duration, out):
    log_output_level(CosimLogLevel.WARNING)
    n = int(round(float(duration) * 1e9 / TS_NS))
    ex = CosimExecution.from_step_size(step_size=TS_NS)
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    slaves = [ex.add_local_slave(CosimLocalSlave(fmu_path=str(p), instance_name=f"s{i}"))
              for i, p in enumerate(paths)]
    refs = [_refs(p) for p in paths]
    if kind == "split":
        drive, ctrl = slaves
        dv, cv = refs
        for name in ("y_meas", "v_meas", "a_meas", "p_P_meas", "p_N_meas"):
            ex.connect_real_variables(drive, dv[name], ctrl, cv[name])
        for name in ("u_P", "u_N"):
            ex.connect_real_variables(ctrl, cv[name], drive, dv[name])
        ex.boolean_initial_value(ctrl, cv["use_scenario_trajectory"], True)
        watched = [(drive, dv["y"]), (drive, dv["p_N"]), (ctrl, cv["u_P"])]
    else:
        (loop,), (lv,) = slaves, refs
        watched = [(loop, lv["y"]), (loop, lv["p_N"]), (loop, lv["u_P"])]
    for slave, vr in watched:
        obs.start_time_series(slave, value_reference=vr, variable_type=CosimVariableType.REAL)
    assert ex.simulate_until(target_time=n * TS_NS), "libcosim stopped early"
    cols, times = [], None
    for slave, vr in watched:
        t_ns, _, values = obs.time_series_real_samples(slave, vr, from_step=0,
                                                       sample_count=n + 2)
        cols.append(np.array(values))
        times = np.array(t_ns) if times is None else times
    m = min(c.size for c in cols)
    np.save(out, np.column_stack([times[:m] * 1e-9] + [c[:m] for c in cols]))


if __name__ == "__main__":
    cmd, *rest = sys.argv[1:]
    if cmd == "closed":
        run("closed", rest[:1], rest[1], rest[2])
    else:
        run("split", rest[:2], rest[2], rest[3])
    sys.stdout.flush()
    os._exit(0)  # pythonfmu's binary shares this interpreter
