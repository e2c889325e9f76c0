"""FMUs: a scenario's drive, its controller or its closed loop as FMI 2.0 or 3.0
co-simulation units.

``export_fmu("drive", "paper-fig10", "drive.fmu")`` packs a scenario's drive (its bench,
sample time, Runge-Kutta steps, measurement chain), its controller (law, supervisor,
identified control model) or both in one (``"closed-loop"``, FMI 2.0) as an FMU for
Simulink, Amesim, Dymola, OpenModelica or fmpy, through pythonfmu (FMI 2.0) or
pythonfmu3 (FMI 3.0), the optional extra ``pneumadrive[fmi]``.

The limit, plainly: a pythonfmu FMU holds a script, not compiled code; its binary runs
the Python of the machine that loads it, which must have pneumadrive (this version) and
its dependencies installed. The FMU is the interface, the simulator is the host's. The
controller alone also exports as compiled C with no Python inside (``binary=True``:
:mod:`pneumadrive.fmi.binary`).

The drive's variables: inputs u_P, u_N [V]; outputs the true signals (y, v, a, p_P, p_N,
T_P, T_N, x_P, x_N, F_a, F_f, the friction mode) and the measured ones (y_meas ... p_N_meas);
parameters every numeric bench value (``supply.supply_pressure``...), the initial position
and, with the bench's sensors, the noise seed. The controller's: inputs the measurement
(y_meas ... p_N_meas) and the reference (y_d, v_d, a_d, j_d); outputs u_P, u_N, its mode
and pressure references. Timing: see :mod:`pneumadrive.fmi._core`.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from pneumadrive._version import __version__
from pneumadrive.io.outfolder import write_atomic
from pneumadrive.errors import ParameterError
from pneumadrive.fmi.variables import (Var, base_units, closed_loop_variables,
                                       controller_variables, drive_variables)

KINDS = ("drive", "controller", "closed-loop")
FMI_VERSIONS = ("2.0", "3.0")
_CLASS = {"drive": ("PneumadriveDrive", "DriveSlave"),
          "controller": ("PneumadriveController", "ControllerSlave"),
          "closed-loop": ("PneumadriveClosedLoop", "LoopSlave")}
# FMI version -> (the library that packs it, the module of its slaves)
_LIBRARY = {"2.0": ("pythonfmu", "slaves"), "3.0": ("pythonfmu3", "slaves3")}


def _script(kind: str, fmi: str) -> str:
    cls, base = _CLASS[kind]
    module = _LIBRARY[fmi][1]
    if fmi == "2.0":
        # pythonfmu 0.7's findClass runs this text in the module's namespace at every
        # instantiation and then releases that namespace, a borrowed reference, once:
        # the second instantiation found the namespace freed. pin() holds one reference
        # each time the text runs (fmi/slaves.py)
        return (f'"""The pneumadrive {kind} FMU: the class lives in the installed '
                f'pneumadrive."""\n'
                f"try:\n"
                f"    from pneumadrive.fmi.{module} import {base}, pin\n"
                f"except ImportError as exc:  # the host's Python lacks pneumadrive\n"
                f"    import sys\n"
                f"    _why = (f'pneumadrive FMU: the Python at {{sys.executable}} cannot import "
                f"pneumadrive.fmi.{module} ({{exc}}); this FMU needs pneumadrive "
                f"{__version__} with its fmi extra: pip install \"pneumadrive[fmi]=={__version__}\"')\n"
                f"    sys.stderr.write(_why + '\\n')\n"
                f"    raise ImportError(_why) from None\n\n"
                f"pin(globals())\n\n\n"
                f"class {cls}({base}):\n"
                f"    pass\n")
    # pythonfmu3 finds the class by reading its source: Fmi3Slave must be named in it
    return (f'"""The pneumadrive {kind} FMU: the class lives in the installed pneumadrive."""\n'
            f"from pythonfmu3 import Fmi3Slave\n"
            f"from pneumadrive.fmi.{module} import {base}\n\n\n"
            f"class {cls}({base}, Fmi3Slave):\n"
            f"    pass\n")


def _version(fmi) -> str:
    text = str(fmi).strip()
    text = {"2": "2.0", "3": "3.0"}.get(text, text)
    if text not in FMI_VERSIONS:
        raise ParameterError(f"fmi = {fmi!r}: expected one of {', '.join(FMI_VERSIONS)}")
    return text


def _builder(fmi: str):
    name = _LIBRARY[fmi][0]
    try:
        module = __import__(name)
    except ImportError:
        raise ImportError(f"export_fmu: FMI {fmi} needs {name} (pip install "
                          f"'pneumadrive[fmi]')") from None
    return module.FmuBuilder


