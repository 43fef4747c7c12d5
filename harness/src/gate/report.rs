//! The gate's verdicts for people and for CI: a terminal table per
//! scenario, Markdown (a CI job summary), JUnit XML (one `<testcase>` per
//! gated scenario) and JSON.
//!
//! Every form has the same table: one row per score — gated scores first,
//! then the trace, then the scores shown for information — with the
//! columns [`HEADER`].

use std::fmt;

use serde_json::{Value, json};

use super::{Checked, Comparison, ScoreCheck, TraceCheck, Verdict};
use crate::table::{Table, number};

/// The columns of a comparison's table.
pub const HEADER: [&str; 7] = [
    "score",
    "unit",
    "baseline",
    "now",
    "change",
    "tolerance",
    "verdict",
];

/// A comparison's table rows, in the columns of [`HEADER`].
pub fn rows(c: &Comparison) -> Vec<[String; 7]> {
    let (gated, shown): (Vec<&ScoreCheck>, Vec<&ScoreCheck>) =
        c.scores.iter().partition(|s| s.tolerance.is_some());
    let mut rows: Vec<[String; 7]> = gated.into_iter().map(score_row).collect();
    rows.push(trace_row(&c.trace, signal_unit(c).unwrap_or("signal")));
    rows.extend(shown.into_iter().map(score_row));
    rows
}

/// The scored signal's unit: that of its `peak`, a score in the signal's
/// own unit.
pub fn signal_unit(c: &Comparison) -> Option<&str> {
    c.scores
        .iter()
        .find(|s| s.name == "peak")
        .map(|s| s.unit.as_str())
}

fn score_row(s: &ScoreCheck) -> [String; 7] {
    let tolerance = s
        .allowed()
        .map_or("—".into(), |a| format!("±{}", number(a)));
    [
        s.name.clone(),
        s.unit.clone(),
        number(s.baseline),
        number(s.now),
        change(s.baseline, s.now),
        tolerance,
        s.verdict.label().into(),
    ]
}

fn trace_row(t: &TraceCheck, unit: &str) -> [String; 7] {
    let at = if t.deviation.max == 0.0 {
        "—".into()
    } else {
        format!("at t = {} s", number(t.deviation.at_s))
    };
    [
        format!("trace {}", t.signal),
        unit.to_string(),
        format!("{} points", t.points),
        format!("max |Δ| {}", number(t.deviation.max)),
        at,
        format!("±{}", number(t.tolerance)),
        t.verdict.label().into(),
    ]
}

/// `now − base` with its sign, and in percent of `|base|` when that is
/// defined; `—` if either is undefined.
fn change(base: f64, now: f64) -> String {
    let d = now - base;
    if d.is_nan() {
        return "—".into();
    }
    if d == 0.0 {
        return "0".into();
    }
    let sign = if d > 0.0 { "+" } else { "" };
    let relative = 100.0 * d / base.abs();
    if relative.is_finite() {
        format!("{sign}{} ({sign}{relative:.1} %)", number(d))
    } else {
        format!("{sign}{}", number(d))
    }
}

/// The word for a scenario's verdict.
pub fn verdict_word(c: &Comparison) -> &'static str {
    match c.verdict() {
        Verdict::Regressed => "REGRESSED",
        Verdict::Improved => "pass (improved)",
        _ => "pass",
    }
}

/// The title line of a comparison: scenario, verdict, what was compared.
pub fn title(c: &Comparison) -> String {
    format!(
        "{}: {} ({} against {})",
        c.scenario,
        verdict_word(c),
        c.now.display(),
        c.baseline.display()
    )
}

/// The comparison for a terminal: title, table, notes.
pub fn text(c: &Comparison) -> String {
    let mut table = Table::new(&HEADER);
    for row in rows(c) {
        table.row(row.to_vec());
    }
    let mut out = format!("{}\n{}", title(c), table.render());
    for note in &c.notes {
        out.push_str(&format!("note: {note}\n"));
    }
    out
}

/// What changed between the baseline and the new run, one line each: every
/// score whose value differs (`name: old → new`, in full when the
/// 4-digit forms are alike), the trace if it moved at all, and the notes.
/// Empty when the run reproduced the baseline exactly.
pub fn changes(c: &Comparison) -> Vec<String> {
    let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
    let scores = c.scores.iter().filter(|s| !same(s.baseline, s.now));
    let mut lines: Vec<String> = scores
        .map(|s| {
            let (old, new) = (number(s.baseline), number(s.now));
            if old == new {
                format!("{}: {:?} → {:?}", s.name, s.baseline, s.now)
            } else {
                format!("{}: {old} → {new}", s.name)
            }
        })
        .collect();
    let d = c.trace.deviation;
    if d.max != 0.0 {
        lines.push(format!(
            "trace {}: moved by up to {} (at t = {} s)",
            c.trace.signal,
            number(d.max),
            number(d.at_s)
        ));
    }
    lines.extend(c.notes.iter().map(|n| format!("note: {n}")));
    lines
}

