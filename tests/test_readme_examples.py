"""The README's short shell examples run as written: each `rheo ...` line of its plain code
blocks (options in [brackets] left out, comments dropped, continuation lines joined), with
the venv's bin folder first on PATH (what `source .venv/bin/activate` does), in a folder
holding the checkout's files, exits 0 and prints something. The long ones (DEM runs,
campaigns, the full validation, placeholders for the user's own files) are listed in LONG
and skipped, with why; a README line that is neither run nor listed fails the test, so a
new example is either run here or named."""
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

LONG = {
    "rheo dem campaign --queue simple --runs runs": "DEM runs (hours)",
    "rheo dem campaign --case chute_std_t24_h6_u2.18": "a DEM run (~10 core-minutes)",
    "rheo dem profile runs/chute_std_t24_h6_u2.18 --json": "needs the DEM run of the line before",
    "rheo dem campaign --case 'hstop_*'": "DEM bisections (core-hours)",
    "rheo validate --runs my_runs --out my_report": "the user's own run folder (a placeholder)",
    "rheo dem campaign --cases my_cases.toml": "the user's own case file and DEM runs",
    "rheo dem campaign --cases validation/campaigns/cluster_cases.toml": "a SLURM cluster",
    "rheo validate --law path/to/my_law.py:Linear": "a placeholder path (tests/test_law_registry.py runs the law)",
    "rheo validate --law my_pkg.my_law:Linear": "a placeholder module",
    "rheo data manifest my_runs_data": "the user's own processed campaign folder (a placeholder)",
}
"""Examples not run here (their start, as the README writes them) and why."""


def examples():
    """The `rheo ...` commands of the README's plain code blocks, as one line each."""
    blocks, block, language = [], None, None
    for line in (ROOT / "README.md").read_text().splitlines():
        if line.startswith("```"):
            if block is None:
                block, language = [], line[3:].strip()
            else:
                if not language:  # a plain block: shell lines
                    blocks.append("\n".join(block))
                block = None
        elif block is not None:
            block.append(line)
    commands = []
    for text in blocks:
        joined = re.sub(r"\\\n\s*", " ", text)
        for line in joined.splitlines():
            line = line.strip()
            if line.startswith("rheo "):
                commands.append(" ".join(re.sub(r"\s#.*$", "", line).split()))
    return commands


def skipped(command):
    return next((why for start, why in LONG.items() if command.startswith(start)), None)


def test_the_readme_has_short_examples_and_every_long_one_is_named():
    found = examples()
    short = [c for c in found if skipped(c) is None]
    assert len(short) >= 8, short   # model, figures, campaign --list, convergence, hstop, calibrate
    for start in LONG:               # a renamed example must not hide behind a stale entry
        assert any(c.startswith(start) for c in found), f"LONG lists {start!r}, which the README no longer has"


@pytest.mark.parametrize("command", [c for c in examples() if skipped(c) is None])
def test_readme_example_runs_as_written(tmp_path, command):
    for entry in ROOT.iterdir():      # relative paths as from the checkout, outputs in tmp_path
        if not entry.name.startswith("."):
            (tmp_path / entry.name).symlink_to(entry)
    argv = shlex.split(re.sub(r"\s\[[^\]]*\]", "", command))
    bin_dir = Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, (command, done.stderr[-2000:])
    assert done.stdout.strip(), (command, "printed nothing")