def export_fmu(kind: str, scenario, out, *, fmi: str = "2.0", overwrite: bool = False,
               binary: bool = False) -> Path:
    """Write the FMU of a scenario's drive, controller or closed loop to ``out`` (a
    ``.fmu`` path).

    Parameters
    ----------
    kind : "drive", "controller" or "closed-loop" (drive, chain and controller in one,
        no inputs; FMI 2.0)
    scenario : Scenario, or a scenario's name or file
    out : path ending in ``.fmu``; an existing file is refused unless ``overwrite``
    fmi : "2.0" (pythonfmu) or "3.0" (pythonfmu3)
    binary : the controller compiled from C, no Python inside
        (:mod:`pneumadrive.fmi.binary`), built with the system C compiler

    The file is whole or absent: it is built aside and renamed into place.
    """
    from pneumadrive._version import __version__
    from pneumadrive.experiments.scenario import Scenario, _toml, load_scenario

    if kind not in KINDS:
        raise ParameterError(f"kind = {kind!r}: expected one of {', '.join(KINDS)}")
    fmi = _version(fmi)
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    out = Path(out)
    if out.suffix != ".fmu":
        raise ParameterError(f"--out = {str(out)!r}: an FMU's file name ends in .fmu")
    if out.is_dir():
        raise ParameterError(f"--out = {str(out)!r}: is a folder; give a file name ending in .fmu")
    if out.exists() and not overwrite:
        raise ParameterError(f"--out = {str(out)!r}: exists (give --overwrite to replace it)")
    if not out.parent.is_dir():
        raise ParameterError(f"--out = {str(out)!r}: no folder {str(out.parent)!r}")
    if kind == "closed-loop":
        if fmi != "2.0":
            raise ParameterError("export-fmu closed-loop: FMI 2.0 only (give --fmi 2)")
        if scn.guard.enabled:
            raise ParameterError(f"export-fmu closed-loop {scn.name}: the scenario has a "
                                 "guard, which the closed-loop FMU does not run")
    if binary:
        if kind != "controller":
            raise ParameterError("export-fmu --binary: the controller only (the drive's "
                                 "plant runs in Python and numba)")
        from pneumadrive.fmi.binary import export_binary_controller

        return export_binary_controller(scn, out, fmi)
    builder = _builder(fmi)

    data = scn.to_dict()
    with tempfile.TemporaryDirectory(prefix="pneumadrive-fmu-") as tmp:
        src = Path(tmp) / "src"
        src.mkdir()
        files = []
        map_path = scn.bench.map_path()
        if map_path is not None:  # the measured flow map goes inside the FMU
            shutil.copy2(map_path, src / "flow_map.csv")
            data["bench"]["flow"]["map_file"] = "flow_map.csv"
            files.append(src / "flow_map.csv")
        if scn.trajectory.recorded is not None:  # a reference from a file goes inside too
            shutil.copy2(scn.trajectory.recorded.path, src / "reference.csv")
            data["trajectory"]["file"] = "reference.csv"
            files.append(src / "reference.csv")
        (src / "scenario.toml").write_text(_toml(data), encoding="utf-8")
        Scenario.from_dict(data, base=src)  # the FMU will read exactly this
        (src / "export.json").write_text(json.dumps(
            {"kind": kind, "pneumadrive": __version__, "scenario": scn.name, "fmi": fmi}),
            encoding="utf-8")
        files += [src / "scenario.toml", src / "export.json"]
        script = src / f"pneumadrive_{kind.replace('-', '_')}.py"
        script.write_text(_script(kind, fmi), encoding="utf-8")
        module = script.stem
        try:  # into a folder of its own: pythonfmu names the file after the model
            built = Path(builder.build_FMU(script, dest=Path(tmp) / "fmu", project_files=files))
        finally:  # pythonfmu imports the script from its folder: leave no trace of it
            sys.modules.pop(module, None)
            while str(src) in sys.path:
                sys.path.remove(str(src))
        if fmi == "2.0":  # pythonfmu writes neither units nor ranges nor InitialUnknowns
            table = (drive_variables_for(scn) if kind == "drive" else controller_variables()
                     if kind == "controller" else closed_loop_variables(
                         seeded=not scn.sensors.ideal, seed=scn.sensors.seed))
            write_atomic(out, lambda p: _with_units(built, p, table))
        else:  # pythonfmu3 declares the units itself
            write_atomic(out, lambda p: shutil.copyfile(built, p))
    return out


def drive_variables_for(scn) -> tuple[Var, ...]:
    """The drive FMU's variables for a scenario (as its slave declares them)."""
    import numpy as np

    position = scn.initial.position
    if position is None:
        position = float(scn.trajectory.evaluate(np.array([0.0]))[0, 0])
    return drive_variables(scn.bench, position=position, seeded=not scn.sensors.ideal,
                           seed=scn.sensors.seed)


def _with_units(built: Path, dest: Path, table: tuple[Var, ...]) -> None:
    """Copy the FMU, its modelDescription.xml given the variables' units (FMI 2.0
    UnitDefinitions, in SI base units) and the parameters' ranges; pythonfmu writes
    neither."""
    by_name = {v.name: v for v in table}
    with zipfile.ZipFile(built) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            blob = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                blob = _describe(blob, by_name)
            zout.writestr(item, blob)


def _describe(xml: bytes, by_name: dict[str, Var]) -> bytes:
    root = ET.fromstring(xml)
    units: dict[str, dict[str, int]] = {}
    for sv in root.iter("ScalarVariable"):
        var = by_name.get(sv.get("name"))
        real = sv.find("Real")
        if var is None or real is None:
            continue
        if var.unit != "1":
            units[var.unit] = base_units(var.unit)
            real.set("unit", var.unit)
        if var.causality == "parameter":
            if var.lo is not None:
                real.set("min", f"{var.lo:.16g}")
            if var.hi is not None:
                real.set("max", f"{var.hi:.16g}")
    # every output is calculated at initialisation (FMI 2.0, section 2.2.8)
    outputs = [i for i, sv in enumerate(root.iter("ScalarVariable"), 1)
               if sv.get("causality") == "output"]
    structure = root.find("ModelStructure")
    if outputs and structure.find("InitialUnknowns") is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for i in outputs:
            ET.SubElement(initial, "Unknown", {"index": str(i)})
    if units:
        defs = ET.Element("UnitDefinitions")
        for name in sorted(units):
            unit = ET.SubElement(defs, "Unit", {"name": name})
            ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in sorted(units[name].items())})
        children = list(root)
        at = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        root.insert(at, defs)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


__all__ = ["FMI_VERSIONS", "KINDS", "export_fmu"]
