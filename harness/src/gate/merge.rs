//! Joining the shards of a sweep into one report: the distribution of each
//! score over the cases, and the worst cases by name.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::GateError;
use super::sweep::{CaseResult, ShardResults};
use crate::metrics::Scores;
use crate::metrics::{Better, better};
use crate::table::{Table, number};

/// The percentiles a [`ScoreDistribution`] gives, in percent.
pub const PERCENTILES: [f64; 3] = [5.0, 50.0, 95.0];

/// A sweep's report: its cases and the distribution of every score. It
/// holds nothing that depends on how the sweep was sharded.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The sweep's name.
    pub sweep: String,
    /// The sweep's content hash.
    pub sha256: String,
    /// How many cases are reported.
    pub cases: usize,
    /// How many of them completed.
    pub completed: usize,
    /// The cases whose run failed, with why (left out of the distributions).
    pub failed: Vec<FailedCase>,
    /// Every score, in the order of [`Scores::named`].
    pub scores: Vec<ScoreDistribution>,
}

/// A case whose run failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailedCase {
    /// The case's name.
    pub name: String,
    /// The parameters it set.
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// Why it failed.
    pub failure: String,
}

/// One score over the completed cases.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreDistribution {
    /// The score's name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// The cases where it is defined.
    pub defined: usize,
    /// The cases where it is not (NaN).
    pub undefined: usize,
    /// The smallest value.
    pub min: Option<f64>,
    /// The [`PERCENTILES`], by linear interpolation between order
    /// statistics ([`percentile`]).
    pub percentiles: Vec<Option<f64>>,
    /// The largest value.
    pub max: Option<f64>,
    /// The mean.
    pub mean: Option<f64>,
    /// The worst case, for a score whose smaller magnitude is better
    /// ([`Better::Smaller`]): the largest magnitude (the first such case
    /// on a tie); none for a score with no better direction, or one that
    /// is the same in every case.
    pub worst: Option<Worst>,
}

/// The case where a score is worst.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Worst {
    /// The case's name.
    pub name: String,
    /// The score there.
    pub value: f64,
    /// The parameters it set.
    pub parameters: BTreeMap<String, serde_json::Value>,
}

/// The `p`-th percentile (0 ≤ p ≤ 100) of `sorted` (ascending, no NaN) by
/// linear interpolation between order statistics, as numpy's default:
/// at rank `h = (n − 1)·p/100`, `x[⌊h⌋] + (h − ⌊h⌋)·(x[⌊h⌋+1] − x[⌊h⌋])`.
/// `None` for no values.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let h = last as f64 * p / 100.0;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(last);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

impl Report {
    /// The report of `results` of sweep `sweep` (hash `sha256`), in any
    /// order: cases are taken by index.
    pub fn of(sweep: &str, sha256: &str, results: &[CaseResult]) -> Self {
        let mut results: Vec<&CaseResult> = results.iter().collect();
        results.sort_by_key(|r| r.case);
        let (completed, failed): (Vec<&CaseResult>, Vec<&CaseResult>) =
            results.into_iter().partition(|r| r.completed);
        let scores = Scores::undefined()
            .named()
            .into_iter()
            .enumerate()
            .map(|(k, (name, _, unit))| distribution(name, unit, k, &completed))
            .collect();
        Report {
            sweep: sweep.to_string(),
            sha256: sha256.to_string(),
            cases: completed.len() + failed.len(),
            completed: completed.len(),
            failed: failed
                .iter()
                .map(|r| FailedCase {
                    name: r.name.clone(),
                    parameters: r.parameters.clone(),
                    failure: r.failure.clone().unwrap_or_default(),
                })
                .collect(),
            scores,
        }
    }

    /// The report as a table: a line on the cases, then one row per score.
    pub fn text(&self) -> String {
        let mut header = vec!["score".to_string(), "n".into(), "min".into()];
        header.extend(PERCENTILES.iter().map(|p| format!("p{p}")));
        header.extend(["max".into(), "mean".into(), "worst case".into()]);
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        let mut table = Table::new(&header);
        let cell = |v: Option<f64>| v.map_or("—".into(), number);
        for s in &self.scores {
            let mut row = vec![s.name.clone(), s.defined.to_string(), cell(s.min)];
            row.extend(s.percentiles.iter().map(|&p| cell(p)));
            row.extend([cell(s.max), cell(s.mean)]);
            row.push(s.worst.as_ref().map_or("—".into(), |w| w.name.clone()));
            table.row(row);
        }
        let mut out = format!(
            "sweep {}: {} cases, {} completed, {} failed\n",
            self.sweep,
            self.cases,
            self.completed,
            self.failed.len()
        );
        for f in &self.failed {
            out.push_str(&format!(
                "failed: {} ({}): {}\n",
                f.name,
                parameters(&f.parameters),
                f.failure
            ));
        }
        out.push_str(&table.render());
        let mut named: Vec<&Worst> = self
            .scores
            .iter()
            .filter_map(|s| s.worst.as_ref())
            .collect();
        named.sort_by(|a, b| a.name.cmp(&b.name));
        named.dedup_by(|a, b| a.name == b.name);
        for w in named {
            out.push_str(&format!("{}: {}\n", w.name, parameters(&w.parameters)));
        }
        out
    }
}

/// `path = value, …`, numbers to 4 significant digits.
fn parameters(parameters: &BTreeMap<String, serde_json::Value>) -> String {
    let value = |v: &serde_json::Value| v.as_f64().map_or_else(|| v.to_string(), number);
    let pairs: Vec<String> = parameters
        .iter()
        .map(|(p, v)| format!("{p} = {}", value(v)))
        .collect();
    pairs.join(", ")
}

