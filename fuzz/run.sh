#!/usr/bin/env bash
# Fuzz every reader for SECONDS each (default 60) with the in-repo mutation fuzzer
# (fuzz/fuzz.rs; stable Rust, no cargo-fuzz). Prints one JSON line of counts per target and a
# total; exits 1 on any panic, hang or crash, whose inputs are left in fuzz/regressions/<target>/
# (commit them: `cargo test` replays them). CLIMB_FUZZ_TARGETS=scene,urdf picks targets.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
# One test binary of climb-cli: the build shares the workspace's release artefacts.
cargo test --release -p climb-cli --test fuzz --no-run
CLIMB_FUZZ_SECONDS="$seconds" cargo test --release -p climb-cli --test fuzz
