//! `scenario recover RUN.mcap [--out FILE]`: what a recording cut short
//! holds, written to a complete file.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{CommandOutcome, Exit, Refusal};
use harness::record::{create_new_file, is_complete, salvage};

/// Arguments of `scenario recover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recording cut short.
    run: PathBuf,
    /// Write to this file (it must not exist); `RUN-recovered.mcap` beside
    /// the input if absent.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Writes every complete record of the recording (schemas, channels,
/// messages, metadata, attachments) up to its last complete chunk to a
/// new, indexed file whose `outcome` says `interrupted`; the input is never
/// written to. A recording that is complete is left alone.
pub fn run(args: Args) -> CommandOutcome {
    let bytes = std::fs::read(&args.run)
        .map_err(|e| Refusal::bad_input(format!("{}: {e}", args.run.display())))?;
    if is_complete(&bytes) {
        eprintln!("{} is complete: nothing to recover", args.run.display());
        return Ok(Exit::Ok);
    }
    let out = args.out.unwrap_or_else(|| recovered_path(&args.run));
    if out.exists() {
        return Err(Refusal::bad_input(format!(
            "{} exists; recover never overwrites a file",
            out.display()
        )));
    }
    let (repaired, cut) =
        salvage(&bytes).map_err(|e| Refusal::bad_input(format!("{}: {e}", args.run.display())))?;
    create_new_file(&out)
        .and_then(|mut file| file.write_all(&repaired))
        .map_err(|e| Refusal::bad_input(format!("{}: {e}", out.display())))?;
    println!("{}: {cut}", args.run.display());
    println!("recovered into {}", out.display());
    Ok(Exit::Ok)
}

/// `dir/name-recovered.mcap` for `dir/name.mcap`.
fn recovered_path(run: &Path) -> PathBuf {
    let stem = run
        .file_stem()
        .map_or("run".into(), |s| s.to_string_lossy());
    run.with_file_name(format!("{stem}-recovered.mcap"))
}
