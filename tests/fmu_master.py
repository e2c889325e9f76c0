"""A co-simulation master written against fmpy alone, run in a process of its own by
test_fmi.py (a pythonfmu FMU shares its host's interpreter: the FMUs get a process of
their own, as they would in Simulink or OpenModelica).

    python fmu_master.py loop DRIVE.fmu CONTROLLER.fmu DURATION OUT.npz [--scenario-trajectory]
        [--scenario=NAME]   (the reference: NAME's trajectory; default paper-fig10)
    python fmu_master.py openloop DRIVE.fmu DURATION OUT.npz [NAME=VALUE ...]
    python fmu_master.py twice DRIVE.fmu CONTROLLER.fmu DURATION OUT.npy
    python fmu_master.py closed LOOP.fmu DURATION OUT.npy
    python fmu_master.py sidebyside LOOP.fmu DURATION OUT.npy
    python fmu_master.py missing FMU.fmu
    python fmu_master.py zeros CONTROLLER.fmu
    python fmu_master.py badstep DRIVE.fmu

FMI 2.0 or 3.0, as each FMU declares.

``loop``: at each sample the controller is stepped on the drive's measurement and the
reference (the master evaluates the scenario's trajectory, or the controller follows its
own), then the drive on the controller's commands. ``openloop``: fmpy's own
``simulate_fmu`` drives the FMU with u_P = -u_N = 1.5 sin(2 pi t) V.
"""

import os
import sys

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

TS = 1e-3
TRUE = ("y", "v", "a", "p_P", "p_N", "F_a", "mode")
MEASURED = ("y_meas", "v_meas", "a_meas", "p_P_meas", "p_N_meas")


class _Fmu3:
    """fmpy's FMI 3.0 slave behind FMI 2.0's names (Real, Integer)."""

    def __init__(self, fmu):
        self.fmu = fmu
        self.getReal, self.setReal = fmu.getFloat64, fmu.setFloat64
        self.getInteger, self.setBoolean = fmu.getInt32, fmu.setBoolean
        self.instantiate, self.exitInitializationMode = fmu.instantiate, fmu.exitInitializationMode
        self.doStep, self.terminate = fmu.doStep, fmu.terminate
        self.freeInstance = fmu.freeInstance

    def setupExperiment(self, startTime, stopTime):
        self.times = (startTime, stopTime)

    def enterInitializationMode(self):
        self.fmu.enterInitializationMode(startTime=self.times[0], stopTime=self.times[1])


def _load(path, name):
    md = read_model_description(path)
    if md.fmiVersion.startswith("3"):
        fmu = _Fmu3(FMU3Slave(guid=md.guid, unzipDirectory=extract(path),
                              modelIdentifier=md.coSimulation.modelIdentifier,
                              instanceName=name))
    else:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def _start(fmu, duration):
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=duration)
    fmu.enterInitializationMode()


class _Pair:
    """A drive and a controller FMU instantiated and initialised, stepped sample by sample
    (the controller on the drive's measurement and the reference, then the drive on its
    commands), recording a row a sample."""

    def __init__(self, drive_path, ctrl_path, duration, own_trajectory, name="",
                 scenario="paper-fig10"):
        import pneumadrive as pn

        self.n = int(round(float(duration) / TS))
        self.drive, self.dv = _load(drive_path, "drive" + name)
        self.ctrl, self.cv = _load(ctrl_path, "controller" + name)
        _start(self.drive, float(duration))
        self.drive.exitInitializationMode()
        _start(self.ctrl, float(duration))
        if "use_scenario_trajectory" in self.cv:    # the binary controller has none
            self.ctrl.setBoolean([self.cv["use_scenario_trajectory"]], [own_trajectory])
        self.ctrl.exitInitializationMode()
        self.ref = pn.load_scenario(scenario).trajectory.evaluate(
            np.arange(self.n + 1) * TS)
        self.rows = np.empty((self.n + 1, len(TRUE) + len(MEASURED) + 3))
        self.u = [0.0, 0.0]
        self.k = 0

    def record(self, k):
        d, dv, c, cv = self.drive, self.dv, self.ctrl, self.cv
        self.rows[k, :6] = d.getReal([dv[k_] for k_ in TRUE[:-1]])
        self.rows[k, 6] = d.getInteger([dv["mode"]])[0]
        self.rows[k, 7:12] = d.getReal([dv[k_] for k_ in MEASURED])
        self.rows[k, 12:14] = self.u
        self.rows[k, 14] = c.getInteger([cv["ctrl_mode"]])[0]

    def step(self):
        k, d, dv, c, cv = self.k, self.drive, self.dv, self.ctrl, self.cv
        t = k * TS
        c.setReal([cv[k_] for k_ in MEASURED + ("y_d", "v_d", "a_d", "j_d")],
                  d.getReal([dv[k_] for k_ in MEASURED]) + self.ref[:, k].tolist())
        c.doStep(t, TS)
        self.u = c.getReal([cv["u_P"], cv["u_N"]])
        self.record(k)
        d.setReal([dv["u_P"], dv["u_N"]], self.u)
        d.doStep(t, TS)
        self.k += 1
        if self.k == self.n:
            self.record(self.n)

    def run(self):
        while self.k < self.n:
            self.step()
        return self.rows

    def free(self):
        for fmu in (self.drive, self.ctrl):
            fmu.terminate()
            fmu.freeInstance()


