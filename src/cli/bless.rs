//! `scenario bless [SCENARIO...]`: rerun gated scenarios and rewrite their
//! baselines on purpose, printing what changed.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | every baseline was written |
//! | 2 | a scenario could not be run (a bad file, a failed run, no `[gate]` table); its baseline is left as it was |

use super::gate::Selection;
use super::{CommandOutcome, Exit};
use harness::gate::{self, Blessed, report};

/// Arguments of `scenario bless`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    selection: Selection,
}

/// Reruns the scenarios in parallel and writes their baselines.
pub fn run(args: Args) -> CommandOutcome {
    let files = args.selection.files()?;
    let mut exit = Exit::Ok;
    let options = args.selection.options();
    let results = gate::bless_all(&files, &options);
    for result in results.into_iter().filter(|r| args.selection.keeps(r)) {
        match result {
            Ok(blessed) => print!("{}", describe(&blessed)),
            Err(e) => {
                eprintln!("error: {e}");
                exit = Exit::BadInput;
            }
        }
    }
    if options.stop.requested().is_some() {
        exit = Exit::Interrupted;
    }
    Ok(exit)
}

/// What blessing did: a new baseline, an unchanged one, or the changes.
fn describe(blessed: &Blessed) -> String {
    let (name, path) = (&blessed.name, blessed.path.display());
    let Some(previous) = &blessed.previous else {
        return format!("{name}: new baseline {path}\n");
    };
    let changes = report::changes(previous);
    if changes.is_empty() {
        return format!("{name}: unchanged {path}\n");
    }
    let mut out = format!("{name}: rewrote {path}\n");
    for line in changes {
        out.push_str(&format!("  {line}\n"));
    }
    out
}
