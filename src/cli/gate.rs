//! `scenario gate [SCENARIO...] [--junit FILE] [--markdown FILE] [--report DIR] [--json]`:
//! rerun the gated scenarios and judge them against their baselines.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | every scenario passed (improvements included) |
//! | 1 | a scenario regressed |
//! | 2 | a scenario could not be run or compared: a bad scenario file, a failed run, a missing or unreadable baseline |

use std::path::{Path, PathBuf};

use super::interrupt::on_signals;
use super::{CommandOutcome, Exit, Refusal, SCENARIOS_DIR, scenario_files};
use harness::gate::{self, Checked, GateError, GateOptions, html, report};

/// Which scenarios, and where runs and baselines go: shared by `gate` and
/// `bless`.
#[derive(Debug, clap::Args)]
pub struct Selection {
    /// Scenario files or names in `scenarios/`; every gated scenario there if none.
    scenarios: Vec<String>,
    /// Folder of the numbered recordings.
    #[arg(long, default_value = "logs/runs")]
    runs_dir: PathBuf,
    /// Folder of the baselines.
    #[arg(long, default_value = "logs/baselines")]
    baselines: PathBuf,
}

impl Selection {
    /// The scenario files: those named, or every file in `scenarios/`.
    pub fn files(&self) -> Result<Vec<PathBuf>, Refusal> {
        scenario_files(&self.scenarios)
    }

    /// Whether a result is for a scenario to report: with none named, the
    /// scenarios without `[gate]` are left out.
    pub fn keeps<T>(&self, result: &Result<T, GateError>) -> bool {
        !self.scenarios.is_empty() || !matches!(result, Err(GateError::NotGated { .. }))
    }

    /// Where runs and baselines go; SIGINT and SIGTERM end the runs
    /// gracefully from now on.
    pub fn options(&self) -> GateOptions {
        GateOptions {
            runs_dir: self.runs_dir.clone(),
            baselines_dir: self.baselines.clone(),
            stop: on_signals(),
        }
    }
}

/// Arguments of `scenario gate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    selection: Selection,
    /// Also write the verdicts as JUnit XML (one test case per scenario).
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Also write the tables as Markdown (for a CI job summary).
    #[arg(long, value_name = "FILE")]
    markdown: Option<PathBuf>,
    /// Also write DIR/index.html: a self-contained page with a section per
    /// scenario, regressions first, each with the baseline's and the run's
    /// traces overlaid, their difference and the scores' verdicts.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// With `--report`: also write each scenario's two plots as PNG files
    /// there (rasterized in-process, no system tools).
    #[arg(long, requires = "report")]
    png: bool,
    /// Print one JSON object instead of the tables: `{"verdict", "summary",
    /// "scenarios": [{"scenario", "verdict", "scores": […], "trace": {…}, …}]}`.
    #[arg(long)]
    json: bool,
}

/// Reruns the scenarios in parallel, prints a table per scenario and a
/// summary, writes the reports asked for.
pub fn run(args: Args) -> CommandOutcome {
    let files = args.selection.files()?;
    let options = args.selection.options();
    let checked: Vec<Checked> = gate::check_all(&files, &options)
        .into_iter()
        .filter(|c| args.selection.keeps(&c.result))
        .collect();
    if checked.is_empty() {
        return Err(Refusal::bad_input(format!(
            "no gated scenario (one with a [gate] table) in {SCENARIOS_DIR}/"
        )));
    }
    print_results(&checked, args.json);
    let written = [
        (args.junit.as_ref(), report::junit(&checked)),
        (args.markdown.as_ref(), report::markdown(&checked)),
    ];
    let mut exit = exit_of(&checked);
    if options.stop.requested().is_some() {
        exit = Exit::Interrupted;
    }
    for (path, text) in written {
        let Some(path) = path else { continue };
        if let Err(e) = write(path, &text) {
            eprintln!("error: {}: {e}", path.display());
            exit = Exit::BadInput;
        }
    }
    if let Some(dir) = &args.report {
        let sections: Vec<html::Section> = checked.iter().map(html::Section::of).collect();
        match html::write(&sections, dir) {
            Ok(page) => eprintln!("wrote {}", page.display()),
            Err(e) => {
                eprintln!("error: {}: {e}", dir.display());
                exit = Exit::BadInput;
            }
        }
        if args.png
            && let Err(e) = html::write_pngs(&sections, dir)
        {
            eprintln!("error: {e}");
            exit = Exit::BadInput;
        }
    }
    Ok(exit)
}

fn print_results(checked: &[Checked], json: bool) {
    if json {
        println!("{}", report::json(checked));
        return;
    }
    for c in checked {
        match &c.result {
            Ok(comparison) => println!("{}", report::text(comparison)),
            Err(e) => eprintln!("error: {e}\n"),
        }
    }
    println!("{}", report::Summary::of(checked));
}

/// 2 if a scenario could not run, else 1 if one regressed, else 0.
fn exit_of(checked: &[Checked]) -> Exit {
    let summary = report::Summary::of(checked);
    if summary.errors > 0 {
        Exit::BadInput
    } else if summary.regressed > 0 {
        Exit::RunFailed
    } else {
        Exit::Ok
    }
}

/// Writes `text` to `path`, creating its folder.
fn write(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, text)
}
