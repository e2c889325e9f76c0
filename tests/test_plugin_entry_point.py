"""Registering is the only step: a position law from outside the package, installed by
pip as a distribution with a ``pneumadrive.plugins`` entry point, is named by a
scenario file and run from the command line; a scenario's ``plugins`` key loads a law
from a file beside it; a law's gain named like a supervisor's key is refused by name."""

import base64
import hashlib
import json
import os
import subprocess
import sys
import zipfile

import pytest

import pneumadrive as pn
from pneumadrive import plugins
from pneumadrive.cli.commands import main
from pneumadrive.errors import ParameterError

from test_plugin_outside import LAW  # noqa: E402  (the same law, named NAME)

SCENARIO = '''
name = "my-law"
bench = "default"
PLUGINS
[controller]
law = "switching"
position_law = "NAME"
k = 500.0
eps1 = "3 mm"
[simulation]
sample_time = "1 ms"
substeps = 1
[trajectory]
start = "0 mm"
end = "6 s"
max_speed = "0.5 m/s"
[[trajectory.moves]]
start = "1 s"
duration = "2 s"
to = "125 mm"
'''


def _wheel(folder, module: str, law: str):
    """A wheel of one module with an entry point in pneumadrive.plugins."""
    name, version = "pneumadrive_mylaw", "0.1"
    info = f"{name}-{version}.dist-info"
    files = {
        f"{module}.py": LAW.replace("NAME", law),
        f"{info}/METADATA": f"Metadata-Version: 2.1\nName: pneumadrive-mylaw\nVersion: {version}\n",
        f"{info}/WHEEL": "Wheel-Version: 1.0\nGenerator: a test\nRoot-Is-Purelib: true\n"
                         "Tag: py3-none-any\n",
        f"{info}/entry_points.txt": f"[pneumadrive.plugins]\nmylaw = {module}\n",
    }
    record = []
    for path, text in files.items():
        digest = base64.urlsafe_b64encode(hashlib.sha256(text.encode()).digest()).rstrip(b"=")
        record.append(f"{path},sha256={digest.decode()},{len(text.encode())}")
    record.append(f"{info}/RECORD,,")
    files[f"{info}/RECORD"] = "\n".join(record) + "\n"
    wheel = folder / f"{name}-{version}-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as z:
        for path, text in files.items():
            z.writestr(path, text)
    return wheel


