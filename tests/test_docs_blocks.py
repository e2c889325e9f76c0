"""Every code block of the README and of the documentation's pages runs as written.

A page's ``python`` blocks run in order in one namespace, its ``console`` blocks' ``$``
lines in one shell, both in a fresh folder; a ``toml`` block is a scenario fragment and
must load on top of paper-fig10. The install lines (``pip install``) and the docs build
itself are what ``.ci/run`` runs: they are checked to be there, not run twice. Blocks of
any other language (a table of output, a diagram) are not code.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PAGES = sorted([ROOT / "README.md", *(p for p in (ROOT / "docs").rglob("*.md")
                                      if not {"_build", "generated"} & set(p.parts))])
# a fence's language, or a MyST directive ({toctree}, {eval-rst}...: not code)
FENCE = re.compile(r"^```(\{[\w-]+\}|\w*)[^\n]*\n(.*?)^```\s*$", re.S | re.M)
CODE = ("python", "console", "toml", "c")
#: what .ci/run itself runs: the installs, the tests and the docs build
CI_LINES = ("python3 -m pip install", "pip install", "python -m sphinx", "python3 -m pytest")


def runnable(cmd: str) -> str:
    """``cmd`` without the parts .ci/run runs itself (``A && B``: each part apart)."""
    return " && ".join(part for part in cmd.split(" && ") if not part.startswith(CI_LINES))


def blocks(page: Path) -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(page.read_text("utf-8"))]


def commands(code: str) -> list[str]:
    return [line[2:] for line in code.splitlines() if line.startswith("$ ")]


def test_the_pages_have_code_and_nothing_unknown():
    seen = {lang for page in PAGES for lang, _ in blocks(page)}
    assert {"python", "console"} <= seen
    assert {lang for lang in seen if not lang.startswith("{")} <= {*CODE, "text", ""}, seen
    for page in PAGES:
        for lang, code in blocks(page):
            if lang == "console":
                assert commands(code), f"{page.name}: a console block without a $ line"


def test_ci_runs_the_install_and_docs_lines_the_pages_give():
    ci = (ROOT / ".ci" / "run").read_text()
    for page in (ROOT / "README.md", ROOT / "docs" / "install.md"):
        for lang, code in blocks(page):
            for cmd in commands(code) if lang == "console" else []:
                if cmd.startswith(CI_LINES) and "[test]" in cmd or "sphinx" in cmd:
                    assert cmd in ci, f"{page.name}: {cmd!r} is not what .ci/run runs"


def _shell(tmp: Path) -> dict:
    env = dict(os.environ)
    bin_dir = str(Path(sys.executable).parent)
    env["PATH"] = bin_dir + os.pathsep + env.get("PATH", "")
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.mark.subprocess
@pytest.mark.extras
@pytest.mark.parametrize("page", [p for p in PAGES if any(lang in CODE for lang, _ in blocks(p))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_block_of_the_page_runs(page, tmp_path, monkeypatch):
    assert shutil.which("pneumadrive", path=str(Path(sys.executable).parent)), \
        "the console script is not installed beside this Python"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__main__"}
    env = _shell(tmp_path)
    ran = 0
    for i, (lang, code) in enumerate(blocks(page)):
        where = f"{page.relative_to(ROOT)}, block {i + 1}"
        if lang == "python":
            exec(compile(code, where, "exec"), namespace)
            ran += 1
        elif lang == "console":
            for cmd in filter(None, map(runnable, commands(code))):
                proc = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], cwd=tmp_path,
                                      env=env, capture_output=True, text=True, timeout=600)
                assert proc.returncode == 0, f"{where}: {cmd}\n{proc.stderr[-2000:]}"
                ran += 1
        elif lang == "c":   # compiled against the header of an exported controller
            from pneumadrive.cexport import CFLAGS, compiler, export_c

            folder = tmp_path / f"c-{ran}"
            export_c("paper-fig10", folder)
            (folder / "block.c").write_text(code)
            proc = subprocess.run([compiler(), *CFLAGS, "-Wall", "-Wextra", "-Werror", "-c",
                                   str(folder / "block.c"), "-o", str(folder / "block.o"),
                                   f"-I{folder}"], capture_output=True, text=True)
            assert proc.returncode == 0, f"{where}:\n{proc.stderr[-2000:]}"
            ran += 1
        elif lang == "toml":
            import pneumadrive as pn
            from pneumadrive.experiments.scenario import Scenario

            fragment = tomllib.loads(code)
            data = pn.load_scenario("paper-fig10").to_dict()
            data.update(fragment)
            Scenario.from_dict(data)
            ran += 1
    assert ran


def test_the_readme_is_short_and_the_pages_keep_no_diary():
    """The README a newcomer reads in five minutes; history belongs in git and the
    changelog, not in the pages that describe the software as it is."""
    assert len((ROOT / "README.md").read_text("utf-8").splitlines()) <= 150
    commit = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")
    date = re.compile(r"\b20\d\d-\d\d-\d\d\b")
    for page in PAGES:
        if page.name == "changelog.md":
            continue
        text = page.read_text("utf-8")
        assert not commit.findall(text), (page.name, commit.findall(text))
        assert not date.findall(text), (page.name, date.findall(text))
