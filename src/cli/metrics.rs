//! `scenario metrics RUN.mcap [--json]`: rescoring a recorded run.

use std::path::PathBuf;

use super::{CommandOutcome, Exit, Refusal, open_recording};
use harness::runner::rescore;
use harness::scoring::scores_json;
use harness::table::{Table, number};

/// Arguments of `scenario metrics`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recorded run.
    run: PathBuf,
    /// Print one JSON object: `{"file", "signal", "target", "metrics": {name: value|null}, "units"}`.
    #[arg(long)]
    json: bool,
}

/// Rescores the run from the file alone and prints the scores.
pub fn run(args: Args) -> CommandOutcome {
    let (plan, scores) = open_recording(&args.run)
        .and_then(|recording| rescore(&recording))
        .map_err(Refusal::bad_input)?;
    let unit = plan.signal_unit.as_deref();
    let named = scores.named_in(unit);
    if args.json {
        let (metrics, units) = scores_json(&scores, unit);
        let out = serde_json::json!({
            "file": args.run.display().to_string(),
            "signal": plan.signal,
            "target": plan.target,
            "metrics": metrics,
            "units": units,
        });
        println!("{out}");
    } else {
        println!(
            "{}: {} against {}",
            args.run.display(),
            plan.signal,
            plan.target
        );
        let mut table = Table::new(&["score", "value", "unit"]);
        for (name, value, unit) in named {
            table.row(vec![name.to_string(), number(value), unit]);
        }
        print!("{}", table.render());
    }
    Ok(Exit::Ok)
}
