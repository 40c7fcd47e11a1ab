#!/usr/bin/env bash
# Fuzz every reader for SECONDS each (default 60) with the in-repo mutation fuzzer
# (fuzz/fuzz.rs; stable Rust, no cargo-fuzz). Prints one JSON line of counts per target and a
# total; exits 1 on any panic, hang or crash, whose inputs are left in fuzz/regressions/<target>/
# (commit them: `cargo test` replays them). CLIMB_FUZZ_TARGETS=scene,urdf picks targets.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
# One test binary of climb-cli, built with the workspace's features (`--workspace`, as the
# README's test command builds): `-p climb-cli` alone resolves other features for some
# dependencies and rebuilt them, 6-7 min of CI.
cargo test --release --workspace --test fuzz --no-run
CLIMB_FUZZ_SECONDS="$seconds" cargo test --release --workspace --test fuzz
