//! What a run is scored on, and getting those traces either live from the
//! master or back from a recording — the same traces both ways, so any
//! recorded run can be rescored to the same numbers.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::cosim::{Frame, Level, Observer, Outcome, Run, seconds};
use crate::metrics::{ScoreSpec, Scores, Traces};
use crate::record::{ReadError, Recording, SignalPath, topics};
use crate::scenario::{Scenario, Target};

/// Which signals are scored, against what, over which motion; recorded in
/// the `scenario` metadata record under `scoring`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoringPlan {
    /// The scored signal.
    pub signal: String,
    /// What it should follow: a recorded element or a constant.
    pub target: Target,
    /// Ports of `/tick.actuators` whose elements are the efforts (N·m ports).
    pub effort_ports: Vec<String>,
    /// When the reference starts moving (s).
    pub motion_start_s: f64,
    /// When it has arrived (s).
    pub motion_end_s: f64,
    /// Settling band, a fraction of the step.
    pub settling_band: f64,
    /// When the reference would have arrived without shaping (s).
    pub unshaped_end_s: f64,
    /// The target's jerk, when the target is a reference position.
    pub target_jerk: Option<String>,
    /// The scored signal's unit, from its port: known when the run is
    /// built, and read back from the channel's metadata when a recording
    /// is rescored (so not recorded here); `None` where the recording does
    /// not say.
    #[serde(skip)]
    pub signal_unit: Option<String>,
}

impl ScoringPlan {
    /// The plan of `scenario`, whose components are `run`, scoring
    /// `signal` (a recorded element, in `signal_unit`); its motion would
    /// end at `unshaped_end_s` without shaping.
    pub fn of(
        scenario: &Scenario,
        run: &Run,
        signal: &SignalPath,
        signal_unit: &str,
        unshaped_end_s: f64,
    ) -> Self {
        let target = match (&scenario.score.target, &scenario.reference) {
            (Some(target), _) => target.clone(),
            (None, Some(_)) => Target::Signal(format!("{}.q[{}]", topics::REFERENCE, signal.index)),
            (None, None) => Target::Final,
        };
        let effort_ports = run
            .controller
            .command_layout()
            .ports()
            .iter()
            .filter(|p| p.unit == "N·m")
            .map(|p| p.name.to_string())
            .collect();
        let target_jerk = match &target {
            Target::Signal(path) => SignalPath::parse(path).ok(),
            Target::Value(_) | Target::Final => None,
        }
        .filter(|p| p.group == topics::REFERENCE && p.port == "q")
        .map(|p| format!("{}.qddd[{}]", topics::REFERENCE, p.index));
        ScoringPlan {
            signal: signal.to_string(),
            target,
            target_jerk,
            effort_ports,
            motion_start_s: run.reference.start_s(),
            motion_end_s: run.reference.end_s(),
            settling_band: scenario.score.settling_band,
            unshaped_end_s,
            signal_unit: Some(signal_unit.to_string()),
        }
    }

    /// The metrics' view of the motion.
    pub fn spec(&self) -> ScoreSpec {
        ScoreSpec {
            motion_start_s: self.motion_start_s,
            motion_end_s: self.motion_end_s,
            settling_band: self.settling_band,
            unshaped_end_s: self.unshaped_end_s,
        }
    }

    /// The plan's paths, parsed: the scored signal, what it follows, and
    /// the target's jerk.
    fn paths(&self) -> Result<(SignalPath, Followed, Option<SignalPath>), String> {
        let target = match &self.target {
            Target::Signal(path) => Followed::Signal(SignalPath::parse(path)?),
            Target::Value(v) => Followed::Value(*v),
            Target::Final => Followed::Final,
        };
        let jerk = self
            .target_jerk
            .as_deref()
            .map(SignalPath::parse)
            .transpose()?;
        Ok((SignalPath::parse(&self.signal)?, target, jerk))
    }

