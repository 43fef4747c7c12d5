//! An FMU as a [`Plant`]: ports laid out from the scenario's mapping, each
//! step one communication step of the backend.
//!
//! The FMU is read, mapped and started once, when the run is built. A
//! mapping that does not fit is a problem of the scenario. Starting can also
//! fail at run time (a worker that will not start, an FMU that refuses to
//! initialize): the plant is then built anyway, with its ports, and its
//! first step fails with the reason, so that the run is recorded and fails
//! like any other instead of stopping the process.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use models::Plant;
use models::plant::PlantError;
use models::port::{Layout, Port};

use super::description::{FmiVersion, VariableType};
use super::mapping::{PortMap, fit};
use super::{Backend, Group, Outputs, Setup, Stepped, export, start};
use crate::scenario::{FmuPlantSpec, Problem};

/// The instance name settle gives its FMUs.
const INSTANCE: &str = "settle";

/// An FMU plant.
pub struct FmuPlant {
    inputs: Layout,
    outputs: Layout,
    backend: Result<Box<dyn Backend>, String>,
    /// The outputs as the backend writes them ([`Outputs`]' order).
    values: Vec<f64>,
    /// Where each of `values` goes in the ports' order.
    order: Vec<usize>,
    /// The String outputs logged as events: name, and the value last
    /// logged (`None` before the first).
    events: Vec<(String, Option<String>)>,
    t_s: f64,
    // Holds settle's own export of a plant for as long as the run.
    _exported: Option<tempfile::TempDir>,
}

impl FmuPlant {
    /// The plant of `spec`, its FMU mapped and started; see the module
    /// docs for what happens when starting fails.
    ///
    /// # Errors
    ///
    /// An FMU that cannot be had or read, or a mapping that does not fit
    /// it, as problems at their fields.
    pub fn start(spec: &FmuPlantSpec) -> Result<Self, Vec<Problem>> {
        let (fmu, exported) = fmu_file(spec).map_err(|p| vec![p])?;
        let mapping = fit(spec, &fmu)?;
        let outputs = layout(&mapping.outputs, "FMU output");
        let (mut typed, order) = typed_outputs(&mapping.outputs);
        typed.string = mapping.events.iter().map(|(_, vr)| *vr).collect();
        let setup = Setup {
            fmu,
            instance: INSTANCE.to_string(),
            start_time_s: 0.0,
            values: mapping.values.clone(),
            inputs: mapping
                .inputs
                .iter()
                .flat_map(|m| m.value_references.iter().copied())
                .collect(),
            input_values: mapping.inputs.iter().map(PortMap::size).sum(),
            outputs: typed,
        };
        let timeout = Duration::from_secs_f64(spec.step_timeout_s);
        let (backend, values) = match start(spec.backend, &setup, spec.python.as_deref(), timeout) {
            Ok((backend, initial)) => (Ok(backend), initial),
            Err(reason) => (Err(reason), vec![0.0; outputs.len()]),
        };
        Ok(FmuPlant {
            inputs: layout(&mapping.inputs, "FMU input"),
            outputs,
            backend,
            values,
            order,
            events: mapping
                .events
                .iter()
                .map(|(name, _)| (name.clone(), None))
                .collect(),
            t_s: 0.0,
            _exported: exported,
        })
    }
}

/// The FMU file of `spec`: its `file`, or settle's export of the plant of
/// its `export` scenario into a temporary folder (returned, to be held for
/// the run).
fn fmu_file(spec: &FmuPlantSpec) -> Result<(PathBuf, Option<tempfile::TempDir>), Problem> {
    let exported = |message: String| Problem {
        path: "plant.export".into(),
        message,
        allowed: "a scenario file whose plant settle can export (not itself an FMU)".into(),
    };
    match (&spec.file, &spec.export) {
        (Some(file), _) => Ok((file.clone(), None)),
        (None, Some(scenario)) => {
            let dir = tempfile::Builder::new()
                .prefix("settle-export-")
                .tempdir()
                .map_err(|e| exported(format!("cannot make a folder for the exported FMU: {e}")))?;
            let fmu = dir.path().join("plant.fmu");
            export::export_scenario(
                scenario,
                &fmu,
                FmiVersion::Fmi2,
                export::Compression::Stored,
            )
            .map_err(|e| {
                exported(format!(
                    "exporting the plant of {}: {e}",
                    scenario.display()
                ))
            })?;
            Ok((fmu, Some(dir)))
        }
        (None, None) => Err(Problem {
            path: "plant.file".into(),
            message: "give exactly one of `file` and `export`".into(),
            allowed:
                "`file = \"X.fmu\"`, or `export = \"SCENARIO.toml\"` for that scenario's plant"
                    .into(),
        }),
    }
}

