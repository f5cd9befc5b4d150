"""The command line as the tests drive it: in-process, in a directory of their choosing,
with what it printed and its exit status, and the check that a refusal is one line."""
from __future__ import annotations

import io
import os
import subprocess
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

from adhoc_torchrl import cli


def train(*args, cwd, run="run") -> subprocess.CompletedProcess:
    """The command line called in-process in ``cwd`` (``run``: its run directory, None for
    Hydra's default): its exit status and what it printed."""
    argv = [*args, *([f"hydra.run.dir={cwd}/{run}", f"hydra.sweep.dir={cwd}/sweep"] if run else [])]
    out, err, before = io.StringIO(), io.StringIO(), os.getcwd()
    os.chdir(cwd)
    try:
        with redirect_stdout(out), redirect_stderr(err):
            code = cli.train(argv)
    except SystemExit as exit:  # Hydra's own answers (--help)
        code = exit.code
    finally:
        os.chdir(before)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())


def refused_in_one_line(result: subprocess.CompletedProcess, message: str, cwd: Path) -> None:
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 1 and len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert message in lines[0], lines[0]
    assert "Traceback" not in result.stderr and not result.stdout
    assert not list(cwd.iterdir()), list(cwd.iterdir())  # nothing written
