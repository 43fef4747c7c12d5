//! `scenario list`: the bundled scenarios, one line each.

use std::path::Path;

use super::{CommandOutcome, Exit, Refusal, SCENARIOS_DIR};
use harness::scenario;
use harness::table::Table;

/// Arguments of `scenario list`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Lists the scenarios in `scenarios/`, with their descriptions; a file
/// that does not load is listed with its error.
pub fn run(_args: Args) -> CommandOutcome {
    let files = scenario::discover(Path::new(SCENARIOS_DIR))
        .map_err(|e| Refusal::bad_input(format!("cannot read {SCENARIOS_DIR}/: {e}")))?;
    let mut table = Table::new(&["scenario", "description"]);
    let mut exit = Exit::Ok;
    for file in files {
        match scenario::load(&file) {
            Ok(s) => table.row(vec![s.name, s.description]),
            Err(e) => {
                eprintln!("{e}");
                table.row(vec![
                    file.display().to_string(),
                    "(does not load: see above)".into(),
                ]);
                exit = Exit::BadInput;
            }
        }
    }
    print!("{}", table.render());
    Ok(exit)
}
