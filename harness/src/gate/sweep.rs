//! Sweeps: one scenario over a parameter grid and/or Monte Carlo draws, run
//! in parallel and split into shards that any batch engine can run.
//!
//! A sweep file (TOML) names a scenario and what to vary:
//!
//! ```toml
//! name = "pd_gains"                        # default: the file's stem
//! scenario = "../pd_step_flexible_joint.toml"  # relative to this file
//!
//! [grid]                                   # every combination
//! "controller.kp" = [300.0, 400.0, 500.0]
//! "controller.kd" = [30.0, 40.0]
//!
//! [monte_carlo]                            # model error: `draws` random models
//! draws = 20
//! seed = 7
//! [monte_carlo.parameters]
//! "plant.stiffness_nm_per_rad" = { uniform = [1800.0, 2200.0] }
//! "plant.link_inertia_kgm2" = { normal = { mean = 2.0, std = 0.1 } }
//! ```
//!
//! A parameter is a dotted path to a key of the scenario file (created if
//! absent, then checked like any scenario). The cases are the grid's
//! combinations (keys in sorted order, the first varying slowest) times the
//! draws: case `g·draws + d` is grid point `g` with draw `d`, and draw `d`
//! is the same model at every grid point (common random numbers, so that
//! grid points are compared on the same models). The draws come from one
//! ChaCha8 generator seeded with `seed`, parameter after parameter, draw
//! after draw: the same numbers on every machine and in every shard.
//!
//! Shard `i/n` (1 ≤ i ≤ n) runs the cases whose index `k` has
//! `k mod n = i − 1`; its results go to `shard-i-of-n.json`
//! ([`ShardResults`]), and [`super::merge`] joins them.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal, StandardUniform};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{GateError, sha256_hex};
use crate::cosim::{Outcome, Stop};
use crate::metrics::Scores;
use crate::runner::{RunOptions, run_scenario};
use crate::scenario::{self, Scenario};

/// A sweep file, read and checked.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep's name: the prefix of its cases' names.
    pub name: String,
    /// The sweep file.
    pub file: PathBuf,
    /// sha256 of the sweep file's bytes followed by the scenario file's.
    pub sha256: String,
    scenario_source: String,
    grid: Vec<(String, Vec<toml::Value>)>,
    monte_carlo: Option<MonteCarlo>,
}

/// The sweep file's fields.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: Option<String>,
    scenario: PathBuf,
    #[serde(default)]
    grid: BTreeMap<String, Vec<toml::Value>>,
    monte_carlo: Option<MonteCarlo>,
}

/// `[monte_carlo]`: random models.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct MonteCarlo {
    draws: usize,
    seed: u64,
    parameters: BTreeMap<String, Draw>,
}

/// How one Monte Carlo parameter is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Draw {
    /// Uniform on `[lo, hi)`: `{ uniform = [lo, hi] }`.
    Uniform([f64; 2]),
    /// Gaussian: `{ normal = { mean = …, std = … } }`.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
}

impl Draw {
    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Draw::Uniform([lo, hi]) => {
                let u: f64 = StandardUniform.sample(rng);
                lo + (hi - lo) * u
            }
            Draw::Normal { mean, std } => {
                let n: f64 = StandardNormal.sample(rng);
                mean + std * n
            }
        }
    }
}

/// One case of a sweep: its index and the parameters it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Its index among all the sweep's cases, from 0.
    pub index: usize,
    /// `(path, value)` for each parameter, grid ones first.
    pub parameters: Vec<(String, toml::Value)>,
}

