//! `scenario sweep FILE [--shard i/n] [--out DIR] [--json]`: run a sweep's
//! cases (or one shard of them) in parallel.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | every case ran to its end |
//! | 1 | a case's run failed (it is in the results, and left out of the distributions) |
//! | 2 | bad input: the sweep file, its scenario, a case, an argument |

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};

use super::interrupt::on_signals;
use super::{CommandOutcome, Exit, Refusal};
use harness::cosim::Stop;
use harness::gate::GateError;
use harness::gate::merge::Report;
use harness::gate::sweep::{Shard, ShardResults, Sweep};

/// Arguments of `scenario sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The sweep file.
    file: PathBuf,
    /// Run only shard i of n (every case k with k mod n = i − 1).
    #[arg(long, default_value_t = Shard::ALL)]
    shard: Shard,
    /// Folder of the results (`shard-i-of-n.json`) and recordings (`runs/`);
    /// default `logs/sweeps/<sweep name>`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object instead of the table: `{"results": FILE, "report": {…}}`.
    #[arg(long)]
    json: bool,
}

/// Runs the shard, writes its results and prints the distribution of its scores.
pub fn run(args: Args) -> CommandOutcome {
    let stop = on_signals();
    let (path, results) = sweep(&args, &stop).map_err(|e| match e {
        GateError::Stopped { .. } => Refusal::interrupted(e),
        e => Refusal::bad_input(e),
    })?;
    let report = Report::of(&results.sweep, &results.sha256, &results.results);
    if args.json {
        println!("{}", serde_json::json!({"results": path, "report": report}));
    } else {
        print!("{}", report.text());
        println!("results {}", path.display());
    }
    Ok(if report.failed.is_empty() {
        Exit::Ok
    } else {
        Exit::RunFailed
    })
}

fn sweep(args: &Args, stop: &Stop) -> Result<(PathBuf, ShardResults), GateError> {
    let sweep = Sweep::load(&args.file)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("logs/sweeps").join(&sweep.name));
    let count = sweep
        .cases()
        .iter()
        .filter(|c| args.shard.has(c.index))
        .count();
    let bar =
        ProgressBar::new(count as u64).with_message(format!("{} shard {}", sweep.name, args.shard));
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} cases, {elapsed} (eta {eta})")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let results = sweep.run(args.shard, &out, &|| bar.inc(1), stop);
    bar.finish_and_clear();
    let results = results?;
    Ok((results.write(&out)?, results))
}
