#!/usr/bin/env bash
# The test command: the Rust tests and the Python tests, each with its own set-up.
#   scripts/test.sh
# Installs what a fresh machine lacks (it needs a Rust toolchain and Python 3):
# - Debian packages for off-screen rendering (Mesa's lavapipe and llvmpipe) and the video
#   (ffmpeg), as root or through `sudo -n`; otherwise it names them and exits 1;
# - a virtual environment target/py-venv with the Python test tools from PyPI
#   (scripts/requirements-test.txt), reinstalled only when that file changes;
# - the `climb` wheel, built by maturin into target/wheels and installed into the venv when
#   its content changed.
# Then runs `cargo test --workspace --release` and `pytest tests/python` with CLIMB_STRICT=1:
# a test whose prerequisite is missing (a graphics adapter, ffmpeg, the wheel) fails with a
# message saying what to install instead of skipping.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib.sh

need_debs mesa-vulkan-drivers libegl1 libegl-mesa0 libgl1-mesa-dri ffmpeg
need_venv
need_requirements scripts/requirements-test.txt

# The wheel: maturin rebuilds only what changed; the venv reinstalls only a changed wheel.
rm -f target/wheels/climb-*.whl
"$VENV/bin/maturin" build --release --quiet -m crates/climb-py/Cargo.toml -o target/wheels
CLIMB_WHEEL=$(ls target/wheels/climb-*.whl)
stamp=$VENV/.climb-wheel.sha256
digest=$(wheel_digest "$CLIMB_WHEEL")
if [ "$(cat "$stamp" 2>/dev/null)" != "$digest" ]; then
  "$PY" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$CLIMB_WHEEL"
  echo "$digest" >"$stamp"
fi

export CLIMB_STRICT=1 CLIMB_WHEEL
cargo test --workspace --release
"$PY" -m pytest tests/python