/// Shard `index` of `count` (`i/n` on the command line, 1 ≤ i ≤ n).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, from 1.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole sweep: shard 1 of 1.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether case `k` is this shard's.
    pub fn has(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    /// The file of this shard's results: `shard-i-of-n.json`.
    pub fn file_name(&self) -> String {
        format!("shard-{}-of-{}.json", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        let bad = || format!("`{text}`: expected i/n with 1 ≤ i ≤ n, e.g. 2/3");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index < 1 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What one case gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseResult {
    /// The case's index.
    pub case: usize,
    /// Its name, `<sweep>-NNNN`.
    pub name: String,
    /// The parameters it set, by path.
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// Whether the run completed.
    pub completed: bool,
    /// Why it failed, if it did.
    pub failure: Option<String>,
    /// Its scores (`null` where not defined).
    pub scores: Scores,
    /// Its recording.
    pub recording: PathBuf,
}

/// The results of one shard: `shard-i-of-n.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardResults {
    /// The sweep's name.
    pub sweep: String,
    /// The sweep's [`Sweep::sha256`]: shards of one sweep share it.
    pub sha256: String,
    /// How many cases the whole sweep has.
    pub cases: usize,
    /// Which shard.
    pub shard: Shard,
    /// The shard's cases, by index.
    pub results: Vec<CaseResult>,
}

impl ShardResults {
    /// Writes the results to `dir/shard-i-of-n.json` and returns the path.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, GateError> {
        let path = dir.join(self.shard.file_name());
        let text = serde_json::to_string_pretty(self).expect("results serialize");
        std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::write(&path, text + "\n"))
            .map_err(|source| GateError::Io {
                path: path.clone(),
                source,
            })?;
        Ok(path)
    }

    /// Reads results written by [`ShardResults::write`].
    pub fn read(path: &Path) -> Result<Self, GateError> {
        let text = std::fs::read_to_string(path).map_err(|source| GateError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| GateError::Sweep {
            file: path.to_path_buf(),
            message: format!("not the results of a sweep shard: {e}"),
        })
    }
}

