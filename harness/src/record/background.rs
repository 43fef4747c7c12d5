//! Recording on a thread of its own: the master copies each tick's values
//! into a batch and goes on simulating while a [`Recorder`] on another
//! thread encodes, compresses and writes them. The file is the same, byte
//! for byte, as the [`Recorder`] writes on the master's thread; only the
//! master no longer waits for it.
//!
//! The writer is never woken by the master: it looks for batches every
//! [`POLL`]. Waking a sleeping thread was the largest cost of recording
//! on the 2-vCPU VM this was built on, larger than the copy or the
//! writing: a master that woke a do-nothing thread every 8 ticks ran the
//! UR16e ODE arm 39 % slower (31.9 against 22.7 ms for 3 s), every 64
//! ticks 8 % slower; the same thread polling every 0.5 ms cost it 1–5 %.
//! A batch is one flat buffer of values, so that handing 32 ticks over
//! moves a few buffers, not 32 × 7.

use std::io::{Seek, Write};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use models::plant::{Body, Pose};
use models::port::{Layout, Signals};
use serde_json::Value;

use super::writer::{RecordError, Recorder, RunInfo};
use super::{Every, tf_schedule};
use crate::cosim::{Frame, Level, Observer, Outcome};

/// Ticks the master gathers before it hands them over together.
const BATCH: usize = 32;

/// Batches the master may run ahead of the writer before it waits for it:
/// about 4 ms of the fastest plant (the ODE arm, 8 µs a tick), sixteen
/// polls.
const QUEUE_BATCHES: usize = 16;

/// How long the writer sleeps when it finds nothing to write.
const POLL: Duration = Duration::from_micros(250);

/// A [`Recorder`] running on its own thread, as an [`Observer`] of the
/// master. A write that fails stops the writer; the master learns of it
/// when it next hands a batch over (that tick's frame is refused with the
/// writer's error), and [`BackgroundRecorder::finish`] returns that error.
pub struct BackgroundRecorder<W: Write + Seek + Send + 'static> {
    writer: Option<Writer<W>>,
    /// What has not been handed over yet.
    batch: Batch,
    /// Why the writer stopped, once it has.
    failure: Option<RecordError>,
    /// When the writer next wants body poses (as its recorder schedules
    /// `/tf`), `None` without a `/tf`.
    tf: Option<Every>,
    /// Batches the writer has written, for reuse.
    spare: Receiver<Batch>,
}

/// The writer thread and the queue to it.
struct Writer<W: Write + Seek + Send + 'static> {
    queue: SyncSender<Batch>,
    thread: JoinHandle<Result<Recorder<W>, RecordError>>,
}

/// Consecutive ticks and the events among them, owned and flat: each
/// tick's six signal groups one after the other in `values`, so that a
/// batch is a handful of buffers however many ticks it holds.
#[derive(Default)]
struct Batch {
    ticks: Vec<Tick>,
    /// Every tick's values, tick after tick, the groups in [`Frame`]'s order.
    values: Vec<f64>,
    /// Body poses, on the ticks the writer wants them.
    poses: Vec<Pose>,
    /// Events, each after the ticks gathered before it.
    events: Vec<Event>,
}

/// Where one tick's values and poses are in its [`Batch`].
struct Tick {
    t_ns: u64,
    /// End of this tick's values, past the previous tick's.
    values_end: usize,
    /// End of this tick's poses, past the previous tick's.
    poses_end: usize,
}

/// An [`Observer::event`], held until its batch is written.
struct Event {
    /// Ticks of the batch that come before it.
    after_ticks: usize,
    t_ns: u64,
    level: Level,
    message: String,
}

impl Batch {
    fn is_full(&self) -> bool {
        self.ticks.len() >= BATCH
    }

    fn clear(&mut self) {
        self.ticks.clear();
        self.values.clear();
        self.poses.clear();
        self.events.clear();
    }

