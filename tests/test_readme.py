"""The README's commands are the ones that run.

The Quick start's test command is the one ``.ci/run`` runs, word for word, and
the five-minute path, typed as the README writes it, works in an empty folder
and prints what the README shows.
"""
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _section(title):
    start = README.index(f"\n## {title}")
    end = README.find("\n## ", start + 1)
    return README[start:end if end > 0 else None]


def _blocks(text, language):
    """The fenced code blocks of ``text`` opened with ```language (``""``: no language)."""
    blocks, current = [], None
    for line in text.splitlines():
        if line.startswith("```"):
            if current is None:
                current = [] if line[3:].strip() == language else False
            else:
                if current is not False:
                    blocks.append("\n".join(current) + "\n")
                current = None
        elif isinstance(current, list):
            current.append(line)
    return blocks


def _bash_blocks(text):
    return _blocks(text, "bash")


def _commands(block):
    """The block's command lines, continuation lines joined, comments dropped."""
    joined = block.replace("\\\n", " ")
    return [line.split("  #")[0].strip() for line in joined.splitlines() if line.strip()]


def test_quick_start_has_two_commands_and_ci_runs_the_test_one():
    commands = _commands(_bash_blocks(_section("Quick start"))[0])
    assert len(commands) == 2
    assert commands[1] == 'pip install ".[test]" && python -m pytest'
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert commands[1] in ci


@pytest.mark.slow
def test_the_five_minute_path_runs_as_written(tmp_path):
    section = _section("Five minutes as a test engineer")
    commands = _commands(_bash_blocks(section)[0])
    assert [shlex.split(c)[:2] for c in commands] == [
        ["hrg", "simulate"], ["hrg", "fit"], ["hrg", "diagnose"], ["hrg", "compensate"], ["hrg", "apply"]]
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    printed = ""
    for command in commands:
        argv = [sys.executable, "-m", "hrg_symbolic.cli"] + shlex.split(command)[1:]
        done = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, (command, done.stderr[-2000:])
        printed += done.stdout
    # every piece of the README's output excerpts was printed ("..." marks what is left out)
    excerpts = _blocks(section, "")
    pieces = [piece.strip() for block in excerpts for line in block.splitlines()
              for piece in line.split("...") if piece.strip()]
    assert len(pieces) > 10
    missing = [piece for piece in pieces if piece not in printed]
    assert not missing, missing
    # the figure the README shows (docs/five_minute_residual_theta.png) is one the path makes
    assert (tmp_path / "demo-diagnosis" / "residual_theta.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "demo-diagnosis/residual_theta.png" in section
