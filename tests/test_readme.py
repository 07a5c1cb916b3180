"""The README keeps its two-command quick start, and it matches what .ci/run runs."""

from __future__ import annotations

from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_quick_start_is_two_commands():
    text = README.read_text(encoding="utf-8")
    quick = text.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    lines = [ln for ln in quick.splitlines() if ln.strip()]
    assert len(lines) == 2
    assert "stabtools report" in lines[0] and "pytest" in lines[1]
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m pytest -q" in lines[1] and "python -m pytest -q" in ci


def test_ci_runs_the_readme_test_command_and_the_slow_checks():
    # The default run deselects the paper-scale checks (pyproject addopts); .ci/run must run the README's command
    # exactly and then the slow checks, so nothing marked slow is left out of CI.
    import shlex
    import tomllib

    text = README.read_text(encoding="utf-8")
    quick = text.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    command = [ln for ln in quick.splitlines() if ln.strip()][1].split("&&", 1)[1].split("#", 1)[0].strip()
    ci = [ln.split("||", 1)[0].strip() for ln in (README.parent / ".ci" / "run").read_text().splitlines()
          if ln.lstrip().startswith("python -m pytest")]
    assert ci[0] == command and shlex.split(ci[1]) == [*shlex.split(command), "-m", "slow"]
    opts = tomllib.loads((README.parent / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    addopts = shlex.split(opts["addopts"])
    assert addopts[addopts.index("-m") + 1] == "not slow"
    assert any(m.startswith("slow:") for m in opts["markers"])
    assert "-m slow" in text.split("## Tests", 1)[1]  # the README says how to run them
