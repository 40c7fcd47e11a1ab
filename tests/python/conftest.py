"""Shared fixtures of the Python tests (run with `python3 -m pytest tests/python`).

The tests need the `climb` wheel installed (`pip install ./crates/climb-py`) and the CLI
(`target/release/climb`, built by `cargo test --workspace --release` or `cargo build --release`).
Without them the tests are skipped, except under CI=true, where a missing wheel or CLI fails.
"""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
IN_CI = os.environ.get("CI", "").lower() in ("true", "1", "yes")

try:
    import climb  # noqa: F401

    HAVE_CLIMB = True
except ImportError as e:  # pragma: no cover - depends on the set-up
    if IN_CI:
        raise RuntimeError(
            "CI=true but the Python package `climb` is not importable; "
            "install it with `pip install ./crates/climb-py`"
        ) from e
    HAVE_CLIMB = False
    collect_ignore_glob = ["test_*.py"]
    print(f"note: skipping the Python tests: `climb` is not importable ({e})")


def cli_path():
    """The `climb` binary of this checkout."""
    exe = os.environ.get("CLIMB") or str(ROOT / "target" / "release" / "climb")
    if not os.path.exists(exe):
        if IN_CI:
            pytest.fail(f"CI=true but the CLI {exe} is missing (cargo build --release)")
        pytest.skip(f"the CLI {exe} is not built")
    return exe


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def cli():
    return cli_path()


def run_cli(*args, check=True, cwd=ROOT):
    """Run the CLI; returns the CompletedProcess (text)."""
    env = dict(os.environ, NODEVICE_SELECT="1")
    p = subprocess.run(
        [cli_path(), *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env
    )
    if check and p.returncode != 0:
        raise AssertionError(f"climb {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p


def cli_error(*args, cwd=ROOT):
    """The CLI's error message (stderr without `error: `) for a failing command."""
    p = run_cli(*args, check=False, cwd=cwd)
    assert p.returncode != 0, f"climb {args} succeeded"
    k = p.stderr.rfind("error: ")
    assert k >= 0, p.stderr
    return p.stderr[k + len("error: ") :].strip()
