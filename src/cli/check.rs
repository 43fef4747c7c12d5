//! `scenario check [SCENARIO...]`: read, validate and build scenarios
//! without running them.

use super::{CommandOutcome, Exit, scenario_files};
use harness::runner::check_file;

/// Arguments of `scenario check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario files or names in `scenarios/`; every scenario there if none.
    scenarios: Vec<String>,
}

/// Builds each scenario's run (its plant, FMU, controller, network,
/// reference, plan and scoring) and says which would be refused, and why.
/// Exit code 0 when every one builds, 2 otherwise.
pub fn run(args: Args) -> CommandOutcome {
    let files = scenario_files(&args.scenarios)?;
    let mut exit = Exit::Ok;
    for file in &files {
        match check_file(file) {
            Ok(scenario) => println!("ok {} ({})", scenario.name, file.display()),
            Err(e) => {
                eprintln!("{e}");
                exit = Exit::BadInput;
            }
        }
    }
    Ok(exit)
}
