//! The gate's verdicts as one self-contained HTML page (`scenario gate
//! --report DIR`, `scenario compare A B --report DIR`): a section per
//! scenario, regressions first, each with the baseline's trace and the new
//! run's overlaid, their difference against the trace's tolerance band,
//! the score table with every verdict, the notes, the scenario file when it
//! changed since the baseline, and links to the files compared. The plots
//! are inline SVG; the page has no script and loads nothing. The
//! recordings of the scenarios that regressed or whose run failed, and the
//! baselines they were judged against, are copied beside the page
//! (`runs/`, `baselines/`) and linked there, so the folder alone is what a
//! reviewer needs: a CI artifact that opens on any machine.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use super::report::{HEADER, rows, signal_unit, verdict_word};
use super::{Checked, Comparison, GateError, Trace, Verdict};
use crate::report::{Plot, Style, in_unit};
use crate::table::number;
use crate::xml::escape;

/// The page's file in its folder.
pub const INDEX: &str = "index.html";

/// A trace longer than this is drawn every k-th sample.
const MAX_DRAWN: usize = 20_000;

/// One scenario on the page.
pub struct Section<'a> {
    /// The scenario's name.
    pub name: &'a str,
    /// Its comparison, or why there is none.
    pub result: Result<&'a Comparison, String>,
    /// The scenario file's text, shown when it changed since the baseline.
    pub changed_file: Option<(PathBuf, String)>,
    /// The recording of a run that failed (no comparison).
    pub failed_run: Option<PathBuf>,
}

impl<'a> Section<'a> {
    /// The section of a scenario the gate checked; the scenario file is
    /// shown if it changed since the baseline.
    pub fn of(checked: &'a Checked) -> Self {
        let changed_file = checked.result.as_ref().ok().and_then(|c| {
            let file = c.changed_file.as_ref()?;
            Some((file.clone(), std::fs::read_to_string(file).ok()?))
        });
        let failed_run = match &checked.result {
            Err(GateError::RunFailed { recording, .. }) => Some(recording.clone()),
            _ => None,
        };
        Section {
            name: &checked.name,
            result: checked.result.as_ref().map_err(ToString::to_string),
            changed_file,
            failed_run,
        }
    }

    /// The files a reviewer of this section needs beside the page, each
    /// with the folder it goes to: the run and the baseline compared if it
    /// regressed, the recording of a run that failed.
    fn kept(&self) -> Vec<(&Path, &'static str)> {
        match (&self.result, &self.failed_run) {
            (Ok(c), _) if c.verdict() == Verdict::Regressed => {
                vec![
                    (c.now.as_path(), "runs"),
                    (c.baseline.as_path(), "baselines"),
                ]
            }
            (Err(_), Some(run)) => vec![(run.as_path(), "runs")],
            _ => Vec::new(),
        }
    }

    /// Where the section stands on the page: regressions, then scenarios
    /// that could not be judged, then improvements, then passes.
    fn rank(&self) -> u8 {
        match &self.result {
            Ok(c) if c.verdict() == Verdict::Regressed => 0,
            Err(_) => 1,
            Ok(c) if c.verdict() == Verdict::Improved => 2,
            Ok(_) => 3,
        }
    }
}

/// Writes the page of `sections` to `dir/index.html` (the folder made if
/// absent), with the files its reviewers need copied beside it; its path.
///
/// # Errors
///
/// The folder or a file could not be written.
pub fn write(sections: &[Section], dir: &Path) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let mut copies = Vec::new();
    for (file, folder) in sections.iter().flat_map(Section::kept) {
        let Some(name) = file.file_name() else {
            continue;
        };
        let copy = dir.join(folder).join(name);
        std::fs::create_dir_all(dir.join(folder))?;
        std::fs::copy(file, &copy)?;
        copies.push((file.to_path_buf(), copy));
    }
    let path = dir.join(INDEX);
    std::fs::write(&path, page(sections, dir, &copies))?;
    Ok(path)
}

