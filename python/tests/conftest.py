"""Shared fixtures: the build folder's programs (CTest sets TAXIRL_BINARY_DIR and PYTHONPATH;
the README shows the command) and a pure-Python reference of the rules of SPEC 1-2."""
import os
import pathlib
import subprocess

import pytest

BINARY_DIR = pathlib.Path(os.environ.get("TAXIRL_BINARY_DIR", pathlib.Path(__file__).parents[2] / "build"))
SOURCE_DIR = pathlib.Path(os.environ.get("TAXIRL_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
# Every program a test runs is given this long, then killed (subprocess.run reaps it).
PROGRAM_TIMEOUT_SECONDS = 120


def program(*parts: str) -> pathlib.Path:
    path = BINARY_DIR.joinpath(*parts)
    if not path.exists():
        pytest.fail(f"required the program {path} (build it: cmake --build build), not found")
    return path


def run_program(args, stdin_text: str = "") -> str:
    result = subprocess.run([str(a) for a in args], input=stdin_text, capture_output=True,
                            text=True, timeout=PROGRAM_TIMEOUT_SECONDS)
    assert result.returncode == 0, f"{args} exited {result.returncode}: {result.stderr}"
    return result.stdout


@pytest.fixture(scope="session")
def reference_program() -> pathlib.Path:
    return program("python", "taxirl_trajectory_reference")


@pytest.fixture(scope="session")
def taxi_program() -> pathlib.Path:
    return program("deploy", "taxi")
