//! `scenario report RUN.mcap|SWEEP_DIR_OR_JSON [--out DIR] [--png]`: SVG
//! plots (and PNG pictures of them) and one HTML page of a recorded run or
//! a sweep's results.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | the report is written |
//! | 2 | the file is neither a recording nor a sweep's results, or the report could not be written |

use std::path::{Path, PathBuf};

use super::{CommandOutcome, Exit, Refusal, warn_if_cut};
use harness::report::{Input, write, write_pngs};

/// Where reports go by default, relative to the working directory.
const REPORTS_DIR: &str = "logs/reports";

/// Arguments of `scenario report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A recorded run (`.mcap`), a sweep's results (`shard-i-of-n.json`) or
    /// a folder of them (every shard of one sweep).
    input: PathBuf,
    /// The report's folder; default `logs/reports/<run or sweep name>/`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write each plot as a PNG beside its SVG (rasterized in-process,
    /// no system tools).
    #[arg(long)]
    png: bool,
}

/// Writes the report and prints the files written.
pub fn run(args: Args) -> CommandOutcome {
    let written = Input::read(&args.input).and_then(|input| {
        if let Input::Run(recording) = &input {
            warn_if_cut(&args.input, recording.cut());
        }
        let dir = args
            .out
            .clone()
            .unwrap_or_else(|| Path::new(REPORTS_DIR).join(input.name()));
        write(&input, &dir)
    });
    let written = written.map_err(Refusal::bad_input)?;
    let pngs = match args.png {
        true => write_pngs(&written).map_err(Refusal::bad_input)?,
        false => Vec::new(),
    };
    for plot in written.plots.iter().chain(&pngs) {
        println!("{}", plot.display());
    }
    println!("{}", written.index.display());
    Ok(Exit::Ok)
}
