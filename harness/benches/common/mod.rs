//! What the benches share: the bundled scenarios, and a run of one recorded
//! as `scenario run` records it, on the master's thread, or not at all.

use std::hint::black_box;
use std::io::Cursor;
use std::path::Path;

use harness::build;
use harness::cosim::{Frame, Level, Observer, Run, simulate};
use harness::record::{BackgroundRecorder, Recorder, RunInfo};
use harness::scenario::{self, Scenario};

/// Observes nothing: the cost of the simulation alone.
pub struct Nothing;

impl Observer for Nothing {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        black_box(frame.plant.values());
        Ok(())
    }
    fn event(&mut self, _: u64, _: Level, _: &str) -> Result<(), String> {
        Ok(())
    }
}

/// The bundled scenario `name`.
pub fn bundled(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    scenario::load(&path).expect("the bundled scenario loads")
}

/// The run of `scenario`, built.
pub fn built(scenario: &Scenario) -> Run {
    build::build(scenario)
        .expect("the bundled scenario builds")
        .run
}

pub fn info() -> RunInfo {
    RunInfo {
        metadata: Default::default(),
        source_path: "bench.toml".into(),
        source_text: String::new(),
    }
}

/// A recorder of `run` into memory on the calling thread, with its 3D
/// picture.
fn recorder(run: &Run) -> Recorder<Cursor<Vec<u8>>> {
    let layouts = build::recorded_layouts(run);
    Recorder::new(
        Cursor::new(Vec::new()),
        &layouts,
        run.plant.bodies(),
        &info(),
    )
    .unwrap()
}

/// Runs `scenario` recording into memory on a thread of its own, as
/// `scenario run` does; the file.
pub fn recorded(scenario: &Scenario) -> Vec<u8> {
    let mut run = built(scenario);
    let layouts = build::recorded_layouts(&run);
    let bodies = run.plant.bodies().to_vec();
    let sink = Cursor::new(Vec::new());
    let mut recorder = BackgroundRecorder::start(sink, layouts, bodies, info());
    let outcome = simulate(&mut run, &mut recorder);
    let sink = recorder.finish(0, &serde_json::json!({}), &outcome);
    sink.unwrap().into_inner()
}

/// Runs `scenario` recording into memory on the master's thread; the file.
pub fn recorded_inline(scenario: &Scenario) -> Vec<u8> {
    let mut run = built(scenario);
    let mut recorder = recorder(&run);
    let outcome = simulate(&mut run, &mut recorder);
    let sink = recorder.finish(0, &serde_json::json!({}), &outcome);
    sink.unwrap().into_inner()
}

/// Runs `scenario` observed by nothing.
pub fn unrecorded(scenario: &Scenario) {
    simulate(&mut built(scenario), &mut Nothing);
}
