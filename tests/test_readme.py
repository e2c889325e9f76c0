"""The README's short tour runs as written."""

from pathlib import Path

README = Path(__file__).parents[1] / "README.md"


def test_the_short_tour_runs(tmp_path, monkeypatch):
    text = README.read_text(encoding="utf-8")
    start = text.index("```python", text.index("## A short tour")) + len("```python")
    code = text[start:text.index("```", start)]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README tour", "exec"), namespace)
    assert (tmp_path / "fig.png").stat().st_size > 10_000
    assert namespace["r"].events
