//! Writing a run to MCAP as it goes.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions};
use models::plant::Body;
use models::port::{Layout, Signals};
use serde_json::Value;

use super::{Every, FLUSH_INTERVAL_NS, scene, schema, tf_schedule, topics, wire};
use crate::cosim::{Frame, Level, Observer, Outcome};

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (I/O underneath, usually: what the OS said
    /// is part of the message).
    #[error("writing MCAP: {}", with_causes(.0))]
    Mcap(#[from] mcap::McapError),
    /// The file could not be created.
    #[error("{}: {source}", path.display())]
    Create {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
}

/// `error` followed by each of its sources, `: `-separated.
fn with_causes(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(e) = cause {
        text = format!("{text}: {e}");
        cause = e.source();
    }
    text
}

/// What the recording says about the run besides its messages.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// Metadata record `scenario`: key → value (resolved scenario, seed,
    /// versions, git revision, what is scored).
    pub metadata: BTreeMap<String, String>,
    /// The scenario file's path, the attachment's name.
    pub source_path: PathBuf,
    /// The scenario file's text, attached as is.
    pub source_text: String,
}

/// Name of the metadata record that says how the run ended.
pub(super) const OUTCOME: &str = "outcome";

/// How settle writes MCAP: zstd chunks of at most 1 MiB, compressed at
/// level 1 on the writing thread.
pub(super) fn write_options() -> WriteOptions {
    WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .profile("")
        .library(format!("settle {}", env!("CARGO_PKG_VERSION")))
        .chunk_size(Some(1 << 20))
        .compression_level(1)
        .compression_threads(0)
}

/// Records a run to MCAP as an [`Observer`] of the master.
pub struct Recorder<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    tick: u16,
    events: u16,
    metrics: u16,
    /// `/tf`, for plants with a 3D picture.
    tf: Option<TfChannel>,
    sequence: u32,
    flush: Every,
    buffer: Vec<u8>,
    /// One group of a tick, encoded.
    group: Vec<u8>,
}

/// The `/tf` channel, the bodies it shows and when it is next written.
struct TfChannel {
    channel: u16,
    bodies: Vec<Body>,
    schedule: Every,
}

impl Recorder<BufWriter<File>> {
    /// A recorder writing to the new file `path`, which must not exist
    /// (runs are never overwritten).
    pub fn create(
        path: &Path,
        layouts: &[Layout; 6],
        bodies: &[Body],
        info: &RunInfo,
    ) -> Result<Self, RecordError> {
        Recorder::new(create_file(path)?, layouts, bodies, info)
    }
}

