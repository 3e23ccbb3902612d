"""Shared test helpers."""
from __future__ import annotations

from dataclasses import dataclass

import pytest

from haptic_sim import cli


@dataclass
class CliResult:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def run_cli(capsys, monkeypatch):
    """``run_cli(args, cwd=None)``: the ``haptic-sim`` entry point called in this process
    (cli.main; a subprocess would add only its 1.3 s of start-up), with its exit status and
    what it printed. .ci/installed runs the installed command itself."""

    def run(args, cwd=None) -> CliResult:
        if cwd is not None:
            monkeypatch.chdir(cwd)
        capsys.readouterr()
        try:
            rc = cli.main([str(a) for a in args])
        except SystemExit as exc:  # argparse and the bad-input paths exit
            rc = exc.code if isinstance(exc.code, int) else 1
        out = capsys.readouterr()
        return CliResult(rc, out.out, out.err)

    return run
