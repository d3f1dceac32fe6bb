"""Shared fixtures: the repository root and the CLI binary the results are compared with."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _binary() -> pathlib.Path:
    env = os.environ.get("SQUEAL_BIN")
    if env:
        return pathlib.Path(env)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "squeal"


@pytest.fixture(scope="session")
def cli():
    """Run the release `squeal` binary (built by `cargo build --release`) from the root."""
    exe = _binary()
    if not exe.exists():
        pytest.fail(f"{exe} not found: run `cargo build --release` first (or set SQUEAL_BIN)")

    def run(*args, check=True):
        p = subprocess.run([str(exe), *map(str, args)], cwd=ROOT, capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"squeal {' '.join(map(str, args))} failed ({p.returncode}): {p.stderr}")
        return p

    return run


@pytest.fixture(autouse=True)
def _in_root(monkeypatch):
    """Relative scene paths as the CLI sees them (summary.json records the path given)."""
    monkeypatch.chdir(ROOT)