/// The new file `path` to record into, buffered; an error if it exists
/// (runs are never overwritten) or cannot be made.
pub fn create_file(path: &Path) -> Result<BufWriter<File>, RecordError> {
    let file = create_new_file(path).map_err(|source| RecordError::Create {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(BufWriter::new(file))
}

impl<W: Write + Seek> Recorder<W> {
    /// A recorder writing to `sink`; `layouts` are those of the reference,
    /// plant outputs (twice: true and sensed), command (twice: commanded and
    /// applied) and controller internals, in [`Frame`]'s order; `bodies`
    /// those of the plant's 3D picture (none: no `/tf`, no `/scene`).
    pub fn new(
        sink: W,
        layouts: &[Layout; 6],
        bodies: &[Body],
        info: &RunInfo,
    ) -> Result<Self, RecordError> {
        let mut mcap = write_options().create(sink)?;
        let tick = add_tick_channel(&mut mcap, layouts)?;
        let events = add_protobuf_channel::<Log, _>(&mut mcap, topics::EVENTS)?;
        let metrics = add_json_channel(&mut mcap, topics::METRICS, &schema::metrics())?;
        let tf = match tf_schedule(bodies) {
            Some(schedule) => Some(TfChannel {
                channel: add_protobuf_channel::<FrameTransforms, _>(&mut mcap, topics::TF)?,
                bodies: bodies.to_vec(),
                schedule,
            }),
            None => None,
        };
        let scene = (!bodies.is_empty())
            .then(|| add_protobuf_channel::<SceneUpdate, _>(&mut mcap, topics::SCENE))
            .transpose()?;
        mcap.write_metadata(&Metadata {
            name: "scenario".into(),
            metadata: info.metadata.clone(),
        })?;
        mcap.attach(&Attachment {
            log_time: 0,
            create_time: 0,
            name: info.source_path.display().to_string(),
            media_type: "application/toml".into(),
            data: Cow::Borrowed(info.source_text.as_bytes()),
        })?;
        let mut recorder = Recorder {
            mcap,
            tick,
            events,
            metrics,
            tf,
            sequence: 0,
            flush: Every::new(FLUSH_INTERVAL_NS, FLUSH_INTERVAL_NS),
            buffer: Vec::with_capacity(1024),
            group: Vec::with_capacity(256),
        };
        if let Some(scene) = scene {
            recorder.write_protobuf(scene, 0, &scene::scene_update(0, bodies))?;
        }
        Ok(recorder)
    }

    /// Writes the scores on `/metrics` at `t_ns`, the `outcome` metadata
    /// record, and the summary; returns the sink.
    pub fn finish(
        mut self,
        t_ns: u64,
        metrics: &Value,
        outcome: &Outcome,
    ) -> Result<W, RecordError> {
        self.write_json(self.metrics, t_ns, metrics)?;
        let mut record = BTreeMap::from([("status".to_string(), outcome.status().to_string())]);
        if let Some((t_s, reason)) = outcome.early_end() {
            record.insert("t_s".into(), t_s.to_string());
            record.insert("reason".into(), reason.to_string());
        }
        self.mcap.write_metadata(&Metadata {
            name: OUTCOME.into(),
            metadata: record,
        })?;
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }

    /// Writes the message in the buffer on `channel` at `t_ns`.
    fn write(&mut self, channel: u16, t_ns: u64) -> Result<(), RecordError> {
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.mcap.write_to_known_channel(&header, &self.buffer)?;
        Ok(())
    }

    /// Writes `value` as JSON on `channel` at `t_ns`.
    fn write_json(&mut self, channel: u16, t_ns: u64, value: &Value) -> Result<(), RecordError> {
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, value).expect("writing JSON to memory");
        self.write(channel, t_ns)
    }

    /// Writes `message` in protobuf on `channel` at `t_ns`.
    fn write_protobuf<M: Encode>(
        &mut self,
        channel: u16,
        t_ns: u64,
        message: &M,
    ) -> Result<(), RecordError> {
        self.buffer.clear();
        message
            .encode(&mut self.buffer)
            .expect("a growing buffer takes any message");
        self.write(channel, t_ns)
    }

    /// Writes `message` on `/events` at `t_ns`, as a `foxglove.Log`.
    pub(super) fn write_event(
        &mut self,
        t_ns: u64,
        level: Level,
        message: &str,
    ) -> Result<(), RecordError> {
        self.write_protobuf(self.events, t_ns, &scene::log(t_ns, level, message))
    }

    /// Writes one tick: a `settle.Tick` on `/tick`, a field per group.
    pub(super) fn write_frame(&mut self, frame: &Frame) -> Result<(), RecordError> {
        let parts = frame.signals();
        self.buffer.clear();
        for (k, signals) in parts.iter().enumerate() {
            // Sensors and actuators often pass their signals through
            // untouched: then the previous group's encoding is this one's too.
            if k == 0 || !same_signals(&parts[k - 1], signals) {
                wire::encode(signals, &mut self.group);
            }
            wire::put_message(&mut self.buffer, schema::field_number(k), &self.group);
        }
        self.write(self.tick, frame.t_ns)?;
        if let Some(tf) = &mut self.tf
            && tf.schedule.serve(frame.t_ns)
        {
            let transforms = scene::frame_transforms(frame.t_ns, &tf.bodies, frame.poses);
            let channel = tf.channel;
            self.write_protobuf(channel, frame.t_ns, &transforms)?;
        }
        if self.flush.serve(frame.t_ns) {
            self.mcap.flush()?;
        }
        Ok(())
    }
}

impl<W: Write + Seek> Observer for Recorder<W> {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        self.write_frame(frame).map_err(|e| e.to_string())
    }

    fn wants_poses(&self, t_ns: u64) -> bool {
        self.tf.as_ref().is_some_and(|tf| tf.schedule.due(t_ns))
    }

    fn event(&mut self, t_ns: u64, level: Level, message: &str) -> Result<(), String> {
        self.write_event(t_ns, level, message)
            .map_err(|e| e.to_string())
    }
}