/// The counts of a gate run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Summary {
    /// Scenarios checked.
    pub scenarios: usize,
    /// Passed (improved ones included).
    pub passed: usize,
    /// Of those, improved.
    pub improved: usize,
    /// Regressed.
    pub regressed: usize,
    /// Could not be run or compared.
    pub errors: usize,
}

impl Summary {
    /// The counts of `checked`.
    pub fn of(checked: &[Checked]) -> Self {
        let mut s = Summary {
            scenarios: checked.len(),
            ..Summary::default()
        };
        for c in checked {
            match c.result.as_ref().map(Comparison::verdict) {
                Err(_) => s.errors += 1,
                Ok(Verdict::Regressed) => s.regressed += 1,
                Ok(v) => {
                    s.passed += 1;
                    s.improved += usize::from(v == Verdict::Improved);
                }
            }
        }
        s
    }

    /// `pass`, `regression` (some regressed, all ran) or `could not run`.
    pub fn verdict(&self) -> &'static str {
        if self.errors > 0 {
            "could not run"
        } else if self.regressed > 0 {
            "regression"
        } else {
            "pass"
        }
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "gate: {}: {} scenario{}, {} passed ({} improved), {} regressed, {} could not run",
            self.verdict(),
            self.scenarios,
            if self.scenarios == 1 { "" } else { "s" },
            self.passed,
            self.improved,
            self.regressed,
            self.errors
        )
    }
}

/// The gate run as Markdown: the summary, then per scenario a heading, the
/// table and the notes, or the error.
pub fn markdown(checked: &[Checked]) -> String {
    let mut out = format!("## {}\n", Summary::of(checked));
    for c in checked {
        match &c.result {
            Ok(comparison) => out.push_str(&markdown_comparison(comparison)),
            Err(e) => out.push_str(&format!(
                "\n### {}: could not run\n\n```text\n{e}\n```\n",
                c.name
            )),
        }
    }
    out
}

fn markdown_comparison(c: &Comparison) -> String {
    let cell = |s: &str| s.replace('|', "\\|");
    let line = |cells: &[String]| {
        let cells: Vec<String> = cells.iter().map(|c| cell(c)).collect();
        format!("| {} |\n", cells.join(" | "))
    };
    let header: Vec<String> = HEADER.iter().map(|h| h.to_string()).collect();
    let mut out = format!(
        "\n### {}: {}\n\n`{}` against `{}`\n\n",
        c.scenario,
        verdict_word(c),
        c.now.display(),
        c.baseline.display()
    );
    out.push_str(&line(&header));
    out.push_str(&line(&vec!["---".to_string(); HEADER.len()]));
    for row in rows(c) {
        out.push_str(&line(&row));
    }
    for note in &c.notes {
        out.push_str(&format!("\n> note: {}\n", cell(note)));
    }
    out
}

/// The gate run as JUnit XML: one `<testsuite>` with one `<testcase>` per
/// scenario — a `<failure>` holding the table on a regression, an `<error>`
/// when the scenario could not run, the table as `<system-out>` otherwise.
pub fn junit(checked: &[Checked]) -> String {
    let summary = Summary::of(checked);
    let time: f64 = checked.iter().map(|c| c.elapsed_s).sum();
    let counts = format!(
        r#"tests="{}" failures="{}" errors="{}" time="{time:.3}""#,
        summary.scenarios, summary.regressed, summary.errors
    );
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str(&format!("<testsuites name=\"scenario gate\" {counts}>\n"));
    out.push_str(&format!(
        "  <testsuite name=\"scenario gate\" skipped=\"0\" {counts}>\n"
    ));
    for c in checked {
        out.push_str(&junit_case(c));
    }
    out.push_str("  </testsuite>\n</testsuites>\n");
    out
}

