#!/usr/bin/env bash
# The `rerun` feature's test: climb-cli built with `--features rerun` writes a recording that
# tests/rerun_check.py reads with the Rerun Python SDK of the release that wrote it.
#   scripts/test-rerun.sh
# Installs that SDK (scripts/requirements-rerun.txt) into the test venv target/py-venv (made
# if missing), then runs the test with CLIMB_STRICT=1, so a missing SDK fails, never skips.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib.sh

need_venv
need_requirements scripts/requirements-rerun.txt
CLIMB_STRICT=1 CLIMB_PYTHON=$PWD/$PY cargo test --release -p climb-cli --features rerun --test rerun_cli
