//! `scenario compare A.mcap B.mcap [--json] [--report DIR]`: judge run B against run A as
//! the gate judges a run against its baseline, with the tolerances of B's
//! recorded scenario.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | B passes against A (improvements included) |
//! | 1 | B regressed |
//! | 2 | a file is not a readable recording |

use std::path::PathBuf;

use super::{CommandOutcome, Exit, Refusal, warn_if_cut};
use harness::gate::{Recorded, Verdict, compare, html, report};

/// Arguments of `scenario compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The earlier run: the baseline.
    a: PathBuf,
    /// The later run, judged with its own scenario's tolerances.
    b: PathBuf,
    /// Print one JSON object instead of the table: `{"scenario", "baseline", "now",
    /// "verdict", "regressions", "scores": […], "trace": {…}, "notes"}`.
    #[arg(long)]
    json: bool,
    /// Also write DIR/index.html: the two runs' traces overlaid, their
    /// difference and the scores' verdicts, on a self-contained page.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// With `--report`: also write the two plots as PNG files there.
    #[arg(long, requires = "report")]
    png: bool,
}

/// Compares the two recordings and prints the table.
pub fn run(args: Args) -> CommandOutcome {
    let (a, b) = Recorded::open(&args.a)
        .and_then(|a| Ok((a, Recorded::open(&args.b)?)))
        .map_err(Refusal::bad_input)?;
    warn_if_cut(&args.a, a.cut.as_ref());
    warn_if_cut(&args.b, b.cut.as_ref());
    let comparison = compare(&a.snapshot, &b);
    if args.json {
        println!("{}", report::comparison_json(&comparison));
    } else {
        print!("{}", report::text(&comparison));
    }
    if let Some(dir) = &args.report {
        let section = html::Section {
            name: &comparison.scenario,
            result: Ok(&comparison),
            changed_file: None,
            failed_run: None,
        };
        let sections = [section];
        let page = html::write(&sections, dir)
            .map_err(|e| Refusal::bad_input(format!("{}: {e}", dir.display())))?;
        eprintln!("wrote {}", page.display());
        if args.png {
            html::write_pngs(&sections, dir).map_err(Refusal::bad_input)?;
        }
    }
    Ok(match comparison.verdict() {
        Verdict::Regressed => Exit::RunFailed,
        _ => Exit::Ok,
    })
}
