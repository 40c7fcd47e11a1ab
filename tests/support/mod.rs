//! What the CLI tests share: whether a missing prerequisite fails or skips.

/// True when a test must fail, not skip, for a missing prerequisite (a graphics adapter,
/// ffmpeg, the Rerun SDK): under CI (`CI=true`) and under `scripts/test.sh`
/// (`CLIMB_STRICT=1`).
pub fn strict() -> bool {
    ["CI", "CLIMB_STRICT"]
        .iter()
        .any(|k| std::env::var(k).is_ok_and(|v| v == "true" || v == "1"))
}
