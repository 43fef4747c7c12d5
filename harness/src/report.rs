//! Reports a person would rather look at: SVG plots of a recorded run or of
//! a sweep's results, and one `index.html` embedding them with the scores.
//!
//! A run's report ([`run_report`]) plots, from the recording alone:
//!
//! - `response.svg`: the scored signal and what it follows;
//! - `tracking_error.svg`: response − target;
//! - `effort.svg`: every effort channel (the plan's `/tick.actuators` ports);
//! - `spectrum.svg`: the single-sided amplitude spectrum of the scored
//!   signal after the reference has arrived (mean removed, a plain DFT of
//!   at most [`SPECTRUM_SAMPLES`] samples from `t_end`).
//!
//! A sweep's report ([`sweep_report`]) plots every score over the completed
//! cases (`score-<name>.svg`, one point per case where it is defined, with
//! its 5th, 50th and 95th percentiles), and tabulates the distributions.

pub mod png;
mod svg;

use std::fmt::Write;
use std::path::{Path, PathBuf};

pub use svg::{Plot, Series, Style};

use crate::xml::escape;

use crate::gate::merge::{PERCENTILES, Report, merge};
use crate::gate::sweep::{CaseResult, ShardResults};
use crate::metrics::SCORES;
use crate::record::{Recording, topics};
use crate::runner::rescore;
use crate::table::number;

/// At most this many samples after the reference's end go into the spectrum.
pub const SPECTRUM_SAMPLES: usize = 4096;

/// Fewer samples than this after the reference's end give no spectrum.
pub const SPECTRUM_MIN_SAMPLES: usize = 16;

/// A time series longer than this is plotted every k-th sample.
pub const MAX_LINE_POINTS: usize = 20_000;

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The input is neither a recording nor a sweep's results.
    #[error("{}: {message}", path.display())]
    Input {
        /// The input.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A plot could not be rasterized.
    #[error("{}: {message}", path.display())]
    Png {
        /// The plot's SVG file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// The error of a failed read or write of `path`.
fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError {
    let path = path.to_path_buf();
    move |source| ReportError::Io { path, source }
}

/// Writes a PNG beside each SVG plot of `written` (`response.png` beside
/// `response.svg`, …, [`png::render`]); their paths.
pub fn write_pngs(written: &Written) -> Result<Vec<PathBuf>, ReportError> {
    written
        .plots
        .iter()
        .map(|svg| {
            let text = std::fs::read_to_string(svg).map_err(io(svg))?;
            let bytes = png::render(&text).map_err(|message| ReportError::Png {
                path: svg.clone(),
                message,
            })?;
            let path = svg.with_extension("png");
            std::fs::write(&path, bytes).map_err(io(&path))?;
            Ok(path)
        })
        .collect()
}

/// A written report.
#[derive(Debug, Clone)]
pub struct Written {
    /// The run's or sweep's name.
    pub name: String,
    /// The folder.
    pub dir: PathBuf,
    /// The SVG files, in the order the page shows them.
    pub plots: Vec<PathBuf>,
    /// The page.
    pub index: PathBuf,
}

/// What is reported on.
pub enum Input {
    /// A recorded run.
    Run(Recording),
    /// A sweep's results: its name, the distribution report and the cases.
    Sweep(Report, Vec<CaseResult>),
}

impl Input {
    /// Reads `path`: a folder of `shard-*-of-*.json` (a whole sweep), one
    /// shard's results, or a recording.
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let input_error = |message: String| ReportError::Input {
            path: path.to_path_buf(),
            message,
        };
        if path.is_dir() {
            let (report, cases) = merge(&[path]).map_err(|e| input_error(e.to_string()))?;
            return Ok(Input::Sweep(report, cases));
        }
        let recording_error = match Recording::open(path) {
            Ok(recording) => return Ok(Input::Run(recording)),
            Err(e) => e,
        };
        match ShardResults::read(path) {
            Ok(shard) => {
                let mut cases = shard.results;
                cases.sort_by_key(|c| c.case);
                let report = Report::of(&shard.sweep, &shard.sha256, &cases);
                Ok(Input::Sweep(report, cases))
            }
            Err(sweep_error) => {
                let is_json = path.extension().is_some_and(|e| e == "json");
                Err(input_error(format!(
                    "neither a recording nor a sweep's results ({})",
                    if is_json {
                        sweep_error.to_string()
                    } else {
                        recording_error.to_string()
                    }
                )))
            }
        }
    }

    /// The run's name (the recording's file stem) or the sweep's.
    pub fn name(&self) -> String {
        match self {
            Input::Run(recording) => recording
                .path()
                .file_stem()
                .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned()),
            Input::Sweep(report, _) => report.sweep.clone(),
        }
    }
}