/// Writes each compared section's two plots as PNG files into `dir`
/// (`NAME-traces.png`, `NAME-difference.png`, [`crate::report::png`]);
/// their paths.
///
/// # Errors
///
/// A plot that could not be rasterized or written, with its file.
pub fn write_pngs(sections: &[Section], dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    for s in sections {
        let Ok(c) = &s.result else { continue };
        for (kind, plot) in [("traces", overlay(c)), ("difference", difference(c))] {
            let path = dir.join(format!("{}-{kind}.png", s.name));
            let bytes = crate::report::png::render(&plot.svg())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}

/// The page of `sections`, its links relative to `dir` where they can be,
/// to the copies of `copies` (original, copy) where a file has one.
pub fn page(sections: &[Section], dir: &Path, copies: &[(PathBuf, PathBuf)]) -> String {
    let mut ordered: Vec<&Section> = sections.iter().collect();
    ordered.sort_by_key(|s| s.rank());
    let count = |rank: u8| ordered.iter().filter(|s| s.rank() == rank).count();
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>settle gate</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
         <h1>settle gate: {} scenario(s), {} regressed, {} could not be judged, {} improved, {} passed</h1>\n<ul>\n",
        ordered.len(),
        count(0),
        count(1),
        count(2),
        count(3)
    );
    for s in &ordered {
        let _ = writeln!(
            out,
            "<li><a href=\"#{0}\">{0}</a>: {1}</li>",
            escape(s.name),
            escape(&headline(s))
        );
    }
    out.push_str("</ul>\n");
    let linked = |path: &Path| {
        let copy = copies.iter().find(|(original, _)| original == path);
        link(copy.map_or(path, |(_, copy)| copy.as_path()), dir)
    };
    for (k, s) in ordered.iter().enumerate() {
        section(&mut out, s, k, &linked);
    }
    out.push_str("</body>\n</html>\n");
    out
}

/// The section's verdict in words.
fn headline(s: &Section) -> String {
    match &s.result {
        Ok(c) => verdict_word(c).to_string(),
        Err(_) => "could not be judged".to_string(),
    }
}

/// Appends section `s`, the `k`-th on the page, its files linked by `link`.
fn section(out: &mut String, s: &Section, k: usize, link: &dyn Fn(&Path) -> String) {
    let class = match s.rank() {
        0 => "regressed",
        1 => "error",
        _ => "pass",
    };
    let _ = writeln!(
        out,
        "<section id=\"{0}\" class=\"{class}\">\n<h2>{0}: {1}</h2>",
        escape(s.name),
        escape(&headline(s))
    );
    let c = match &s.result {
        Ok(c) => *c,
        Err(e) => {
            let _ = writeln!(out, "<p>{}</p>", escape(e));
            if let Some(run) = &s.failed_run {
                let _ = writeln!(
                    out,
                    "<p>The failed run: <a href=\"{}\">{}</a>.</p>",
                    escape(&link(run)),
                    escape(&run.display().to_string())
                );
            }
            out.push_str("</section>\n");
            return;
        }
    };
    let _ = writeln!(
        out,
        "<p>The run <a href=\"{}\">{}</a> against the baseline <a href=\"{}\">{}</a>.</p>",
        escape(&link(&c.now)),
        escape(&c.now.display().to_string()),
        escape(&link(&c.baseline)),
        escape(&c.baseline.display().to_string())
    );
    for note in &c.notes {
        let _ = writeln!(out, "<p class=\"note\">{}</p>", escape(note));
    }
    out.push_str(&overlay(c).element(&format!("overlay-{k}")));
    out.push_str(&difference(c).element(&format!("difference-{k}")));
    out.push_str("<table>\n<tr>");
    for h in HEADER {
        let _ = write!(out, "<th>{h}</th>");
    }
    out.push_str("</tr>\n");
    for row in rows(c) {
        let regressed = row[6] == Verdict::Regressed.label();
        out.push_str(if regressed {
            "<tr class=\"regressed\">"
        } else {
            "<tr>"
        });
        for cell in row {
            let _ = write!(out, "<td>{}</td>", escape(&cell));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
    if let Some((file, text)) = &s.changed_file {
        let _ = writeln!(
            out,
            "<p>{} as it is now:</p>\n<pre>{}</pre>",
            escape(&file.display().to_string()),
            escape(text)
        );
    }
    out.push_str("</section>\n");
}

/// The baseline's trace (its kept samples) and the new run's (every
/// sample, up to [`MAX_DRAWN`]) on one plot.
pub fn overlay(c: &Comparison) -> Plot {
    let unit = signal_unit(c);
    let drawn = drawn(&c.trace.now);
    Plot::new(
        &format!("{}: baseline and run", c.trace.signal),
        "time (s)",
        &in_unit(&c.trace.signal, unit),
    )
    .with(
        "baseline",
        c.trace.baseline.t_s.clone(),
        c.trace.baseline.y.clone(),
        Style::Line,
    )
    .with("run", drawn.t_s, drawn.y, Style::Line)
}

/// The run's trace minus the baseline's at the baseline's times, with the
/// trace's tolerance as a band.
pub fn difference(c: &Comparison) -> Plot {
    let unit = signal_unit(c);
    let base = &c.trace.baseline;
    let delta: Vec<f64> = base
        .t_s
        .iter()
        .zip(&base.y)
        .map(|(t, y)| c.trace.now.at(*t).map_or(f64::NAN, |now| now - y))
        .collect();
    let tolerance = c.trace.tolerance;
    let mut plot = Plot::new(
        &format!(
            "run − baseline: at most {} allowed, {} found",
            number(tolerance),
            number(c.trace.deviation.max)
        ),
        "time (s)",
        &in_unit("run − baseline", unit),
    )
    .with("run − baseline", base.t_s.clone(), delta, Style::Line);
    plot.rules = vec![
        (tolerance, format!("+{}", number(tolerance))),
        (-tolerance, format!("−{}", number(tolerance))),
    ];
    plot
}

/// `trace`, every k-th sample so that at most [`MAX_DRAWN`] are drawn.
fn drawn(trace: &Trace) -> Trace {
    trace.every(trace.len().div_ceil(MAX_DRAWN).max(1))
}

/// `path` as a link from a page in `dir`: relative when both resolve and
/// share a root, else the path as given.
fn link(path: &Path, dir: &Path) -> String {
    let relative = path
        .canonicalize()
        .ok()
        .zip(dir.canonicalize().ok())
        .and_then(|(path, dir)| relative_to(&path, &dir));
    relative
        .unwrap_or_else(|| path.to_path_buf())
        .display()
        .to_string()
}

/// `path` relative to `dir` (both absolute): `..` up to their common
/// ancestor, then down.
fn relative_to(path: &Path, dir: &Path) -> Option<PathBuf> {
    let common = path
        .components()
        .zip(dir.components())
        .take_while(|(a, b)| a == b)
        .count();
    if common == 0 {
        return None;
    }
    let mut out = PathBuf::new();
    for _ in dir.components().skip(common) {
        out.push("..");
    }
    out.extend(path.components().skip(common));
    Some(out)
}

/// The page's style: readable tables, a red mark on what regressed.
const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:60em}\
    section{border-top:1px solid #ccc;padding-top:1em;margin-top:2em}\
    section.regressed h2,tr.regressed td{color:#b00}\
    section.error h2{color:#a60}\
    table{border-collapse:collapse}td,th{border:1px solid #ddd;padding:2px 8px;text-align:left}\
    p.note{background:#fff6e0;padding:4px}pre{background:#f4f4f4;padding:8px;overflow:auto}\
    svg{display:block;margin:1em 0;max-width:100%;height:auto}";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_go_up_to_the_common_folder_and_down() {
        let rel = relative_to(Path::new("/a/b/runs/x.mcap"), Path::new("/a/b/report"));
        assert_eq!(rel, Some(PathBuf::from("../runs/x.mcap")));
        let rel = relative_to(Path::new("/a/x.json"), Path::new("/a/b/c"));
        assert_eq!(rel, Some(PathBuf::from("../../x.json")));
    }
}