    /// Appends `frame`'s values, and its poses if `posed`.
    fn push(&mut self, frame: &Frame, posed: bool) {
        for signals in frame.signals() {
            self.values.extend_from_slice(signals.values());
        }
        if posed {
            self.poses.extend_from_slice(frame.poses);
        }
        self.ticks.push(Tick {
            t_ns: frame.t_ns,
            values_end: self.values.len(),
            poses_end: self.poses.len(),
        });
    }

    /// Writes the batch in order, each tick as `layouts` lay it out.
    fn write<W: Write + Seek>(
        &self,
        recorder: &mut Recorder<W>,
        layouts: &[Layout; 6],
    ) -> Result<(), RecordError> {
        let mut events = self.events.iter().peekable();
        let (mut values_start, mut poses_start) = (0, 0);
        for (k, tick) in self.ticks.iter().enumerate() {
            while let Some(event) = events.next_if(|e| e.after_ticks == k) {
                recorder.write_event(event.t_ns, event.level, &event.message)?;
            }
            let mut values = &self.values[values_start..tick.values_end];
            let mut group = |g: usize| {
                let (head, rest) = values.split_at(layouts[g].len());
                values = rest;
                Signals::new(&layouts[g], head)
            };
            recorder.write_frame(&Frame {
                t_ns: tick.t_ns,
                reference: group(0),
                plant: group(1),
                sensed: group(2),
                command: group(3),
                applied: group(4),
                internal: group(5),
                poses: &self.poses[poses_start..tick.poses_end],
            })?;
            (values_start, poses_start) = (tick.values_end, tick.poses_end);
        }
        for event in events {
            recorder.write_event(event.t_ns, event.level, &event.message)?;
        }
        Ok(())
    }
}

impl<W: Write + Seek + Send + 'static> BackgroundRecorder<W> {
    /// Starts a thread that makes the [`Recorder`] of `sink`, `layouts`,
    /// `bodies` and `info` (as [`Recorder::new`]) and writes what the master
    /// hands it: making the file's header, schemas and compressor is not
    /// the master's time either. A recorder that cannot be made fails the
    /// run as a failed write does.
    pub fn start(sink: W, layouts: [Layout; 6], bodies: Vec<Body>, info: RunInfo) -> Self {
        let tf = tf_schedule(&bodies);
        let (queue, inbox) = sync_channel(QUEUE_BATCHES);
        let (recycle, spare) = sync_channel(QUEUE_BATCHES + 2);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let recorder = Recorder::new(sink, &layouts, &bodies, &info)?;
                write_all(recorder, &layouts, &inbox, &recycle)
            })
            .expect("spawning the recorder thread");
        BackgroundRecorder {
            writer: Some(Writer { queue, thread }),
            batch: Batch::default(),
            failure: None,
            tf,
            spare,
        }
    }

    /// Waits for the writer to write everything queued, then writes the
    /// scores, the outcome and the summary as [`Recorder::finish`] does;
    /// returns the sink, or the error that stopped the writer.
    pub fn finish(
        mut self,
        t_ns: u64,
        metrics: &Value,
        outcome: &Outcome,
    ) -> Result<W, RecordError> {
        match self.stop() {
            Some(recorder) => recorder.finish(t_ns, metrics, outcome),
            None => Err(self
                .failure
                .take()
                .expect("a writer that leaves no recorder has failed")),
        }
    }

    /// Hands the batch to the writer, going on with a written one; the
    /// writer's error if it has stopped.
    fn hand_over(&mut self) -> Result<(), String> {
        let mut next = self.spare.try_recv().unwrap_or_default();
        next.clear();
        let batch = std::mem::replace(&mut self.batch, next);
        if let Some(writer) = &self.writer
            && writer.queue.send(batch).is_ok()
        {
            return Ok(());
        }
        // The writer hung up: it failed, and its result says why.
        self.stop();
        Err(self
            .failure
            .as_ref()
            .map_or_else(|| "the recorder has stopped".into(), ToString::to_string))
    }

    /// Hangs up on the writer and waits for it, keeping its failure.
    fn stop(&mut self) -> Option<Recorder<W>> {
        let Writer { queue, thread } = self.writer.take()?;
        // What is still gathered goes too (a writer that has failed is not
        // listening, which its result tells).
        let _ = queue.send(std::mem::take(&mut self.batch));
        drop(queue);
        // Rather than let it sleep out its poll.
        thread.thread().unpark();
        match thread.join() {
            Ok(Ok(recorder)) => Some(recorder),
            Ok(Err(failure)) => {
                self.failure = Some(failure);
                None
            }
            Err(panic) => std::panic::resume_unwind(panic),
        }
    }
}

