"""Shared fixtures of the Python tests (`scripts/test.sh` sets them up and runs them).

The tests need the `climb` wheel installed and the CLI (`target/release/climb`, built by
`cargo test --workspace --release` or `cargo build --release`). Run by hand without them, the
tests are skipped; under `scripts/test.sh` (CLIMB_STRICT=1) or CI (CI=true) a missing wheel
or CLI fails, with what to install.
"""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
# A missing prerequisite fails instead of skipping: under CI and under scripts/test.sh.
STRICT = any(os.environ.get(k, "").lower() in ("true", "1", "yes") for k in ("CI", "CLIMB_STRICT"))

# The test tools themselves: a missing one is an error that says how to get them.
for _tool in ("numpy", "matplotlib"):
    try:
        __import__(_tool)
    except ImportError as e:  # pragma: no cover - depends on the set-up
        raise RuntimeError(
            f"the Python tests need {_tool}: scripts/test.sh installs the test tools into "
            "target/py-venv (or `pip install -r scripts/requirements-test.txt`)"
        ) from e

try:
    import climb  # noqa: F401

    HAVE_CLIMB = True
except ImportError as e:  # pragma: no cover - depends on the set-up
    if STRICT:
        raise RuntimeError(
            "strict (CI or CLIMB_STRICT) but the Python package `climb` is not importable; "
            "scripts/test.sh builds and installs it (or `pip install ./crates/climb-py`)"
        ) from e
    HAVE_CLIMB = False
    collect_ignore_glob = ["test_*.py"]
    print(f"note: skipping the Python tests: `climb` is not importable ({e})")


def cli_path():
    """The `climb` binary of this checkout."""
    exe = os.environ.get("CLIMB") or str(ROOT / "target" / "release" / "climb")
    if not os.path.exists(exe):
        if STRICT:
            pytest.fail(f"strict (CI or CLIMB_STRICT) but the CLI {exe} is missing "
                        "(cargo build --release)")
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
