//! `scenario plan SCENARIO [--json]`: solve a scenario's planning problem
//! alone (seed ch. 5), without simulating.

use super::{CommandOutcome, Exit, Refusal, resolve_scenario};
use harness::build::{arm_plan, plan_summary};
use harness::scenario::{self, ReferenceKind};
use harness::table::{Table, number};

/// Arguments of `scenario plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A scenario file or name in `scenarios/` with a planned reference.
    scenario: String,
    /// Print one JSON object: `{"tf_s", "iterations", "solve_time_s",
    /// "max_violation", "violation_at_knots", "violation_between_knots",
    /// "status"}` (violations as fractions of each constraint's scale).
    #[arg(long)]
    json: bool,
}

/// Plans the scenario's motion and prints the outcome. Exit code 0 when
/// the planner converged, 1 when it did not (the status says how it
/// stopped), 2 for a bad file or a reference that is not planned.
pub fn run(args: Args) -> CommandOutcome {
    let file = resolve_scenario(&args.scenario);
    let (scenario, source) = scenario::read(&file).map_err(Refusal::located)?;
    if scenario.reference.as_ref().map(|r| r.kind) != Some(ReferenceKind::Planned) {
        return Err(Refusal::bad_input(format!(
            "{}: the reference is not planned; allowed: [reference] kind = \"planned\" with a [plan] table",
            file.display()
        )));
    }
    let plan = arm_plan(&scenario)
        .map_err(|problem| Refusal::located(scenario::locate(&file, &source, vec![problem])))?;
    let planned = plan.planned();
    let report = &planned.solution.report;
    if args.json {
        println!("{}", plan_summary(planned));
    } else {
        let mut table = Table::new(&["", "dynamics", "bounds", "path"]);
        for (name, v) in [
            ("violation at knots", &report.at_knots),
            ("between knots", &report.between_knots),
        ] {
            table.row(vec![
                name.to_string(),
                number(v.dynamics),
                number(v.bounds),
                number(v.path),
            ]);
        }
        println!(
            "{}: t_f = {:.4} s, {} after {} iterations in {:.3} s",
            scenario.name,
            planned.solution.tf_s,
            report.status.as_str(),
            report.iterations,
            report.solve_time_s
        );
        print!("{}", table.render());
    }
    if report.status == models::planning::Status::Converged {
        return Ok(Exit::Ok);
    }
    Err(Refusal {
        message: format!(
            "{}: the planner stopped: {:?}",
            scenario.name, report.status
        ),
        exit: Exit::RunFailed,
    })
}
