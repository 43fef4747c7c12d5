//! `scenario merge DIR... [--json]`: join the shards of a sweep into one
//! report.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | the report |
//! | 2 | the shards do not make one whole sweep (a case missing or twice, different sweeps), or a file is unreadable |

use std::path::{Path, PathBuf};

use super::{CommandOutcome, Exit, Refusal};
use harness::gate::merge::merge;

/// Arguments of `scenario merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folders holding `shard-i-of-n.json` files (from `scenario sweep --out`).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Print the report as one JSON object: `{"sweep", "sha256", "cases", "completed",
    /// "failed", "scores": [{"name", "unit", "defined", "undefined", "min", "percentiles",
    /// "max", "mean", "worst"}]}`.
    #[arg(long)]
    json: bool,
}

/// Merges the shards and prints the report.
pub fn run(args: Args) -> CommandOutcome {
    let dirs: Vec<&Path> = args.dirs.iter().map(PathBuf::as_path).collect();
    let (report, _) = merge(&dirs).map_err(Refusal::bad_input)?;
    if args.json {
        println!("{}", serde_json::json!(report));
    } else {
        print!("{}", report.text());
    }
    Ok(Exit::Ok)
}