fn junit_case(c: &Checked) -> String {
    let body = match &c.result {
        Ok(comparison) if comparison.verdict() == Verdict::Regressed => format!(
            "      <failure type=\"regression\" message=\"{}\">{}</failure>\n",
            attr(&format!(
                "regressed: {}",
                comparison.regressions().join(", ")
            )),
            xml(&text(comparison))
        ),
        Ok(comparison) => format!(
            "      <system-out>{}</system-out>\n",
            xml(&text(comparison))
        ),
        Err(e) => format!(
            "      <error type=\"could not run\" message=\"{}\">{}</error>\n",
            attr(&e.to_string()),
            xml(&e.to_string())
        ),
    };
    format!(
        "    <testcase classname=\"scenario gate\" name=\"{}\" file=\"{}\" time=\"{:.3}\">\n{body}    </testcase>\n",
        attr(&c.name),
        attr(&c.file.display().to_string()),
        c.elapsed_s
    )
}

/// `text` escaped for XML text, with the characters XML 1.0 does not allow
/// (the control characters but tab and line breaks) left out.
fn xml(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(ch),
            c if c < ' ' || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => out.push(c),
        }
    }
    out
}

/// `text` escaped for an XML attribute value: as [`xml`], with tabs and
/// line breaks as character references (a reader would turn them into
/// spaces).
fn attr(text: &str) -> String {
    xml(text)
        .replace('\t', "&#9;")
        .replace('\n', "&#10;")
        .replace('\r', "&#13;")
}

/// The gate run as one JSON object:
/// `{"verdict", "summary": {…}, "scenarios": [{"file", "elapsed_s", …}]}`,
/// each scenario the [`comparison_json`] of its comparison, or
/// `{"scenario", "verdict": "could not run", "error"}`.
pub fn json(checked: &[Checked]) -> Value {
    let summary = Summary::of(checked);
    let scenarios: Vec<Value> = checked
        .iter()
        .map(|c| {
            let mut value = match &c.result {
                Ok(comparison) => comparison_json(comparison),
                Err(e) => json!({
                    "scenario": c.name,
                    "verdict": "could not run",
                    "error": e.to_string(),
                }),
            };
            value["file"] = json!(c.file.display().to_string());
            value["elapsed_s"] = json!(c.elapsed_s);
            value
        })
        .collect();
    json!({
        "verdict": summary.verdict(),
        "summary": {
            "scenarios": summary.scenarios,
            "passed": summary.passed,
            "improved": summary.improved,
            "regressed": summary.regressed,
            "errors": summary.errors,
        },
        "scenarios": scenarios,
    })
}

/// One comparison as JSON: `{"scenario", "baseline", "now", "verdict",
/// "regressions", "scores": [{"name", "unit", "baseline", "now", "gated",
/// "abs", "rel", "allowed", "verdict"}], "trace": {"signal", "points",
/// "max_deviation", "at_s", "tolerance", "verdict"}, "notes"}`; an
/// undefined number is `null`.
pub fn comparison_json(c: &Comparison) -> Value {
    let scores: Vec<Value> = c
        .scores
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "unit": s.unit,
                "baseline": s.baseline,
                "now": s.now,
                "gated": s.tolerance.is_some(),
                "abs": s.tolerance.map(|t| t.abs),
                "rel": s.tolerance.map(|t| t.rel),
                "allowed": s.allowed(),
                "verdict": s.verdict.label().to_lowercase(),
            })
        })
        .collect();
    json!({
        "scenario": c.scenario,
        "baseline": c.baseline.display().to_string(),
        "now": c.now.display().to_string(),
        "verdict": c.verdict().label().to_lowercase(),
        "regressions": c.regressions(),
        "scores": scores,
        "trace": {
            "signal": c.trace.signal,
            "points": c.trace.points,
            "max_deviation": c.trace.deviation.max,
            "at_s": c.trace.deviation.at_s,
            "tolerance": c.trace.tolerance,
            "verdict": c.trace.verdict.label().to_lowercase(),
        },
        "notes": c.notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_change_has_its_sign_and_its_percentage() {
        assert_eq!(change(0.5, 0.55), "+0.0500 (+10.0 %)");
        assert_eq!(change(0.5, 0.25), "-0.2500 (-50.0 %)");
        assert_eq!(change(0.0, 0.25), "+0.2500");
        assert_eq!(change(1.0, 1.0), "0");
        assert_eq!(change(f64::NAN, 1.0), "—");
    }

    #[test]
    fn xml_text_is_escaped_and_control_characters_dropped() {
        assert_eq!(xml("a<b & \"c\"\u{1b}\n"), "a&lt;b &amp; &quot;c&quot;\n");
        assert_eq!(attr("one\ntwo"), "one&#10;two");
    }
}