impl<W: Write + Seek + Send + 'static> Drop for BackgroundRecorder<W> {
    /// A recorder dropped unfinished still leaves everything queued written.
    fn drop(&mut self) {
        self.stop();
    }
}

impl<W: Write + Seek + Send + 'static> Observer for BackgroundRecorder<W> {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        let posed = self.tf.as_mut().is_some_and(|tf| tf.serve(frame.t_ns));
        self.batch.push(frame, posed);
        if self.batch.is_full() {
            return self.hand_over();
        }
        Ok(())
    }

    fn event(&mut self, t_ns: u64, level: Level, message: &str) -> Result<(), String> {
        self.batch.events.push(Event {
            after_ticks: self.batch.ticks.len(),
            t_ns,
            level,
            message: message.to_string(),
        });
        Ok(())
    }

    fn wants_poses(&self, t_ns: u64) -> bool {
        self.tf.is_some_and(|tf| tf.due(t_ns))
    }
}

/// The writer thread: writes what comes from `inbox`, each tick as
/// `layouts` lay it out, until the master hangs up, handing each batch back
/// on `recycle`; returns the recorder to be finished, or the first error.
/// It looks for batches every [`POLL`] rather than waiting to be woken, so
/// that the master never wakes it.
fn write_all<W: Write + Seek>(
    mut recorder: Recorder<W>,
    layouts: &[Layout; 6],
    inbox: &Receiver<Batch>,
    recycle: &SyncSender<Batch>,
) -> Result<Recorder<W>, RecordError> {
    loop {
        match inbox.try_recv() {
            Ok(batch) => {
                batch.write(&mut recorder, layouts)?;
                // A full pool only means the master allocates a batch anew.
                let _ = recycle.try_send(batch);
            }
            Err(TryRecvError::Empty) => std::thread::park_timeout(POLL),
            Err(TryRecvError::Disconnected) => return Ok(recorder),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use super::*;
    use crate::cosim::{Run, simulate};
    use crate::{build, scenario};

    fn bundled(name: &str) -> scenario::Scenario {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../scenarios/{name}.toml"));
        scenario::load(&path).expect("the bundled scenario loads")
    }

    fn built(name: &str) -> Run {
        build::build(&bundled(name))
            .expect("the bundled scenario builds")
            .run
    }

    fn info() -> RunInfo {
        RunInfo {
            metadata: Default::default(),
            source_path: "test.toml".into(),
            source_text: String::new(),
        }
    }

    /// Records the bundled `name` into `sink`, on the writer thread or on
    /// the master's; the outcome and what finishing returned.
    fn record<W: Write + Seek + Send + 'static>(
        name: &str,
        sink: W,
        background: bool,
    ) -> (Outcome, Result<W, RecordError>) {
        let mut run = built(name);
        let layouts = build::recorded_layouts(&run);
        let end = serde_json::json!({});
        if background {
            let bodies = run.plant.bodies().to_vec();
            let mut recorder = BackgroundRecorder::start(sink, layouts, bodies, info());
            let outcome = simulate(&mut run, &mut recorder);
            let sink = recorder.finish(0, &end, &outcome);
            (outcome, sink)
        } else {
            let mut recorder = Recorder::new(sink, &layouts, run.plant.bodies(), &info()).unwrap();
            let outcome = simulate(&mut run, &mut recorder);
            let sink = recorder.finish(0, &end, &outcome);
            (outcome, sink)
        }
    }

    #[test]
    fn the_writer_thread_writes_the_same_file_as_the_master_would() {
        // The 6-axis arm: every topic, /tf every 10 ms.
        let file = |background| {
            let (outcome, sink) =
                record("pd_ur16e_joint_move", Cursor::new(Vec::new()), background);
            assert_eq!(outcome, Outcome::Completed);
            sink.unwrap().into_inner()
        };
        let (inline, threaded) = (file(false), file(true));
        assert!(inline.len() > 100_000);
        assert!(inline == threaded, "the files differ");
    }

    /// A disk with room for `room` bytes, which refuses the write that
    /// would pass it.
    struct FillingDisk {
        inner: Cursor<Vec<u8>>,
        room: usize,
    }

    impl Write for FillingDisk {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.inner.position() as usize + buf.len() > self.room {
                return Err(std::io::Error::other("no space left on the test disk"));
            }
            self.inner.write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.inner.flush()
        }
    }

    impl Seek for FillingDisk {
        fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
            self.inner.seek(to)
        }
    }

    /// Records `run` onto a disk with room for `room` bytes, on the writer
    /// thread; the outcome, and the error finishing returned.
    fn record_onto_filling_disk(mut run: Run, room: usize) -> (Outcome, RecordError) {
        let sink = FillingDisk {
            inner: Cursor::new(Vec::new()),
            room,
        };
        let layouts = build::recorded_layouts(&run);
        let bodies = run.plant.bodies().to_vec();
        let mut recorder = BackgroundRecorder::start(sink, layouts, bodies, info());
        let outcome = simulate(&mut run, &mut recorder);
        let finished = recorder.finish(0, &serde_json::json!({}), &outcome);
        (
            outcome,
            finished.err().expect("finishing on a full disk fails"),
        )
    }

    /// The time of the failed `outcome`, after checking that it and
    /// `error` say the disk is full.
    fn failed_on_full_disk(outcome: &Outcome, error: &RecordError) -> f64 {
        let Outcome::Failed { t_s, reason } = outcome else {
            panic!("the run completed on a full disk");
        };
        assert!(
            reason.starts_with("recording: ") && reason.contains("no space left"),
            "{reason}"
        );
        assert!(error.to_string().contains("no space left"), "{error}");
        *t_s
    }

    /// Simulation time within which the master hears of a failed writer:
    /// the batches it may have queued ahead, and the one it is gathering.
    fn told_within_s() -> f64 {
        1e-3 * (BATCH * (QUEUE_BATCHES + 2)) as f64
    }

    #[test]
    fn a_failed_write_fails_the_run_and_finish_says_why() {
        let run = built("pd_ur16e_joint_move");
        // Room for the recording of no tick at all (header, schemas,
        // scene, summary), of which what the recorder writes when it is
        // made is the start: the first chunk of ticks — streamed out as
        // zstd fills a block, at the first flush (0.25 s) at the latest —
        // meets the full disk.
        let layouts = build::recorded_layouts(&run);
        let empty = Recorder::new(
            Cursor::new(Vec::new()),
            &layouts,
            run.plant.bodies(),
            &info(),
        )
        .unwrap()
        .finish(0, &serde_json::json!({}), &Outcome::Completed)
        .unwrap()
        .into_inner();
        let (outcome, error) = record_onto_filling_disk(run, empty.len());
        let t_s = failed_on_full_disk(&outcome, &error);
        assert!(t_s < 0.25 + told_within_s(), "{t_s}");
    }

    #[test]
    fn a_recorder_that_cannot_be_made_fails_the_run_at_its_start() {
        let run = built("pd_ur16e_joint_move");
        let (outcome, error) = record_onto_filling_disk(run, 0);
        let t_s = failed_on_full_disk(&outcome, &error);
        assert!(t_s < told_within_s(), "{t_s}");
    }
}
