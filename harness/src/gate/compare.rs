//! Judging a run against a baseline: score by score, direction-aware, and
//! along the trace.

use std::path::PathBuf;

use super::snapshot::{Recorded, Snapshot};
use super::trace::{Deviation, Trace};
use crate::metrics::{Better, better};
use crate::scenario::Tolerance;

/// What the gate says of one score, of the trace or of a whole scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    /// Not gated: shown for information.
    Info,
    /// Within tolerance (or undefined in both runs).
    Pass,
    /// The trace moved beyond its tolerance, together with a gated score
    /// that improved: a change the improvement explains, not a failure.
    Changed,
    /// Beyond tolerance in the better direction: a pass.
    Improved,
    /// Beyond tolerance the wrong way, or defined in one run only.
    Regressed,
}

impl Verdict {
    /// The word for tables and JSON.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Info => "info",
            Verdict::Pass => "pass",
            Verdict::Changed => "changed",
            Verdict::Improved => "improved",
            Verdict::Regressed => "REGRESSED",
        }
    }
}

/// The largest change a tolerance allows from `base`:
/// `abs + rel·|base|`.
pub fn allowed(tolerance: &Tolerance, base: f64) -> f64 {
    tolerance.abs + tolerance.rel * base.abs()
}

/// The verdict on a gated score that was `base` and is `now`:
///
/// - both undefined (NaN): pass; one undefined: regressed;
/// - `|now − base| ≤ abs + rel·|base|` ([`allowed`]): pass;
/// - beyond it: improved if the score is better [`Better::Smaller`] and
///   `|now| < |base|`, regressed otherwise.
pub fn judge(better: Better, base: f64, now: f64, tolerance: &Tolerance) -> Verdict {
    match (base.is_nan(), now.is_nan()) {
        (true, true) => return Verdict::Pass,
        (true, false) | (false, true) => return Verdict::Regressed,
        (false, false) => {}
    }
    if now == base || (now - base).abs() <= allowed(tolerance, base) {
        Verdict::Pass
    } else if better == Better::Smaller && now.abs() < base.abs() {
        Verdict::Improved
    } else {
        Verdict::Regressed
    }
}

/// One score compared.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoreCheck {
    /// The score's name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// The baseline's value (NaN: undefined).
    pub baseline: f64,
    /// The new value (NaN: undefined).
    pub now: f64,
    /// Its tolerance, if the score is gated.
    pub tolerance: Option<Tolerance>,
    /// The verdict ([`Verdict::Info`] when not gated).
    pub verdict: Verdict,
}

impl ScoreCheck {
    /// The largest change allowed, if gated.
    pub fn allowed(&self) -> Option<f64> {
        self.tolerance.map(|t| allowed(&t, self.baseline))
    }
}

/// The trace compared.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceCheck {
    /// The scored signal, as a plot path.
    pub signal: String,
    /// The baseline's number of points.
    pub points: usize,
    /// Where the new trace strays furthest from the baseline's.
    pub deviation: Deviation,
    /// The largest deviation allowed (signal units).
    pub tolerance: f64,
    /// [`Verdict::Pass`], [`Verdict::Changed`] or [`Verdict::Regressed`].
    pub verdict: Verdict,
    /// The baseline's trace (compact: at most [`super::trace::MAX_POINTS`]).
    pub baseline: Trace,
    /// The new run's trace, every sample.
    pub now: Trace,
}

/// A run judged against a baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The scenario's name (of the newer run).
    pub scenario: String,
    /// Where the baseline came from.
    pub baseline: PathBuf,
    /// Where the newer run came from.
    pub now: PathBuf,
    /// Every score, in the order of [`crate::metrics::Scores::named`].
    pub scores: Vec<ScoreCheck>,
    /// The trace of the scored signal.
    pub trace: TraceCheck,
    /// What a reader should know besides the verdicts (a changed scenario
    /// file, different scenarios compared).
    pub notes: Vec<String>,
    /// The scenario file, when it is not the one the baseline was blessed
    /// from (its sha256 moved).
    pub changed_file: Option<PathBuf>,
}

