//! `climb statics` (not yet written: owned by the issue that adds it).

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Arguments of this subcommand.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    rest: Vec<String>,
}

pub fn run(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`climb statics` is not available yet")
}