/// Writes the report of `input` into `dir` (created if absent; files there
/// of the same names are replaced).
pub fn write(input: &Input, dir: &Path) -> Result<Written, ReportError> {
    match input {
        Input::Run(recording) => run_report(recording, dir),
        Input::Sweep(report, cases) => sweep_report(report, cases, dir),
    }
}

/// An axis label: `label (unit)`, or `label` alone for a signal without a
/// known unit.
pub fn in_unit(label: &str, unit: Option<&str>) -> String {
    match unit {
        Some(unit) if !unit.is_empty() => format!("{label} ({unit})"),
        _ => label.to_string(),
    }
}

/// Writes the report of a recorded run into `dir`.
pub fn run_report(recording: &Recording, dir: &Path) -> Result<Written, ReportError> {
    let bad = |e: crate::record::ReadError| ReportError::Input {
        path: recording.path().to_path_buf(),
        message: e.to_string(),
    };
    let (plan, scores) = rescore(recording).map_err(bad)?;
    let traces = plan.traces_from(recording).map_err(bad)?;
    let target_name = plan.target.to_string();
    let t = &traces.t_s;
    let marks = vec![
        (plan.motion_start_s, "start".to_string()),
        (plan.motion_end_s, "end".to_string()),
    ];

    let mut plots: Vec<(String, Plot, String)> = Vec::new();
    let unit = plan.signal_unit.as_deref();
    let mut response = Plot::new(
        "Reference and response",
        "time (s)",
        &in_unit(&plan.signal, unit),
    )
    .with(
        &target_name,
        decimate(t),
        decimate(&traces.target),
        Style::Line,
    )
    .with(
        &plan.signal,
        decimate(t),
        decimate(&traces.response),
        Style::Line,
    );
    response.marks = marks.clone();
    plots.push((
        "response.svg".to_string(),
        response,
        format!("{} against {target_name}", plan.signal),
    ));

    let error: Vec<f64> = traces
        .response
        .iter()
        .zip(&traces.target)
        .map(|(y, r)| y - r)
        .collect();
    let error_axis = in_unit("response − target", unit);
    let mut tracking = Plot::new("Tracking error", "time (s)", &error_axis).with(
        "error",
        decimate(t),
        decimate(&error),
        Style::Line,
    );
    tracking.marks = marks.clone();
    tracking.rules = vec![(0.0, String::new())];
    plots.push((
        "tracking_error.svg".to_string(),
        tracking,
        format!("{} − {target_name}", plan.signal),
    ));

    let mut effort = Plot::new("Effort", "time (s)", "N·m");
    let mut names = Vec::new();
    for port in &plan.effort_ports {
        let (_, vectors) = recording.vectors(topics::ACTUATORS, port).map_err(bad)?;
        let joints = vectors.first().map_or(0, Vec::len);
        names.extend((0..joints).map(|i| format!("{}.{port}[{i}]", topics::ACTUATORS)));
    }
    for (k, channel) in traces.effort.iter().enumerate() {
        let name = names
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("effort {k}"));
        effort = effort.with(&name, decimate(t), decimate(channel), Style::Line);
    }
    effort.marks = marks;
    plots.push((
        "effort.svg".to_string(),
        effort,
        format!("{} effort channel(s)", traces.effort.len()),
    ));

    let after: Vec<usize> = (0..t.len())
        .filter(|&k| t[k] >= plan.motion_end_s)
        .take(SPECTRUM_SAMPLES)
        .collect();
    let mut notes = Vec::new();
    if after.len() >= SPECTRUM_MIN_SAMPLES {
        let first = after[0];
        let last = after[after.len() - 1];
        let dt = (t[last] - t[first]) / (after.len() - 1) as f64;
        let samples: Vec<f64> = after.iter().map(|&k| traces.response[k]).collect();
        let (f, amplitude) = spectrum(&samples, dt);
        let peak = f
            .iter()
            .zip(&amplitude)
            .skip(1)
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(f64::NAN, |(f, _)| *f);
        // Show the band that holds the vibration: up to 1.5× the highest
        // frequency with at least 1 % of the largest amplitude.
        let largest = amplitude.iter().skip(1).copied().fold(0.0, f64::max);
        let band = f
            .iter()
            .zip(&amplitude)
            .filter(|(_, a)| **a >= 0.01 * largest)
            .map(|(f, _)| *f)
            .fold(f.get(10).copied().unwrap_or(0.0), f64::max);
        let mut plot = Plot::new(
            &format!("Residual vibration spectrum (peak {} Hz)", number(peak)),
            "frequency (Hz)",
            "amplitude",
        )
        .with(&plan.signal, f, amplitude, Style::Line);
        plot.x_max = Some(1.5 * band);
        plots.push((
            "spectrum.svg".to_string(),
            plot,
            format!(
                "{} from t = {} s: {} samples, Δf = {} Hz, mean removed, largest at {} Hz",
                plan.signal,
                number(t[first]),
                samples.len(),
                number(1.0 / (samples.len() as f64 * dt)),
                number(peak)
            ),
        ));
    } else {
        notes.push(format!(
            "No spectrum: {} samples after the reference's end (t = {} s), fewer than {SPECTRUM_MIN_SAMPLES}.",
            after.len(),
            number(plan.motion_end_s)
        ));
    }

    let mut table = String::from(
        "<table>\n<tr><th>score</th><th>value</th><th>unit</th><th>what it measures</th></tr>\n",
    );
    for (score, value) in SCORES.iter().zip(scores.values()) {
        let _ = writeln!(
            table,
            "<tr><td>{}</td><td class=\"n\">{}</td><td>{}</td><td>{}</td></tr>",
            escape(score.name),
            number(value),
            escape(&score.unit_for(plan.signal_unit.as_deref())),
            escape(score.meaning)
        );
    }
    table.push_str("</table>\n");
    let name = recording
        .path()
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    let intro = format!(
        "<p>Recording <code>{}</code>: <code>{}</code> against <code>{}</code>, motion from {} s to {} s.</p>\n",
        escape(&recording.path().display().to_string()),
        escape(&plan.signal),
        escape(&target_name),
        number(plan.motion_start_s),
        number(plan.motion_end_s)
    );
    write_all(
        dir,
        &format!("run {name}"),
        &name,
        &intro,
        &table,
        &notes,
        plots,
    )
}