    /// Why the plan cannot score a run, if it cannot: a path that does not
    /// parse, motion times that are not finite or end before they start, a
    /// settling band that is not a finite fraction ≥ 0 (what
    /// [`crate::metrics::score`] requires).
    pub fn check(&self) -> Result<(), String> {
        self.paths()?;
        let times = [self.motion_start_s, self.motion_end_s, self.unshaped_end_s];
        if !times.iter().all(|t| t.is_finite()) || self.motion_end_s < self.motion_start_s {
            return Err(format!(
                "the motion must start and end at finite times, the end not before the start \
                 (start {} s, end {} s, unshaped end {} s)",
                self.motion_start_s, self.motion_end_s, self.unshaped_end_s
            ));
        }
        if !(self.settling_band.is_finite() && self.settling_band >= 0.0) {
            return Err(format!(
                "the settling band must be a finite fraction ≥ 0, not {}",
                self.settling_band
            ));
        }
        Ok(())
    }

    /// The traces of the plan from recording `recording`, checked to be
    /// what [`crate::metrics::score`] takes: every trace sampled at the
    /// scored signal's times (which [`Recording::vectors`] checks to
    /// increase), and every effort port of one length throughout.
    pub fn traces_from(&self, recording: &Recording) -> Result<Traces, ReadError> {
        let content = |message: String| ReadError::Content {
            path: recording.path().to_path_buf(),
            message,
        };
        let (signal_path, target_path, jerk_path) = self.paths().map_err(content)?;
        // Every trace in one pass over the file: the signal, the target
        // and the jerk if they are recorded, then the effort ports.
        let target_signal = match &target_path {
            Followed::Signal(path) => Some(path),
            Followed::Value(_) | Followed::Final => None,
        };
        let elements: Vec<&SignalPath> = std::iter::once(&signal_path)
            .chain(target_signal)
            .chain(jerk_path.as_ref())
            .collect();
        let wanted: Vec<(&str, &str)> = elements
            .iter()
            .map(|p| (p.group.as_str(), p.port.as_str()))
            .chain(
                self.effort_ports
                    .iter()
                    .map(|p| (topics::ACTUATORS, p.as_str())),
            )
            .collect();
        let mut read = recording.vectors_of(&wanted)?.into_iter();
        let mut next_element = |path: &SignalPath| {
            recording.element(path, read.next().expect("one read per port asked"))
        };
        let (t_s, response) = next_element(&signal_path)?;
        let mut aligned = |path: &SignalPath| -> Result<Vec<f64>, ReadError> {
            let (t, values) = next_element(path)?;
            if t != t_s {
                return Err(misaligned(recording, &path.group));
            }
            Ok(values)
        };
        let target = match &target_path {
            Followed::Signal(path) => aligned(path)?,
            Followed::Value(v) => vec![*v; t_s.len()],
            Followed::Final => final_values(&response),
        };
        let target_jerk = match &jerk_path {
            Some(path) => aligned(path)?,
            None => Vec::new(),
        };
        let mut effort = Vec::new();
        for (port, (t_effort, vectors)) in self.effort_ports.iter().zip(read) {
            if t_effort != t_s {
                return Err(misaligned(recording, topics::ACTUATORS));
            }
            let joints = vectors.first().map_or(0, Vec::len);
            if let Some(k) = vectors.iter().position(|v| v.len() != joints) {
                return Err(content(format!(
                    "{}.{port} has {} elements at t = {} s and {joints} at first",
                    topics::ACTUATORS,
                    vectors[k].len(),
                    t_s[k]
                )));
            }
            effort.extend((0..joints).map(|i| vectors.iter().map(|v| v[i]).collect::<Vec<f64>>()));
        }
        Ok(Traces {
            t_s,
            response,
            target,
            effort,
            target_jerk,
        })
    }

