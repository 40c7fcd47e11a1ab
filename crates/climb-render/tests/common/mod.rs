//! Shared by the GPU tests: an adapter, or a skip that CI turns into a failure.

use climb_render::{BackendPreference, Renderer, RendererOptions};
use std::path::PathBuf;

#[path = "../../../../tests/support/mod.rs"]
mod support;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A renderer on `backend`; `None` (the test is skipped, with a note) when this machine has no
/// such adapter, except under CI (`CI=true`) or `CLIMB_STRICT=1`, where a missing adapter fails the test.
pub fn renderer(backend: BackendPreference, options: RendererOptions) -> Option<Renderer> {
    match Renderer::new(&RendererOptions { backend, ..options }) {
        Ok(r) => Some(r),
        Err(e) => {
            if support::strict() {
                panic!("strict (CI or CLIMB_STRICT) and no {backend:?} adapter: {e}");
            }
            eprintln!("skipped: no {backend:?} adapter ({e})");
            None
        }
    }
}