impl Sweep {
    /// Reads the sweep file at `file` and the scenario it names.
    pub fn load(file: &Path) -> Result<Self, GateError> {
        let fail = |message: String| GateError::Sweep {
            file: file.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(file).map_err(|e| fail(e.to_string()))?;
        let spec: SweepFile = toml::from_str(&text).map_err(|e| fail(e.to_string()))?;
        let scenario_file = file.parent().unwrap_or(Path::new("")).join(&spec.scenario);
        let scenario_source = std::fs::read_to_string(&scenario_file)
            .map_err(|e| fail(format!("scenario {}: {e}", scenario_file.display())))?;
        if let Some((path, _)) = spec.grid.iter().find(|(_, values)| values.is_empty()) {
            return Err(fail(format!("grid.\"{path}\" has no values")));
        }
        if spec.monte_carlo.as_ref().is_some_and(|mc| mc.draws == 0) {
            return Err(fail("monte_carlo.draws is 0; allowed: 1 or more".into()));
        }
        let name = spec.name.unwrap_or_else(|| super::stem(file));
        Ok(Sweep {
            sha256: sha256_hex(format!("{text}{scenario_source}").as_bytes()),
            name,
            file: file.to_path_buf(),
            scenario_source,
            grid: spec.grid.into_iter().collect(),
            monte_carlo: spec.monte_carlo,
        })
    }

    /// Every case of the sweep, in index order.
    pub fn cases(&self) -> Vec<Case> {
        let draws = self.draws();
        let mut points: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
        for (path, values) in &self.grid {
            points = points
                .into_iter()
                .flat_map(|point| {
                    values.iter().map(move |v| {
                        let mut next = point.clone();
                        next.push((path.clone(), v.clone()));
                        next
                    })
                })
                .collect();
        }
        let cases = points.into_iter().flat_map(|point| {
            draws
                .iter()
                .map(move |draw| [point.clone(), draw.clone()].concat())
        });
        cases
            .enumerate()
            .map(|(index, parameters)| Case { index, parameters })
            .collect()
    }

    /// The Monte Carlo draws (one empty draw without `[monte_carlo]`).
    fn draws(&self) -> Vec<Vec<(String, toml::Value)>> {
        let Some(mc) = &self.monte_carlo else {
            return vec![Vec::new()];
        };
        let mut rng = ChaCha8Rng::seed_from_u64(mc.seed);
        (0..mc.draws)
            .map(|_| {
                let draw = mc
                    .parameters
                    .iter()
                    .map(|(path, d)| (path.clone(), d.sample(&mut rng).into()));
                draw.collect()
            })
            .collect()
    }

    /// The name of case `index`: `<sweep>-NNNN`.
    pub fn case_name(&self, index: usize) -> String {
        format!("{}-{index:04}", self.name)
    }

    /// The scenario of `case`: the sweep's scenario with the case's
    /// parameters set and its name, as TOML text and checked.
    pub fn scenario(&self, case: &Case) -> Result<(String, Scenario), GateError> {
        let fail = |message: String| GateError::Sweep {
            file: self.file.clone(),
            message: format!("case {}: {message}", case.index),
        };
        let mut doc: toml::Table = self
            .scenario_source
            .parse()
            .map_err(|e: toml::de::Error| fail(e.to_string()))?;
        for (path, value) in &case.parameters {
            set(&mut doc, path, value.clone()).map_err(fail)?;
        }
        doc.insert("name".into(), self.case_name(case.index).into());
        let text = toml::to_string(&doc).map_err(|e| fail(e.to_string()))?;
        let scenario =
            scenario::parse(&self.case_path(case), &text).map_err(|e| fail(e.to_string()))?;
        Ok((text, scenario))
    }

    /// The name a case's scenario goes by in messages and recordings.
    fn case_path(&self, case: &Case) -> PathBuf {
        PathBuf::from(format!("{} case {}", self.file.display(), case.index))
    }

    /// Runs the cases of `shard` in parallel, recording each to a new file
    /// in `dir/runs/`, calling `progress` after each; every case is checked
    /// before any runs. Once `stop` is requested, the runs going end at
    /// their next tick (their files finished), no case starts, and the
    /// shard has no results: [`GateError::Stopped`].
    pub fn run(
        &self,
        shard: Shard,
        dir: &Path,
        progress: &(dyn Fn() + Sync),
        stop: &Stop,
    ) -> Result<ShardResults, GateError> {
        let all = self.cases();
        let total = all.len();
        let mine: Vec<(Case, (String, Scenario))> = all
            .into_iter()
            .filter(|c| shard.has(c.index))
            .map(|c| self.scenario(&c).map(|s| (c, s)))
            .collect::<Result<_, _>>()?;
        let options = RunOptions {
            out: None,
            runs_dir: dir.join("runs"),
            stop: stop.clone(),
        };
        let stopped = |reason: &str| GateError::Stopped {
            file: self.file.clone(),
            reason: reason.to_string(),
        };
        let results = mine
            .par_iter()
            .map(|(case, (text, scenario))| {
                if let Some(reason) = stop.requested() {
                    return Err(stopped(reason));
                }
                let report =
                    run_scenario(scenario, &self.case_path(case), text, &options, &mut ())?;
                if let Outcome::Interrupted { reason, .. } = &report.outcome {
                    return Err(stopped(reason));
                }
                progress();
                let failure = report
                    .outcome
                    .failure()
                    .map(|(t_s, reason)| format!("at t = {t_s} s: {reason}"));
                Ok(CaseResult {
                    case: case.index,
                    name: report.name,
                    parameters: case
                        .parameters
                        .iter()
                        .map(|(p, v)| (p.clone(), serde_json::json!(v)))
                        .collect(),
                    completed: failure.is_none(),
                    failure,
                    scores: report.scores,
                    recording: report.path,
                })
            })
            .collect::<Result<Vec<_>, GateError>>()?;
        Ok(ShardResults {
            sweep: self.name.clone(),
            sha256: self.sha256.clone(),
            cases: total,
            shard,
            results,
        })
    }
}

/// Sets the key at dotted `path` of `doc` to `value`, creating tables on
/// the way.
fn set(doc: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let (parents, key) = path.rsplit_once('.').map_or(("", path), |(p, k)| (p, k));
    let mut table = doc;
    for part in parents.split('.').filter(|p| !p.is_empty()) {
        table = table
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{path}`: `{part}` is not a table"))?;
    }
    table.insert(key.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_is_i_of_n_and_takes_every_nth_case() {
        let shard: Shard = "2/3".parse().unwrap();
        assert_eq!(shard, Shard { index: 2, count: 3 });
        let mine: Vec<usize> = (0..8).filter(|&k| shard.has(k)).collect();
        assert_eq!(mine, [1, 4, 7]);
        for bad in ["0/3", "4/3", "3", "a/b"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn set_replaces_a_nested_key_and_creates_missing_tables() {
        let mut doc: toml::Table = "[plant]\nkind = \"x\"\nk = 1.0\n".parse().unwrap();
        set(&mut doc, "plant.k", 2.0.into()).unwrap();
        set(&mut doc, "reference.shaper.freq_hz", 3.0.into()).unwrap();
        set(&mut doc, "seed", 9.into()).unwrap();
        assert_eq!(doc["plant"]["k"].as_float(), Some(2.0));
        assert_eq!(doc["reference"]["shaper"]["freq_hz"].as_float(), Some(3.0));
        assert_eq!(doc["seed"].as_integer(), Some(9));
        assert!(set(&mut doc, "plant.kind.x", 1.into()).is_err());
    }
}
