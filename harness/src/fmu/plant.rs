//! An FMU as a [`Plant`]: ports laid out from the scenario's mapping, each
//! step one communication step of the backend.
//!
//! Starting an FMU can fail at run time (a worker that will not start, an
//! FMU that refuses to initialize). The plant is then built anyway, with
//! its ports, and its first step fails with the reason, so that the run is
//! recorded and fails like any other instead of stopping the process.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Mutex;
use std::time::Duration;

use models::Plant;
use models::plant::PlantError;
use models::port::{Layout, Port};

use super::mapping::{Mapping, PortMap, description_of, map};
use super::{Backend, Setup, export, start};
use crate::scenario::FmuPlantSpec;

/// The instance name settle gives its FMUs.
const INSTANCE: &str = "settle";

/// An FMU plant.
pub struct FmuPlant {
    inputs: Layout,
    outputs: Layout,
    backend: Result<Box<dyn Backend>, String>,
    values: Vec<f64>,
    t_s: f64,
    // Holds settle's own export of a plant for as long as the run.
    _exported: Option<tempfile::TempDir>,
}

impl FmuPlant {
    /// The plant of a checked `spec`, started; see the module docs for
    /// what happens when starting fails. (The FMU was checked when the
    /// scenario was loaded; should it have changed since, the run fails.)
    pub fn start(spec: &FmuPlantSpec) -> Self {
        let mapping = description_of(spec)
            .map_err(|p| p.message)
            .and_then(|description| map(spec, &description).map_err(describe));
        let (inputs, outputs) = match &mapping {
            Ok(m) => (m.inputs.clone(), m.outputs.clone()),
            Err(_) => (unmapped(&spec.inputs), unmapped(&spec.outputs)),
        };
        let outputs = layout(&outputs, "FMU output");
        let mut plant = FmuPlant {
            inputs: layout(&inputs, "FMU input"),
            values: vec![0.0; outputs.len()],
            outputs,
            backend: Err(String::new()),
            t_s: 0.0,
            _exported: None,
        };
        plant.backend = match mapping {
            Ok(mapping) => plant.started(spec, &mapping),
            Err(reason) => Err(format!("the FMU no longer fits the scenario: {reason}")),
        };
        plant
    }

    /// The backend of `spec`, with the initial outputs in `self.values`.
    fn started(
        &mut self,
        spec: &FmuPlantSpec,
        mapping: &Mapping,
    ) -> Result<Box<dyn Backend>, String> {
        let fmu = match (&spec.file, &spec.export) {
            (Some(file), _) => file.clone(),
            (None, Some(scenario)) => {
                let dir = tempfile::Builder::new()
                    .prefix("settle-export-")
                    .tempdir()
                    .map_err(|e| format!("cannot make a folder for the exported FMU: {e}"))?;
                let fmu = dir.path().join("plant.fmu");
                export::export_scenario(scenario, &fmu, export::Compression::Stored)
                    .map_err(|e| format!("exporting the plant of {}: {e}", scenario.display()))?;
                self._exported = Some(dir);
                fmu
            }
            (None, None) => unreachable!("checked when loaded"),
        };
        let setup = Setup {
            fmu,
            instance: INSTANCE.to_string(),
            start_time_s: 0.0,
            values: mapping.values.clone(),
            inputs: flat(&mapping.inputs),
            outputs: flat(&mapping.outputs),
        };
        let timeout = Duration::from_secs_f64(spec.step_timeout_s);
        let (backend, initial) = start(spec.backend, &setup, spec.python.as_deref(), timeout)?;
        self.values = initial;
        Ok(backend)
    }
}

impl Plant for FmuPlant {
    fn inputs(&self) -> &Layout {
        &self.inputs
    }

    fn outputs(&self) -> &Layout {
        &self.outputs
    }

    fn step(&mut self, input: &[f64], dt_s: f64) -> Result<(), PlantError> {
        let backend = self
            .backend
            .as_mut()
            .map_err(|e| PlantError::Other(format!("the FMU could not be started: {e}")))?;
        backend
            .step(self.t_s, dt_s, input, &mut self.values)
            .map_err(PlantError::Other)?;
        self.t_s += dt_s;
        Ok(())
    }

    fn output(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.values);
    }
}

/// The ports of `maps`, one element per variable.
fn layout(maps: &[PortMap], description: &'static str) -> Layout {
    Layout::new(
        maps.iter()
            .map(|m| {
                Port::new(
                    intern(&m.port),
                    intern(&m.unit),
                    m.value_references.len(),
                    description,
                )
            })
            .collect(),
    )
}

/// The ports of a mapping table, without their variables.
fn unmapped(table: &BTreeMap<String, Vec<String>>) -> Vec<PortMap> {
    table
        .iter()
        .map(|(port, names)| PortMap {
            port: port.clone(),
            value_references: vec![0; names.len()],
            unit: String::new(),
        })
        .collect()
}

/// Mapping problems as one line.
fn describe(problems: Vec<crate::scenario::Problem>) -> String {
    problems
        .into_iter()
        .map(|p| format!("{}: {}", p.path, p.message))
        .collect::<Vec<_>>()
        .join("; ")
}

/// All value references of `maps`, in port order.
fn flat(maps: &[PortMap]) -> Vec<u32> {
    maps.iter()
        .flat_map(|m| m.value_references.iter().copied())
        .collect()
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