def loop(drive_path, ctrl_path, duration, out, own_trajectory, scenario="paper-fig10"):
    np.save(out, _Pair(drive_path, ctrl_path, duration, own_trajectory,
                       scenario=scenario).run())


def twice(drive_path, ctrl_path, duration, out):
    """The loop run, freed and run again in this process, then two pairs side by side
    (stepped in turn): four runs, stacked."""
    runs = []
    for _ in range(2):
        pair = _Pair(drive_path, ctrl_path, duration, False)
        runs.append(pair.run())
        pair.free()
    a = _Pair(drive_path, ctrl_path, duration, False, "-a")
    b = _Pair(drive_path, ctrl_path, duration, False, "-b")
    while a.k < a.n:
        a.step()
        b.step()
    runs += [a.rows, b.rows]
    np.save(out, np.stack(runs))


def openloop(drive_path, duration, out, *changes):
    duration = float(duration)
    t = np.arange(int(round(duration / TS)) + 1) * TS
    signal = np.zeros(t.size, dtype=[("time", float), ("u_P", float), ("u_N", float)])
    signal["time"] = t
    signal["u_P"] = 1.5 * np.sin(2 * np.pi * t)
    signal["u_N"] = -signal["u_P"]
    start = {}
    for item in changes:
        name, _, value = item.partition("=")
        start[name] = float(value)
    res = simulate_fmu(drive_path, stop_time=duration, output_interval=TS, step_size=TS,
                       input=signal, start_values=start, output=["y", "p_P", "p_N"])
    np.save(out, np.column_stack([res["time"], res["y"], res["p_P"], res["p_N"]]))


def closed(loop_path, duration, out, times="1"):
    """fmpy's simulate_fmu on the closed-loop FMU (no inputs), ``times`` times in this
    process: its outputs each sample, stacked."""
    runs = []
    for _ in range(int(times)):
        res = simulate_fmu(loop_path, stop_time=float(duration), output_interval=TS,
                           step_size=TS, output=["y", "p_N", "u_P", "ctrl_mode"])
        runs.append(np.column_stack([res["time"], res["y"], res["p_N"], res["u_P"],
                                     res["ctrl_mode"]]))
    np.save(out, np.stack(runs) if len(runs) > 1 else runs[0])


def sidebyside(loop_path, duration, out):
    """Two instances of the closed-loop FMU, stepped in turn: both runs, stacked."""
    n = int(round(float(duration) / TS))
    vr = {v.name: v.valueReference for v in read_model_description(loop_path).modelVariables}
    fmus = [_load(loop_path, f"loop-{i}")[0] for i in range(2)]
    for fmu in fmus:
        _start(fmu, float(duration))
        fmu.exitInitializationMode()
    rows = np.empty((2, n + 1, 3))
    for k in range(n + 1):
        for i, fmu in enumerate(fmus):
            rows[i, k] = fmu.getReal([vr["y"], vr["p_N"], vr["u_P"]])
            if k < n:
                fmu.doStep(k * TS, TS)
    np.save(out, rows)


def missing(fmu_path):
    """Instantiate the FMU in a Python that cannot import pneumadrive (debug logging off,
    as fmpy's default)."""
    sys.modules["pneumadrive"] = None      # what an interpreter without it raises on
    fmu, _ = _load(fmu_path, "no-pneumadrive")
    try:
        fmu.instantiate()
    except Exception as exc:
        print(f"refused: {exc}")
        return
    print("accepted")


def zeros(ctrl_path):
    """Step the controller without passing it the drive's initial outputs (its inputs at
    their start values, zero)."""
    ctrl, _ = _load(ctrl_path, "controller")
    _start(ctrl, 1.0)
    ctrl.exitInitializationMode()
    try:
        ctrl.doStep(0.0, TS)
    except Exception as exc:
        print(f"refused: {exc}")
        return
    print("accepted")


def badstep(drive_path):
    drive, _ = _load(drive_path, "drive")
    _start(drive, 1.0)
    drive.exitInitializationMode()
    try:
        drive.doStep(0.0, 1.5e-3)
    except Exception as exc:  # fmpy raises on fmi2Error
        print(f"refused: {exc}")
        return
    print("accepted")


if __name__ == "__main__":
    cmd, *rest = sys.argv[1:]
    if cmd == "loop":
        own = "--scenario-trajectory" in rest
        named = [r.split("=", 1)[1] for r in rest if r.startswith("--scenario=")]
        loop(*[r for r in rest if not r.startswith("--")], own, *named)
    elif cmd == "twice":
        twice(*rest)
    elif cmd == "closed":
        closed(*rest)
    elif cmd == "sidebyside":
        sidebyside(*rest)
    elif cmd == "missing":
        missing(*rest)
    elif cmd == "zeros":
        zeros(*rest)
    elif cmd == "openloop":
        openloop(*rest)
    else:
        badstep(*rest)
    sys.stdout.flush()
    # pythonfmu's binary shares this interpreter; leave without finalising it twice
    os._exit(0)