impl Plant for FmuPlant {
    fn inputs(&self) -> &Layout {
        &self.inputs
    }

    fn outputs(&self) -> &Layout {
        &self.outputs
    }

    fn started(&self) -> Result<(), PlantError> {
        match &self.backend {
            Ok(_) => Ok(()),
            Err(e) => Err(not_started(e)),
        }
    }

    fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), PlantError> {
        let backend = self.backend.as_mut().map_err(|e| not_started(e))?;
        let stepped = backend
            .step(self.t_s, dt_s, input, &mut self.values)
            .map_err(PlantError::Other)?;
        match stepped {
            Stepped::Done => {
                self.t_s += dt_s;
                Ok(())
            }
            Stepped::Terminated { t_s, how } => {
                self.t_s = t_s;
                Err(PlantError::Ended {
                    t_s,
                    reason: how.reason().into(),
                })
            }
        }
    }

    fn output(&self, out: &mut [f64]) {
        for (value, &k) in self.values.iter().zip(&self.order) {
            out[k] = *value;
        }
    }

    /// `name = "value"` for each String output of `[plant] events` whose
    /// value differs from the one last said (every one, the first time).
    fn notices(&mut self, out: &mut Vec<String>) {
        let Ok(backend) = &self.backend else {
            return;
        };
        for ((name, said), now) in self.events.iter_mut().zip(backend.strings()) {
            if said.as_deref() != Some(now.as_str()) {
                out.push(format!("{name} = {now:?}"));
                *said = Some(now.clone());
            }
        }
    }
}

/// The error of a plant whose FMU did not start for `reason`.
fn not_started(reason: &str) -> PlantError {
    PlantError::Other(format!("the FMU could not be started: {reason}"))
}

/// The ports of `maps`, one element per variable.
fn layout(maps: &[PortMap], description: &'static str) -> Layout {
    Layout::new(
        maps.iter()
            .map(|m| Port::new(intern(&m.port), intern(&m.unit), m.size(), description))
            .collect(),
    )
}

/// The output variables of `maps` in a group per type (FMI 2.0's Real
/// and Integer, then FMI 3.0's numeric types, which hold the Enumeration
/// and Boolean of both), and for each value a backend writes ([`Outputs`]'
/// order) its place in the ports' order.
fn typed_outputs(maps: &[PortMap]) -> (Outputs, Vec<usize>) {
    // Each variable with its type, size and first place in the ports.
    let mut place = 0;
    let variables: Vec<(u32, VariableType, usize, usize)> = maps
        .iter()
        .flat_map(|m| {
            m.value_references
                .iter()
                .zip(&m.types)
                .zip(&m.sizes)
                .map(|((vr, kind), size)| (*vr, *kind, *size))
        })
        .map(|(vr, kind, size)| {
            place += size;
            (vr, kind, size, place - size)
        })
        .collect();
    let mut order = Vec::with_capacity(place);
    let mut numbers = Vec::new();
    let kinds = [VariableType::Real, VariableType::Integer];
    for kind in kinds.into_iter().chain(VariableType::FMI3_NUMBERS) {
        let members: Vec<_> = variables.iter().filter(|v| v.1 == kind).collect();
        if members.is_empty() {
            continue;
        }
        for (_, _, size, first) in &members {
            order.extend(*first..first + size);
        }
        numbers.push(Group {
            kind,
            value_references: members.iter().map(|v| v.0).collect(),
            values: members.iter().map(|v| v.2).sum(),
        });
    }
    let outputs = Outputs {
        numbers,
        string: Vec::new(),
    };
    (outputs, order)
}

/// `name` as a `&'static str` (ports are named by static strings): each
/// distinct name is leaked once, so memory is bounded by the names used.
fn intern(name: &str) -> &'static str {
    static NAMES: Mutex<BTreeSet<&'static str>> = Mutex::new(BTreeSet::new());
    let mut names = NAMES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(known) = names.get(name) {
        return known;
    }
    let leaked: &'static str = Box::leak(name.to_string().into_boxed_str());
    names.insert(leaked);
    leaked
}