/// Writes the report of a sweep's results into `dir`: a plot per score
/// over the completed cases and the table of distributions.
pub fn sweep_report(
    report: &Report,
    cases: &[CaseResult],
    dir: &Path,
) -> Result<Written, ReportError> {
    let completed: Vec<&CaseResult> = cases.iter().filter(|c| c.completed).collect();
    let mut plots = Vec::new();
    let mut notes = Vec::new();
    for (k, distribution) in report.scores.iter().enumerate() {
        let (x, y): (Vec<f64>, Vec<f64>) = completed
            .iter()
            .map(|c| (c.case as f64, c.scores.named()[k].1))
            .filter(|(_, v)| !v.is_nan())
            .unzip();
        if x.is_empty() {
            notes.push(format!(
                "{}: not defined in any completed case.",
                distribution.name
            ));
            continue;
        }
        let mut plot = Plot::new(
            &format!("{} over {} cases", distribution.name, x.len()),
            "case",
            &format!("{} ({})", distribution.name, distribution.unit),
        )
        .with(&distribution.name, x, y, Style::Points);
        plot.rules = PERCENTILES
            .iter()
            .zip(&distribution.percentiles)
            .filter_map(|(p, v)| v.map(|v| (v, format!("p{p}"))))
            .collect();
        let caption = format!(
            "{}: {} cases defined, {} not; worst {}",
            distribution.name,
            distribution.defined,
            distribution.undefined,
            distribution.worst.as_ref().map_or("—".into(), |w| format!(
                "{} ({})",
                w.name,
                number(w.value)
            ))
        );
        plots.push((format!("score-{}.svg", distribution.name), plot, caption));
    }
    let cell = |v: Option<f64>| v.map_or("—".into(), number);
    let mut table = String::from("<table>\n<tr><th>score</th><th>unit</th><th>n</th><th>min</th>");
    for p in PERCENTILES {
        let _ = write!(table, "<th>p{p}</th>");
    }
    table.push_str("<th>max</th><th>mean</th><th>worst case</th></tr>\n");
    for s in &report.scores {
        let _ = write!(
            table,
            "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>",
            escape(&s.name),
            escape(&s.unit),
            s.defined,
            cell(s.min)
        );
        for p in &s.percentiles {
            let _ = write!(table, "<td class=\"n\">{}</td>", cell(*p));
        }
        let _ = writeln!(
            table,
            "<td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            cell(s.max),
            cell(s.mean),
            s.worst.as_ref().map_or("—".into(), |w| escape(&w.name))
        );
    }
    table.push_str("</table>\n");
    for f in &report.failed {
        notes.push(format!("failed: {}: {}", f.name, f.failure));
    }
    let intro = format!(
        "<p>Sweep <code>{}</code> (sha256 <code>{}</code>): {} cases, {} completed, {} failed.</p>\n",
        escape(&report.sweep),
        escape(&report.sha256),
        report.cases,
        report.completed,
        report.failed.len()
    );
    write_all(
        dir,
        &format!("sweep {}", report.sweep),
        &report.sweep,
        &intro,
        &table,
        &notes,
        plots,
    )
}