/// The distribution of score number `k` (of [`Scores::named`]) over `cases`.
fn distribution(name: &str, unit: &str, k: usize, cases: &[&CaseResult]) -> ScoreDistribution {
    let values: Vec<(f64, &CaseResult)> =
        cases.iter().map(|r| (r.scores.named()[k].1, *r)).collect();
    let mut sorted: Vec<f64> = values
        .iter()
        .map(|(v, _)| *v)
        .filter(|v| !v.is_nan())
        .collect();
    sorted.sort_by(f64::total_cmp);
    let varies = sorted.iter().any(|v| v.abs() != sorted[0].abs());
    let worst = (better(name) == Better::Smaller && varies)
        .then(|| {
            values.iter().filter(|(v, _)| !v.is_nan()).fold(
                None::<(f64, &CaseResult)>,
                |worst, &(v, r)| match worst {
                    Some((w, _)) if w.abs() >= v.abs() => worst,
                    _ => Some((v, r)),
                },
            )
        })
        .flatten()
        .map(|(value, r)| Worst {
            name: r.name.clone(),
            value,
            parameters: r.parameters.clone(),
        });
    let n = sorted.len();
    ScoreDistribution {
        name: name.to_string(),
        unit: unit.to_string(),
        defined: n,
        undefined: values.len() - n,
        min: sorted.first().copied(),
        percentiles: PERCENTILES
            .iter()
            .map(|&p| percentile(&sorted, p))
            .collect(),
        max: sorted.last().copied(),
        mean: (n > 0).then(|| sorted.iter().sum::<f64>() / n as f64),
        worst,
    }
}

/// Reads every `shard-*-of-*.json` in `dirs` and joins them into one
/// report, with every case's result in the order of the cases. The shards
/// must be of one sweep (same name and hash) and hold every case exactly
/// once.
pub fn merge(dirs: &[&Path]) -> Result<(Report, Vec<CaseResult>), GateError> {
    let mut shards = Vec::new();
    for dir in dirs {
        for path in shard_files(dir)? {
            shards.push(ShardResults::read(&path)?);
        }
    }
    let first = shards
        .first()
        .ok_or_else(|| merge_error("no shard-*-of-*.json in the folders given"))?;
    if let Some(other) = shards
        .iter()
        .find(|s| (&s.sweep, &s.sha256, s.cases) != (&first.sweep, &first.sha256, first.cases))
    {
        return Err(merge_error(format!(
            "shards of different sweeps (or versions of one): {} ({}) and {} ({})",
            first.sweep, first.sha256, other.sweep, other.sha256
        )));
    }
    let mut by_case: BTreeMap<usize, &CaseResult> = BTreeMap::new();
    for result in shards.iter().flat_map(|s| &s.results) {
        if by_case.insert(result.case, result).is_some() {
            return Err(merge_error(format!(
                "case {} is in more than one shard",
                result.name
            )));
        }
    }
    let missing: Vec<usize> = (0..first.cases)
        .filter(|k| !by_case.contains_key(k))
        .collect();
    if !missing.is_empty() {
        return Err(merge_error(format!(
            "{} of {} cases missing (a shard did not run or was not given), first case {}",
            missing.len(),
            first.cases,
            missing[0]
        )));
    }
    let results: Vec<CaseResult> = by_case.into_values().cloned().collect();
    Ok((Report::of(&first.sweep, &first.sha256, &results), results))
}

/// The shard result files in `dir`, sorted.
fn shard_files(dir: &Path) -> Result<Vec<std::path::PathBuf>, GateError> {
    let io = |source| GateError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name.starts_with("shard-") && name.ends_with(".json")
        })
        .collect();
    files.sort();
    Ok(files)
}

fn merge_error(message: impl Into<String>) -> GateError {
    GateError::Merge(message.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_order_statistics_as_numpy_does() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&x, 50.0), Some(2.5));
        assert_eq!(percentile(&x, 0.0), Some(1.0));
        assert_eq!(percentile(&x, 100.0), Some(4.0));
        // numpy.percentile([1, 2, 3, 4], 5) = 1.15
        assert!((percentile(&x, 5.0).unwrap() - 1.15).abs() < 1e-12);
        assert_eq!(percentile(&[7.0], 95.0), Some(7.0));
        assert_eq!(percentile(&[], 50.0), None);
    }

    fn case(k: usize, settling: f64, completed: bool) -> CaseResult {
        let mut scores = Scores::undefined();
        scores.settling_time_s = settling;
        scores.peak = k as f64;
        CaseResult {
            case: k,
            name: format!("s-{k:04}"),
            parameters: BTreeMap::from([("controller.kp".to_string(), serde_json::json!(k))]),
            completed,
            failure: (!completed).then(|| "diverged".to_string()),
            scores,
            recording: "r.mcap".into(),
        }
    }

    #[test]
    fn the_report_names_the_worst_case_and_leaves_failed_runs_out() {
        let results = [
            case(2, 0.5, true),
            case(0, 0.25, true),
            case(1, 9.0, false),
            case(3, f64::NAN, true),
        ];
        let report = Report::of("s", "h", &results);
        assert_eq!(
            (report.cases, report.completed, report.failed.len()),
            (4, 3, 1)
        );
        let settling = &report.scores[1];
        assert_eq!(settling.name, "settling_time_s");
        assert_eq!((settling.defined, settling.undefined), (2, 1));
        assert_eq!((settling.min, settling.max), (Some(0.25), Some(0.5)));
        assert_eq!(
            settling.worst.as_ref().map(|w| w.name.as_str()),
            Some("s-0002")
        );
        let peak = report.scores.iter().find(|s| s.name == "peak").unwrap();
        assert_eq!(peak.worst, None, "peak has no better direction");
    }
}
