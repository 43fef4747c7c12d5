//! What the gate compares: a run's scores and trace, from a baseline or from
//! a recording.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::Trace;
use crate::metrics::Scores;
use crate::record::{Cut, ReadError, Recording, SignalPath};
use crate::runner::rescore;
use crate::scenario::Tolerance;

/// One score of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// Its name, one of [`crate::metrics::SCORE_NAMES`].
    pub name: String,
    /// Its value; NaN where not defined.
    pub value: f64,
    /// Its unit, as in [`Scores::named`].
    pub unit: String,
}

/// A run's scores and the trace of its scored signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The file it was read from: a baseline or a recording.
    pub source: PathBuf,
    /// The scenario's name.
    pub scenario: String,
    /// The scored signal, as a plot path.
    pub signal: String,
    /// The scores, in the order of [`Scores::named`].
    pub scores: Vec<Score>,
    /// The scored signal over time.
    pub trace: Trace,
}

impl Snapshot {
    /// The value of score `name`; NaN if there is no such score.
    pub fn value(&self, name: &str) -> f64 {
        self.scores
            .iter()
            .find(|s| s.name == name)
            .map_or(f64::NAN, |s| s.value)
    }
}

/// The scores of [`Scores::named_in`] as [`Score`]s, for a scored signal
/// in `signal_unit`.
fn scores_of(scores: &Scores, signal_unit: Option<&str>) -> Vec<Score> {
    scores
        .named_in(signal_unit)
        .into_iter()
        .map(|(name, value, unit)| Score {
            name: name.to_string(),
            value,
            unit,
        })
        .collect()
}

/// A recorded run as the gate judges it: its snapshot, rescored from the
/// file alone, and how its scenario wants it judged.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The scores and the full-resolution trace.
    pub snapshot: Snapshot,
    /// The scenario's `[gate]` tolerances, per score name.
    pub tolerances: BTreeMap<String, Tolerance>,
    /// The scenario's settling band, which sets the trace's tolerance.
    pub settling_band: f64,
    /// Where the file was cut short, if it was (read up to there).
    pub cut: Option<Cut>,
}

impl Recorded {
    /// Reads the run recorded at `path`: the scores by
    /// [`rescore`], the scored signal's trace, and the tolerances from the
    /// resolved scenario in the `scenario` metadata record.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let recording = Recording::open(path)?;
        let (plan, scores) = rescore(&recording)?;
        let signal = SignalPath::parse(&plan.signal).map_err(|e| content(path, e))?;
        let (t_s, y) = recording.series(&signal)?;
        let resolved: serde_json::Value = recording
            .metadata("scenario")?
            .get("resolved")
            .and_then(|text| serde_json::from_str(text).ok())
            .ok_or_else(|| content(path, "the `scenario` metadata has no readable `resolved`"))?;
        let tolerances = serde_json::from_value(resolved["gate"].clone())
            .map_err(|e| content(path, format!("the resolved scenario's `gate`: {e}")))?;
        let scenario = resolved["name"]
            .as_str()
            .ok_or_else(|| content(path, "the resolved scenario has no `name`"))?;
        Ok(Recorded {
            snapshot: Snapshot {
                source: path.to_path_buf(),
                scenario: scenario.to_string(),
                signal: plan.signal.clone(),
                scores: scores_of(&scores, plan.signal_unit.as_deref()),
                trace: Trace::new(t_s, y),
            },
            tolerances,
            settling_band: plan.settling_band,
            cut: recording.cut().cloned(),
        })
    }
}

fn content(path: &Path, message: impl ToString) -> ReadError {
    ReadError::Content {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}
