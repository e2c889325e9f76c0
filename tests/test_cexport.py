"""The controller exported as C99: compiled with the system compiler and loaded by
ctypes, in closed loop with the compiled drive, it gives run_scenario's commands to the
bit for every shipped scenario; the translator refuses what it does not cover, by name;
bad inputs are one line."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.cexport import CFLAGS, HEADER, SOURCE, build, compiler, export_c, generate
from pneumadrive.cexport.translate import TranslationError, Translator
from pneumadrive.cli.commands import main
from pneumadrive.errors import ParameterError

if shutil.which("cc") is None and shutil.which("gcc") is None:
    if os.environ.get("PNEUMADRIVE_REQUIRE_COMPILER") == "1":
        raise RuntimeError("PNEUMADRIVE_REQUIRE_COMPILER=1 and no C compiler on PATH")
    pytest.skip("no C compiler", allow_module_level=True)

SCENARIOS = sorted(p.stem for p in (Path(pn.__file__).parent / "data" / "scenarios").glob("*.toml"))


def _closed_loop(scn, ctrl):
    return pn.simulate(scn.bench, ctrl, trajectory=scn.trajectory, sample_time=scn.sample_time,
                       substeps=scn.substeps, initial=scn.initial, sensors=scn.sensors)


@pytest.mark.slow
@pytest.mark.parametrize("sensors", ["bench", "ideal"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_c_controller_gives_run_scenarios_commands_to_the_bit(name, sensors, tmp_path):
    """Every shipped scenario over its whole trajectory (40 s or more), on the bench chain
    (the C code runs Levant's differentiator itself) and on ideal sensors."""
    scn = pn.load_scenario(name)
    if sensors == "ideal":
        scn = scn.with_sensors(pn.SensorChain.ideal_sensors())
    export_c(scn, tmp_path / "c")
    ctrl = build(tmp_path / "c")
    ref = pn.run_scenario(scn).result
    got = _closed_loop(scn, ctrl)
    assert ref.t[-1] >= 39.999
    for signal in ("u_P", "u_N", "ctrl_mode", "p_P_d", "p_N_d", "y"):
        np.testing.assert_array_equal(got[signal], ref[signal], err_msg=signal)


def test_the_source_compiles_cleanly_and_says_how(tmp_path):
    """-Wall -Wextra -pedantic -Werror, as C99; the README gives the API and the flags."""
    export_c("no-stick-slip", tmp_path / "c")
    done = subprocess.run([compiler(), *CFLAGS, "-Wall", "-Wextra", "-pedantic", "-Werror",
                           "-c", str(tmp_path / "c" / SOURCE), "-o", str(tmp_path / "x.o")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "c" / SOURCE).read_text()
    assert "malloc" not in text and "#include <stdlib.h>" not in text
    readme = (tmp_path / "c" / "README.md").read_text()
    for needed in ("pd_init", "pd_reset", "pd_step", "-ffp-contract=off", "Levant"):
        assert needed in readme
    header = (tmp_path / "c" / HEADER).read_text()
    assert "#define PD_SAMPLE_TIME 0.001" in header and "PD_ESTIMATES_ACCELERATION 1" in header


def test_a_first_measurement_that_is_not_a_drives_is_refused(tmp_path):
    export_c("paper-fig10", tmp_path / "c")
    ctrl = build(tmp_path / "c")
    with pytest.raises(ParameterError, match="refused the first measurement"):
        ctrl.reset(pn.Measurement(0.0, 0.0, 0.0, 0.0, 0.0), None)
    ctrl.reset(None, None)
    with pytest.raises(ParameterError, match="refused the measurement"):
        ctrl.step(0.0, pn.Measurement(float("nan"), 0.0, 0.0, 5e5, 5e5),
                  pn.Reference(0.0, 0.0, 0.0, 0.0))


def test_the_translator_refuses_what_it_does_not_cover_by_name():
    def looping(x):
        while x > 1.0:
            x = x / 2.0
        return x

    with pytest.raises(TranslationError, match=r"looping, line 2: a While statement"):
        Translator().function(looping, ("double",))

    def listing(x):
        return [x][0]

    with pytest.raises(TranslationError, match="listing"):
        Translator().function(listing, ("double",))


def test_a_python_controller_has_no_c_form(tmp_path):
    class Mine:
        def reset(self, m, r):
            pass

        def step(self, t, m, r):
            return 0.0, 0.0

    with pytest.raises(ParameterError, match=r"is Python, which has no C form"):
        generate("paper-fig10", controller=Mine())


def test_bad_exports_are_one_line(tmp_path, capsys, monkeypatch):
    assert main(["export-c", "no-such-scenario", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pneumadrive: error: scenario 'no-such-scenario'") and "\n" not in err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["export-c", "paper-fig10", "--out", str(blocker / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert "cannot be written" in err and "\n" not in err
    assert not (blocker.parent / "c").exists()
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(ParameterError, match=r"no C compiler found .*apt install gcc"):
        compiler()


def test_the_command_line_writes_the_folder_whole(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export-c", "robust-switching", "--sensors", "ideal", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(["README.md", HEADER, SOURCE])
    assert "PD_ESTIMATES_ACCELERATION 0" in (out / HEADER).read_text()
    assert main(["export-c", "robust-switching", "--out", str(out)]) == 2   # no --overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main(["export-c", "robust-switching", "--out", str(out), "--overwrite"]) == 0


def test_division_is_pythons_true_division_even_of_integer_slots(tmp_path):
    """H.count / H.n of two int64 slots is 0.5 in Python (and numba), not C's 0: the
    translation divides as doubles; compiled and called through ctypes."""
    import ctypes

    from pneumadrive.cexport.translate import RecType, struct_text

    def ratio(H, x):
        r = H.count / H.n
        H.count += 1
        return r + x / 4

    rec = RecType("rec", np.dtype([("count", "<i8"), ("n", "<i8")]))
    tr = Translator()
    f = tr.function(ratio, (rec, "double"))
    source = ("#include <math.h>\n#include <stdint.h>\n" + struct_text(rec) + "\n"
              + "\n".join(x.text for x in tr.order)
              + f"\ndouble call(int64_t count, int64_t n, double x)\n{{\n"
              f"    rec H = {{count, n}};\n    return {f.name}(&H, x);\n}}\n")
    (tmp_path / "r.c").write_text(source)
    lib = tmp_path / "r.so"
    done = subprocess.run([compiler(), *CFLAGS, "-shared", "-fPIC", "-o", str(lib),
                           str(tmp_path / "r.c"), "-lm"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    call = ctypes.CDLL(str(lib)).call
    call.restype = ctypes.c_double
    call.argtypes = [ctypes.c_int64, ctypes.c_int64, ctypes.c_double]
    assert call(1, 2, 1.0) == 1 / 2 + 1.0 / 4