/// Adds a JSON channel on `topic` with its jsonschema.
fn add_json_channel<W: Write + Seek>(
    mcap: &mut mcap::Writer<W>,
    topic: &str,
    schema: &Value,
) -> Result<u16, RecordError> {
    let title = schema["title"].as_str().unwrap_or(topic);
    let schema_id = mcap.add_schema(title, "jsonschema", schema.to_string().as_bytes())?;
    Ok(mcap.add_channel(schema_id, topic, "json", &BTreeMap::new())?)
}

/// Adds the `/tick` channel, its groups in `layouts` ([`schema::tick`]),
/// each port's description and unit in the channel's metadata.
fn add_tick_channel<W: Write + Seek>(
    mcap: &mut mcap::Writer<W>,
    layouts: &[Layout; 6],
) -> Result<u16, RecordError> {
    let schema_id = mcap.add_schema(schema::TICK, "protobuf", &schema::tick(layouts))?;
    Ok(mcap.add_channel(schema_id, topics::TICK, "protobuf", &schema::ports(layouts))?)
}

/// Adds a protobuf channel on `topic` for the Foxglove message `M`, with
/// its schema (a `FileDescriptorSet`).
fn add_protobuf_channel<M: Encode, W: Write + Seek>(
    mcap: &mut mcap::Writer<W>,
    topic: &str,
) -> Result<u16, RecordError> {
    let schema = M::get_schema().expect("Foxglove's messages have schemas");
    let schema_id = mcap.add_schema(&schema.name, &schema.encoding, &schema.data)?;
    Ok(mcap.add_channel(
        schema_id,
        topic,
        &M::get_message_encoding(),
        &BTreeMap::new(),
    )?)
}

/// Whether `a` and `b` encode alike: the same layout and bit for bit the
/// same values (so 0.0 and −0.0 differ, and a NaN equals itself).
fn same_signals(a: &Signals, b: &Signals) -> bool {
    (std::ptr::eq(a.layout(), b.layout()) || a.layout() == b.layout())
        && a.values().len() == b.values().len()
        && a.values()
            .iter()
            .zip(b.values())
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Creates `path`, failing if it exists.
pub fn create_new_file(path: &Path) -> std::io::Result<File> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    File::options().write(true).create_new(true).open(path)
}

/// The next free run file `dir/<name>-NNNN.mcap` (numbered past the highest
/// there is). A race with another process is settled by
/// [`create_new_file`], which refuses to overwrite.
pub fn next_run_path(dir: &Path, name: &str) -> PathBuf {
    let prefix = format!("{name}-");
    let highest = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let file = e.file_name().into_string().ok()?;
            file.strip_prefix(&prefix)?
                .strip_suffix(".mcap")?
                .parse::<u32>()
                .ok()
        })
        .max()
        .unwrap_or(0);
    dir.join(format!("{name}-{:04}.mcap", highest + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_files_are_numbered_past_the_highest() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(
            next_run_path(dir.path(), "pd"),
            dir.path().join("pd-0001.mcap")
        );
        std::fs::write(dir.path().join("pd-0007.mcap"), b"").unwrap();
        std::fs::write(dir.path().join("pd_other-0009.mcap"), b"").unwrap();
        assert_eq!(
            next_run_path(dir.path(), "pd"),
            dir.path().join("pd-0008.mcap")
        );
        assert!(create_new_file(&dir.path().join("pd-0007.mcap")).is_err());
    }
}
