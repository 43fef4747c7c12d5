//! The baseline of a gated scenario: `logs/baselines/<name>.json`.
//!
//! A baseline holds what a blessed run scored and how it moved, small and
//! readable in a diff (keys sorted, one score or trace point per line):
//!
//! ```json
//! {
//!   "gate": {
//!     "settling_time_s": {"abs":0.005,"rel":0.02}
//!   },
//!   "scenario": "pd_step_flexible_joint",
//!   "scores": {
//!     "added_delay_s": {"unit":"s","value":0.0},
//!     "rise_time_s": {"unit":"s","value":0.13},
//!     "settling_time_s": {"unit":"s","value":0.46}
//!   },
//!   "sha256": "9f2c…",
//!   "trace": {
//!     "points": [
//!       [0.0,0.0],
//!       [0.007,0.0]
//!     ],
//!     "signal": "/tick.plant.q[0]",
//!     "stride": 7,
//!     "tolerance": 0.0224
//!   }
//! }
//! ```
//!
//! `scores` has every score, `null` where not defined, with its unit;
//! `gate` the scenario's tolerances when blessed; `sha256` the scenario
//! file's content hash; `trace` every `stride`-th sample of the scored
//! signal as `[t_s, value]` ([`Trace::compact_stride`]) and the trace
//! tolerance that went with it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::snapshot::{Recorded, Score, Snapshot};
use super::{GateError, Trace, json};
use crate::scenario::Tolerance;

/// A baseline file's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// The scenario's name.
    pub scenario: String,
    /// sha256 of the scenario file's bytes, in hex.
    pub sha256: String,
    /// Every score by name.
    pub scores: BTreeMap<String, BaselineScore>,
    /// The scenario's `[gate]` tolerances.
    pub gate: BTreeMap<String, Tolerance>,
    /// The compact trace of the scored signal.
    pub trace: BaselineTrace,
}

/// One score of a baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineScore {
    /// The value; `None` (`null`) where not defined.
    pub value: Option<f64>,
    /// The unit.
    pub unit: String,
}

/// The compact trace of a baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineTrace {
    /// The scored signal, as a plot path.
    pub signal: String,
    /// One point kept every `stride` samples.
    pub stride: usize,
    /// The trace tolerance when blessed (signal units).
    pub tolerance: f64,
    /// `[t_s, value]` pairs.
    pub points: Vec<[f64; 2]>,
}

impl Baseline {
    /// The baseline of run `recorded` of a scenario file whose content hash
    /// is `sha256`.
    pub fn of(recorded: &Recorded, sha256: &str) -> Self {
        let snapshot = &recorded.snapshot;
        let full = &snapshot.trace;
        let stride = full.compact_stride();
        let compact = full.every(stride);
        let scores = snapshot.scores.iter().map(|s| {
            let value = Some(s.value).filter(|v| !v.is_nan());
            let score = BaselineScore {
                value,
                unit: s.unit.clone(),
            };
            (s.name.clone(), score)
        });
        Baseline {
            scenario: snapshot.scenario.clone(),
            sha256: sha256.to_string(),
            scores: scores.collect(),
            gate: recorded.tolerances.clone(),
            trace: BaselineTrace {
                signal: snapshot.signal.clone(),
                stride,
                tolerance: recorded.settling_band * full.span(),
                points: compact
                    .t_s
                    .iter()
                    .zip(&compact.y)
                    .map(|(&t, &y)| [t, y])
                    .collect(),
            },
        }
    }

    /// The file of scenario `name`'s baseline in `dir`.
    pub fn path(dir: &Path, name: &str) -> PathBuf {
        dir.join(format!("{name}.json"))
    }

    /// Reads the baseline at `path`; `None` if there is no such file.
    pub fn read(path: &Path) -> Result<Option<Self>, GateError> {
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(GateError::Io {
                    path: path.to_path_buf(),
                    source,
                });
            }
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| GateError::BadBaseline {
                name: super::stem(path),
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    }

    /// Writes the baseline to [`Baseline::path`] in `dir` (created if need
    /// be), replacing what was there, and returns the path.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, GateError> {
        let path = Self::path(dir, &self.scenario);
        let io = |source| GateError::Io {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(io)?;
        let value = serde_json::to_value(self).expect("baselines serialize");
        std::fs::write(&path, json::pretty(&value)).map_err(io)?;
        Ok(path)
    }

    /// The baseline as a snapshot read from `source`.
    pub fn snapshot(&self, source: &Path) -> Snapshot {
        let scores = self.scores.iter().map(|(name, s)| Score {
            name: name.clone(),
            value: s.value.unwrap_or(f64::NAN),
            unit: s.unit.clone(),
        });
        let (t_s, y) = self.trace.points.iter().map(|&[t, y]| (t, y)).unzip();
        Snapshot {
            source: source.to_path_buf(),
            scenario: self.scenario.clone(),
            signal: self.trace.signal.clone(),
            scores: scores.collect(),
            trace: Trace::new(t_s, y),
        }
    }
}

/// sha256 of `bytes`, in lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_is_sha256() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