impl Comparison {
    /// The scenario's verdict: regressed if a gated score or the trace
    /// regressed, else improved if a gated score improved, else pass.
    pub fn verdict(&self) -> Verdict {
        let worst = self
            .scores
            .iter()
            .map(|s| s.verdict)
            .chain([self.trace.verdict])
            .max()
            .unwrap_or(Verdict::Pass);
        match worst {
            Verdict::Info | Verdict::Changed => Verdict::Pass,
            other => other,
        }
    }

    /// The names of what regressed (`trace` for the trace).
    pub fn regressions(&self) -> Vec<&str> {
        let scores = self
            .scores
            .iter()
            .filter(|s| s.verdict == Verdict::Regressed);
        let mut names: Vec<&str> = scores.map(|s| s.name.as_str()).collect();
        if self.trace.verdict == Verdict::Regressed {
            names.push("trace");
        }
        names
    }
}

/// Judges run `now` against `base` with the tolerances of `now`'s scenario.
///
/// Every score of `now` is compared; only those named in the scenario's
/// `[gate]` get a verdict other than [`Verdict::Info`] ([`judge`]). The trace
/// of `now` is interpolated at the baseline's times and its largest
/// deviation ([`super::Trace::deviation_from`]) held against
/// `settling_band × span(baseline trace)` — the settling band, applied to
/// the size of the recorded motion. Beyond it the trace has regressed,
/// unless a gated score improved: then the trace was bound to move, and it
/// is [`Verdict::Changed`].
pub fn compare(base: &Snapshot, now: &Recorded) -> Comparison {
    let scores: Vec<ScoreCheck> = now
        .snapshot
        .scores
        .iter()
        .map(|score| {
            let baseline = base.value(&score.name);
            let tolerance = now.tolerances.get(&score.name).copied();
            let verdict = tolerance.map_or(Verdict::Info, |t| {
                judge(better(&score.name), baseline, score.value, &t)
            });
            ScoreCheck {
                name: score.name.clone(),
                unit: score.unit.clone(),
                baseline,
                now: score.value,
                tolerance,
                verdict,
            }
        })
        .collect();
    let improved = scores.iter().any(|s| s.verdict == Verdict::Improved);
    let deviation = now.snapshot.trace.deviation_from(&base.trace);
    let tolerance = now.settling_band * base.trace.span();
    let trace_verdict = if deviation.max <= tolerance {
        Verdict::Pass
    } else if improved && deviation.max.is_finite() {
        Verdict::Changed
    } else {
        Verdict::Regressed
    };
    let mut notes = Vec::new();
    if base.scenario != now.snapshot.scenario {
        notes.push(format!(
            "different scenarios: the baseline is `{}`, the run `{}`",
            base.scenario, now.snapshot.scenario
        ));
    }
    Comparison {
        scenario: now.snapshot.scenario.clone(),
        baseline: base.source.clone(),
        now: now.snapshot.source.clone(),
        scores,
        trace: TraceCheck {
            signal: now.snapshot.signal.clone(),
            points: base.trace.len(),
            deviation,
            tolerance,
            verdict: trace_verdict,
            baseline: base.trace.clone(),
            now: now.snapshot.trace.clone(),
        },
        notes,
        changed_file: None,
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::gate::Trace;
    use crate::gate::snapshot::Score;

    const TOL: Tolerance = Tolerance {
        abs: 0.01,
        rel: 0.1,
    };

    #[test]
    fn within_abs_plus_rel_of_the_baseline_passes_either_way() {
        // allowed = 0.01 + 0.1·1.0 = 0.11
        assert_eq!(allowed(&TOL, -1.0), 0.11);
        for now in [0.9, 1.0, 1.1, 1.109] {
            assert_eq!(
                judge(Better::Smaller, 1.0, now, &TOL),
                Verdict::Pass,
                "{now}"
            );
            assert_eq!(
                judge(Better::Neither, 1.0, now, &TOL),
                Verdict::Pass,
                "{now}"
            );
        }
    }

    #[test]
    fn beyond_tolerance_smaller_is_improved_and_larger_regressed() {
        assert_eq!(judge(Better::Smaller, 1.0, 0.8, &TOL), Verdict::Improved);
        assert_eq!(judge(Better::Smaller, 1.0, 1.2, &TOL), Verdict::Regressed);
        assert_eq!(judge(Better::Neither, 1.0, 0.8, &TOL), Verdict::Regressed);
        assert_eq!(judge(Better::Neither, 1.0, 1.2, &TOL), Verdict::Regressed);
    }

    #[test]
    fn a_signed_score_improves_towards_zero_and_regresses_through_it() {
        let tol = Tolerance {
            abs: 0.001,
            rel: 0.0,
        };
        assert_eq!(
            judge(Better::Smaller, -0.01, -0.002, &tol),
            Verdict::Improved
        );
        assert_eq!(
            judge(Better::Smaller, -0.01, 0.01, &tol),
            Verdict::Regressed
        );
        assert_eq!(
            judge(Better::Smaller, 0.01, -0.02, &tol),
            Verdict::Regressed
        );
    }

    #[test]
    fn undefined_passes_only_when_undefined_in_both_runs() {
        let nan = f64::NAN;
        assert_eq!(judge(Better::Smaller, nan, nan, &TOL), Verdict::Pass);
        assert_eq!(judge(Better::Smaller, nan, 0.5, &TOL), Verdict::Regressed);
        assert_eq!(judge(Better::Smaller, 0.5, nan, &TOL), Verdict::Regressed);
        assert_eq!(judge(Better::Neither, nan, 0.0, &TOL), Verdict::Regressed);
    }

    #[test]
    fn a_zero_tolerance_passes_only_the_same_value_even_infinite() {
        let zero = Tolerance::default();
        assert_eq!(judge(Better::Smaller, 2.0, 2.0, &zero), Verdict::Pass);
        assert_eq!(
            judge(Better::Smaller, f64::INFINITY, f64::INFINITY, &zero),
            Verdict::Pass
        );
        assert_eq!(
            judge(Better::Smaller, 2.0, f64::INFINITY, &zero),
            Verdict::Regressed
        );
        assert_eq!(
            judge(Better::Smaller, f64::INFINITY, 2.0, &zero),
            Verdict::Improved
        );
    }

    /// A snapshot with `settling_time_s` and `peak`, over a ramp trace scaled by `gain`.
    fn snapshot(settling: f64, peak: f64, gain: f64) -> Snapshot {
        let t: Vec<f64> = (0..=10).map(|k| k as f64 * 0.1).collect();
        let y = t.iter().map(|t| gain * t).collect();
        let score = |name: &str, value| Score {
            name: name.into(),
            value,
            unit: "s".into(),
        };
        Snapshot {
            source: "base.json".into(),
            scenario: "s".into(),
            signal: "/tick.plant.q[0]".into(),
            scores: vec![score("settling_time_s", settling), score("peak", peak)],
            trace: Trace::new(t, y),
        }
    }

    fn recorded(snapshot: Snapshot) -> Recorded {
        Recorded {
            snapshot,
            tolerances: BTreeMap::from([("settling_time_s".to_string(), TOL)]),
            settling_band: 0.02,
            cut: None,
        }
    }

    #[test]
    fn only_gated_scores_count_and_an_unexplained_trace_change_regresses() {
        let base = snapshot(1.0, 1.0, 1.0);
        let same = compare(&base, &recorded(snapshot(1.0, 5.0, 1.0)));
        assert_eq!(same.scores[1].verdict, Verdict::Info);
        assert_eq!(same.verdict(), Verdict::Pass);
        // The trace's tolerance is 2 % of its span (1.0): 0.02.
        assert_eq!(same.trace.tolerance, 0.02);
        let moved = compare(&base, &recorded(snapshot(1.0, 1.0, 1.1)));
        assert_eq!(moved.trace.verdict, Verdict::Regressed);
        assert_eq!(moved.verdict(), Verdict::Regressed);
        assert_eq!(moved.regressions(), ["trace"]);
    }

    #[test]
    fn a_trace_change_that_comes_with_an_improvement_passes() {
        let base = snapshot(1.0, 1.0, 1.0);
        let better = compare(&base, &recorded(snapshot(0.5, 1.0, 1.1)));
        assert_eq!(better.scores[0].verdict, Verdict::Improved);
        assert_eq!(better.trace.verdict, Verdict::Changed);
        assert_eq!(better.verdict(), Verdict::Improved);
        let worse = compare(&base, &recorded(snapshot(2.0, 1.0, 1.0)));
        assert_eq!(worse.verdict(), Verdict::Regressed);
        assert_eq!(worse.regressions(), ["settling_time_s"]);
    }
}