    /// The `/metrics` message of a run scored `scores`
    /// ([`crate::record::schema::metrics`]): the scores that are defined
    /// (finite), and every score's unit.
    pub fn message(&self, scores: &Scores, outcome: &Outcome) -> Value {
        let (_, units) = scores_json(scores, self.signal_unit.as_deref());
        let metrics = scores
            .named()
            .into_iter()
            .filter(|(_, v, _)| v.is_finite())
            .map(|(n, v, _)| (n.to_string(), json!(v)))
            .collect();
        json!({
            "signal": self.signal,
            "target": self.target.to_string(),
            "outcome": outcome.status(),
            "metrics": Value::Object(metrics),
            "units": units,
        })
    }
}

/// The scores as JSON objects: name → value (`null` where not defined),
/// and name → unit, for a scored signal in `signal_unit`
/// ([`crate::metrics::Score::unit_for`]).
pub fn scores_json(scores: &Scores, signal_unit: Option<&str>) -> (Value, Value) {
    let named = scores.named_in(signal_unit);
    let values = named
        .iter()
        .map(|(n, v, _)| (n.to_string(), json!(v)))
        .collect();
    let units = named
        .iter()
        .map(|(n, _, u)| (n.to_string(), json!(u)))
        .collect();
    (Value::Object(values), Value::Object(units))
}

fn misaligned(recording: &Recording, topic: &str) -> ReadError {
    ReadError::Content {
        path: recording.path().to_path_buf(),
        message: format!("{topic} is not sampled at the times of the scored signal"),
    }
}

/// What the scored signal follows, resolved.
enum Followed {
    Signal(SignalPath),
    Value(f64),
    Final,
}

/// The last sample of `response`, as many times as it has samples.
fn final_values(response: &[f64]) -> Vec<f64> {
    vec![response.last().copied().unwrap_or(f64::NAN); response.len()]
}

/// Collects a plan's traces from the master as the run goes.
pub struct TraceCollector {
    signal: SignalPath,
    target: Followed,
    target_jerk: Option<SignalPath>,
    effort_ports: Vec<String>,
    traces: Traces,
}

impl TraceCollector {
    /// A collector for `plan`.
    pub fn new(plan: &ScoringPlan) -> Self {
        let (signal, target, target_jerk) = plan
            .paths()
            .expect("a plan built from a checked scenario names recorded elements");
        TraceCollector {
            signal,
            target,
            target_jerk,
            effort_ports: plan.effort_ports.clone(),
            traces: Traces::default(),
        }
    }

    /// The traces collected (a target of the final value known only now).
    pub fn into_traces(mut self) -> Traces {
        if let Followed::Final = self.target {
            self.traces.target = final_values(&self.traces.response);
        }
        self.traces
    }
}

/// The element at `path` in `frame`.
fn element(frame: &Frame, path: &SignalPath) -> f64 {
    let signals = match path.group.as_str() {
        topics::REFERENCE => frame.reference,
        topics::PLANT => frame.plant,
        topics::SENSORS => frame.sensed,
        topics::COMMAND => frame.command,
        topics::ACTUATORS => frame.applied,
        topics::INTERNAL => frame.internal,
        other => unreachable!("paths are checked against the recorded topics, not {other}"),
    };
    signals.get(&path.port)[path.index]
}

impl Observer for TraceCollector {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        let t = &mut self.traces;
        t.t_s.push(seconds(frame.t_ns));
        t.response.push(element(frame, &self.signal));
        t.target.push(match &self.target {
            Followed::Signal(path) => element(frame, path),
            Followed::Value(v) => *v,
            Followed::Final => f64::NAN,
        });
        if let Some(jerk) = &self.target_jerk {
            t.target_jerk.push(element(frame, jerk));
        }
        let efforts = self
            .effort_ports
            .iter()
            .flat_map(|p| frame.applied.get(p).iter().copied());
        for (k, u) in efforts.enumerate() {
            if t.effort.len() <= k {
                t.effort.push(Vec::new());
            }
            t.effort[k].push(u);
        }
        Ok(())
    }

    fn event(&mut self, _t_ns: u64, _level: Level, _message: &str) -> Result<(), String> {
        Ok(())
    }
}