/// Writes the plots and the page.
fn write_all(
    dir: &Path,
    title: &str,
    name: &str,
    intro: &str,
    table: &str,
    notes: &[String],
    plots: Vec<(String, Plot, String)>,
) -> Result<Written, ReportError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut page = format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>settle report: {title}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 900px; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
th, td {{ border: 1px solid #ccc; padding: 2px 8px; text-align: left; }}
td.n {{ text-align: right; font-family: monospace; }}
figure {{ margin: 1.5em 0; }}
img {{ max-width: 100%; border: 1px solid #eee; }}
</style>
</head>
<body>
<h1>settle report: {title}</h1>
{intro}{table}"#,
        title = escape(title),
    );
    for note in notes {
        let _ = writeln!(page, "<p class=\"note\">{}</p>", escape(note));
    }
    let mut files = Vec::new();
    for (file, plot, caption) in plots {
        let path = dir.join(&file);
        std::fs::write(&path, plot.svg()).map_err(io(&path))?;
        let _ = writeln!(
            page,
            "<figure><img src=\"{file}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            escape(&plot.title),
            escape(&caption)
        );
        files.push(path);
    }
    page.push_str("</body>\n</html>\n");
    let index = dir.join("index.html");
    std::fs::write(&index, page).map_err(io(&index))?;
    Ok(Written {
        name: name.to_string(),
        dir: dir.to_path_buf(),
        plots: files,
        index,
    })
}

/// Every sample when there are at most [`MAX_LINE_POINTS`], else every
/// k-th (k the smallest that brings them under it).
fn decimate(values: &[f64]) -> Vec<f64> {
    let stride = values.len().div_ceil(MAX_LINE_POINTS).max(1);
    values.iter().step_by(stride).copied().collect()
}

/// The single-sided amplitude spectrum of `samples` taken every `dt` s, mean
/// removed: frequencies `k/(n·dt)` for `k = 0..=n/2` and amplitudes
/// `|X_k|·2/n` (`|X_0|/n`, and `|X_{n/2}|/n` for even `n`), by a plain DFT,
/// so that a sinusoid of amplitude A at a bin frequency reads A.
pub fn spectrum(samples: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = samples.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let mean = samples.iter().sum::<f64>() / n as f64;
    let x: Vec<f64> = samples.iter().map(|v| v - mean).collect();
    let (cos, sin): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|j| {
            let phase = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            (phase.cos(), phase.sin())
        })
        .unzip();
    let half = n / 2;
    let mut f = Vec::with_capacity(half + 1);
    let mut amplitude = Vec::with_capacity(half + 1);
    for k in 0..=half {
        let (mut re, mut im) = (0.0, 0.0);
        let mut index = 0usize;
        for v in &x {
            re += v * cos[index];
            im -= v * sin[index];
            index = (index + k) % n;
        }
        let scale = if k == 0 || (n.is_multiple_of(2) && k == half) {
            1.0
        } else {
            2.0
        };
        f.push(k as f64 / (n as f64 * dt));
        amplitude.push(scale * re.hypot(im) / n as f64);
    }
    (f, amplitude)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sinusoid_at_a_bin_reads_its_amplitude_at_its_frequency() {
        let dt = 0.001;
        let n = 1000;
        let samples: Vec<f64> = (0..n)
            .map(|j| 3.0 + 0.5 * (2.0 * std::f64::consts::PI * 25.0 * j as f64 * dt).sin())
            .collect();
        let (f, a) = spectrum(&samples, dt);
        assert_eq!(f.len(), n / 2 + 1);
        let (k, peak) = a
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(y.1))
            .unwrap();
        assert!((f[k] - 25.0).abs() < 1e-9, "{}", f[k]);
        assert!((peak - 0.5).abs() < 1e-9, "{peak}");
        assert!(a[0] < 1e-9);
    }

    #[test]
    fn decimation_keeps_short_series_whole() {
        let v: Vec<f64> = (0..1000).map(f64::from).collect();
        assert_eq!(decimate(&v).len(), 1000);
        let long: Vec<f64> = (0..50_000).map(f64::from).collect();
        assert!(decimate(&long).len() <= MAX_LINE_POINTS);
    }
}