@pytest.mark.slow
@pytest.mark.subprocess
def test_a_law_installed_with_an_entry_point_runs_from_the_command_line(tmp_path):
    site = tmp_path / "site"
    wheel = _wheel(tmp_path, "pneumadrive_mylaw_module", "my-installed-p")
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--no-index", "--target", str(site), str(wheel)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (site / "pneumadrive_mylaw_module.py").is_file()
    scenario = tmp_path / "mine.toml"
    scenario.write_text(SCENARIO.replace("PLUGINS", "").replace("NAME", "my-installed-p"))
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = subprocess.run([sys.executable, "-m", "pneumadrive", "run", str(scenario),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True,
                          env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["max_dynamic_error_measured_m"] > 0
    # without the distribution, the same file names a law nobody registered
    done = subprocess.run([sys.executable, "-m", "pneumadrive", "run", str(scenario),
                           "--out", str(tmp_path / "out2")], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 2
    assert "controller.position_law = 'my-installed-p': must be one of" in done.stderr


def test_a_scenarios_plugins_key_loads_a_law_beside_it(tmp_path, capsys):
    (tmp_path / "laws").mkdir()
    (tmp_path / "laws" / "my_file_law.py").write_text(LAW.replace("NAME", "my-file-p"))
    scenario = tmp_path / "mine.toml"
    scenario.write_text(SCENARIO.replace("PLUGINS", 'plugins = ["laws/my_file_law.py"]')
                        .replace("NAME", "my-file-p").replace('end = "6 s"', 'end = "3.5 s"'))
    try:
        scn = pn.load_scenario(scenario)
        assert scn.controller.position_law == "my-file-p"
        assert scn.plugins == (str((tmp_path / "laws" / "my_file_law.py").resolve()),)
        again = pn.Scenario.from_dict(scn.to_dict())     # anywhere: the path is absolute
        assert again.plugins == scn.plugins
        assert main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 0
    finally:
        plugins.unregister("law", "my-file-p")
        sys.modules.pop("pneumadrive_plugin_my_file_law", None)
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.replace("PLUGINS", 'plugins = ["laws/none_such.py"]')
                   .replace("NAME", "my-file-p"))
    assert main(["run", str(bad), "--out", str(tmp_path / "out3")]) == 2
    assert "plugins: 'laws/none_such.py': no such file" in capsys.readouterr().err


def test_a_gain_named_like_a_supervisor_key_is_refused_by_name(tmp_path, monkeypatch):
    text = LAW.replace("NAME", "my-clash").replace("k_fv: float", "eps1: float")
    text = text.replace("G.k_fv", "G.eps1")
    (tmp_path / "my_clash_law.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        plugins.load_plugins(["my_clash_law"])
        with pytest.raises(ParameterError, match=r"law 'my-clash' \(my_clash_law\): its gain "
                                                 r"'eps1' is also a supervisor's key"):
            pn.load_scenario("paper-fig10")
    finally:
        plugins.unregister("law", "my-clash")
        sys.modules.pop("my_clash_law", None)
    pn.load_scenario("paper-fig10")   # the built-ins alone again


def test_a_plug_ins_typing_error_names_the_plug_in(tmp_path, capsys):
    """A law whose kernel reads a gain it does not have: numba's error, in one line that
    names the law and its module, not 'internal error (a bug in pneumadrive)'."""
    (tmp_path / "my_typo_law.py").write_text(
        LAW.replace("NAME", "my-typo").replace("G.k_fv * v_d", "G.k_fvv * v_d"))
    scenario = tmp_path / "typo.toml"
    scenario.write_text(SCENARIO.replace("PLUGINS", 'plugins = ["my_typo_law.py"]')
                        .replace("NAME", "my-typo"))
    try:
        assert main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 2
    finally:
        plugins.unregister("law", "my-typo")
        sys.modules.pop("pneumadrive_plugin_my_typo_law", None)
    err = [x for x in capsys.readouterr().err.strip().splitlines()
           if x.startswith("pneumadrive: error")]
    assert len(err) == 1, err         # one error line (the progress lines aside)
    assert "law plug-in 'my-typo' (pneumadrive_plugin_my_typo_law): its kernels did not " \
           "compile: a record has no slot 'k_fvv'" in err[0]
    assert err[0].startswith("pneumadrive: error: ") and "internal error" not in err[0]


SUPERVISOR = '''
"""The paper's switching rule under another name: a supervisor of one's own."""
from pneumadrive.control.supervisors import SwitchingSupervisor
from pneumadrive.control.supervisors.paper import PAPER
from pneumadrive.plugins import PlugIn, register

MINE = register(PlugIn(role="supervisor", name="my-paper", module=PAPER.module,
                       kernels=dict(PAPER.kernels), slots=PAPER.slots, doc="a copy"))


class MySwitching(SwitchingSupervisor):
    name = "my-switching"
    plugin = MINE
'''


def test_a_supervisor_registered_outside_is_a_scenarios_law(tmp_path):
    """Registering a supervisor class (its plug-in, its law name) is the only step: a
    scenario's law = "my-switching" builds it, with the paper's keys, and it runs."""
    (tmp_path / "my_supervisor.py").write_text(SUPERVISOR)
    text = pn.load_scenario("paper-fig10").to_toml()
    text = text.replace('law = "switching"', 'law = "my-switching"')
    text = 'plugins = ["my_supervisor.py"]\n' + text
    path = tmp_path / "mine.toml"
    path.write_text(text)
    try:
        scn = pn.load_scenario(path)
        assert scn.controller.law == "my-switching"
        r = pn.run_scenario(scn).result
        assert r.info["plug-ins"]["supervisor"] == "my-paper"
        assert (r["ctrl_mode"] == 1).any()
        with pytest.raises(ParameterError, match=r"must be one of \('position', 'switching', "
                                                 r"'robust', 'settle', 'my-switching'\)"):
            pn.Scenario.from_dict({**scn.to_dict(), "controller": {"law": "nope"}})
    finally:
        plugins.unregister("supervisor", "my-paper")
        sys.modules.pop("pneumadrive_plugin_my_supervisor", None)
