//! The recording: MCAP files of protobuf messages, each channel with its
//! `FileDescriptorSet`: settle's own for the per-tick signals (one packed
//! `repeated double` per port, [`schema::tick`], [`wire`]: the writer's
//! cheapest exact encoding, two fifths of JSON's bytes before compression and
//! no number printing), Foxglove's for the log and the 3D picture (which
//! Rerun reads only in protobuf); the scores once, in JSON with a
//! `jsonschema`.
//!
//! A run is recorded on these channels, log time = simulation time:
//!
//! | topic | message |
//! |---|---|
//! | `/tick` | `settle.Tick`: every signal of one tick, a field per group (below) |
//! | `/events` | `foxglove.Log`: start, motion start/end, saturation, failure |
//! | `/metrics` | the run's scores, once, at the end |
//! | `/tf` | `foxglove.FrameTransforms`: each body's pose, every [`TF_INTERVAL_NS`] (plants with a 3D picture) |
//! | `/scene` | `foxglove.SceneUpdate`: each body's shapes, once at t = 0 |
//!
//! The groups of `/tick`, each a message of one `repeated double` per port,
//! so that a plot path reads `/tick.plant.q[0]`:
//!
//! | field | holds |
//! |---|---|
//! | `reference` | desired `q`, `qd`, `qdd`, `qddd` per joint |
//! | `plant` | the plant's true outputs (`q`, `qd`, `theta`, …) |
//! | `sensors` | the same outputs as the controller senses them |
//! | `command` | the controller's command, held between samples |
//! | `actuators` | the command after rate limit and saturation |
//! | `internal` | the controller's internal signals |
//!
//! One message per tick, not one per group: MCAP indexes every message
//! with 16 bytes (its time and offset), more than a group's compressed
//! payload, and the readers of Foxglove and Lichtblick need those indexes.
//! Recordings of settle before this layout have a topic per group
//! (`/plant/state`, …, [`topics::LEGACY`]); [`Recording`] reads them too.
//!
//! plus a metadata record `scenario` (the resolved scenario, seed, versions,
//! git revision, what is scored), a metadata record `outcome`, and the
//! scenario file as an attachment. Chunks are zstd-compressed and closed
//! every [`FLUSH_INTERVAL_NS`] of simulation time, so a run killed midway
//! leaves a file readable up to the last flush: [`Recording::open`] reads
//! such a file up to there, and `scenario recover` writes what it holds
//! to a complete file.
//!
//! [`Recorder`] writes on the thread that calls it; `scenario run` records
//! with a [`BackgroundRecorder`], which makes a [`Recorder`] on a thread of
//! its own and writes the same file there while the master simulates on.

mod background;
mod path;
mod reader;
mod salvage;
mod scene;
mod schema;
mod wire;
mod writer;

pub use background::BackgroundRecorder;
pub use path::SignalPath;
pub use reader::{ReadError, Recording};
pub use salvage::{Cut, is_complete, salvage};
pub use writer::{RecordError, Recorder, RunInfo, create_file, create_new_file, next_run_path};

/// The recorded topics, and the signal groups of `/tick`.
pub mod topics {
    /// Every signal of one tick (`settle.Tick`).
    pub const TICK: &str = "/tick";
    /// The reference.
    pub const REFERENCE: &str = "/tick.reference";
    /// True plant outputs.
    pub const PLANT: &str = "/tick.plant";
    /// Sensed plant outputs.
    pub const SENSORS: &str = "/tick.sensors";
    /// Controller command.
    pub const COMMAND: &str = "/tick.command";
    /// Applied command.
    pub const ACTUATORS: &str = "/tick.actuators";
    /// Controller internals.
    pub const INTERNAL: &str = "/tick.internal";
    /// Events (foxglove.Log).
    pub const EVENTS: &str = "/events";
    /// Scores.
    pub const METRICS: &str = "/metrics";
    /// Body poses (foxglove.FrameTransforms).
    pub const TF: &str = "/tf";
    /// Body shapes (foxglove.SceneUpdate).
    pub const SCENE: &str = "/scene";
    /// The signal groups, in the order of [`crate::cosim::Frame`]'s fields
    /// and of `settle.Tick`'s fields (numbered from 1).
    pub const FRAME: [&str; 6] = [REFERENCE, PLANT, SENSORS, COMMAND, ACTUATORS, INTERNAL];
    /// The topic each group had in recordings with a topic per group, in
    /// [`FRAME`]'s order.
    pub const LEGACY: [&str; 6] = [
        "/reference",
        "/plant/state",
        "/sensors",
        "/control/command",
        "/actuators",
        "/control/internal",
    ];

    /// The field of `/tick` that holds signal group `group`
    /// (`/tick.plant` → `plant`).
    pub fn field(group: &str) -> Option<&str> {
        group.strip_prefix(TICK)?.strip_prefix('.')
    }

    /// Which of [`FRAME`] `group` is, by its name or its [`LEGACY`] topic.
    pub fn group_index(group: &str) -> Option<usize> {
        FRAME
            .iter()
            .zip(LEGACY)
            .position(|(name, legacy)| *name == group || legacy == group)
    }
}

/// Simulation time between two `/tf` messages (100 Hz: enough to watch, a
/// tenth of the size of every tick).
pub const TF_INTERVAL_NS: u64 = 10_000_000;

/// When `/tf` is written for a plant with `bodies`: from t = 0 every
/// [`TF_INTERVAL_NS`]; never without bodies (no `/tf`).
fn tf_schedule(bodies: &[models::plant::Body]) -> Option<Every> {
    (!bodies.is_empty()).then(|| Every::new(0, TF_INTERVAL_NS))
}

/// Simulation time between two flushes of the recording.
pub const FLUSH_INTERVAL_NS: u64 = 250_000_000;

/// A periodic schedule in simulation time: due at the first tick at or
/// after each multiple of `interval_ns` from `first_ns`.
#[derive(Debug, Clone, Copy)]
struct Every {
    next_ns: u64,
    interval_ns: u64,
}

impl Every {
    const fn new(first_ns: u64, interval_ns: u64) -> Self {
        Every {
            next_ns: first_ns,
            interval_ns,
        }
    }

    /// Whether the tick at `t_ns` is due.
    fn due(&self, t_ns: u64) -> bool {
        t_ns >= self.next_ns
    }

    /// Whether the tick at `t_ns` is due; if it is, on to the next time
    /// (the tick is served).
    fn serve(&mut self, t_ns: u64) -> bool {
        let due = self.due(t_ns);
        if due {
            self.next_ns += self.interval_ns;
        }
        due
    }
}
