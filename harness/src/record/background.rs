//! Recording on a thread of its own: the master copies each tick's values
//! into a queue and goes on simulating while a [`Recorder`] on another
//! thread encodes, compresses and writes them. The file is the same, byte
//! for byte, as the [`Recorder`] writes on the master's thread; only the
//! master no longer waits for it.

use std::io::{Seek, Write};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use models::plant::Pose;
use models::port::Signals;
use serde_json::Value;

use super::Every;
use super::writer::{RecordError, Recorder};
use crate::cosim::{Frame, Level, Observer, Outcome};

/// Messages the master gathers before it hands them over together: one
/// wake-up of the writer per batch, not per tick.
const BATCH: usize = 64;

/// Batches the master may run ahead of the writer before it waits for it.
const QUEUE_BATCHES: usize = 8;

/// A [`Recorder`] running on its own thread, as an [`Observer`] of the
/// master. A write that fails stops the writer; the master learns of it at
/// its next tick (its frame or event is refused with the writer's error),
/// and [`BackgroundRecorder::finish`] returns that error.
pub struct BackgroundRecorder<W: Write + Seek + Send + 'static> {
    writer: Option<Writer<W>>,
    /// What has not been handed over yet.
    batch: Vec<Message>,
    /// Why the writer stopped, once it has.
    failure: Option<RecordError>,
    /// When the writer next wants body poses (as its recorder schedules
    /// `/tf`), `None` without a `/tf`.
    tf: Option<Every>,
    /// Ticks the writer has written, for reuse.
    spare: Receiver<Tick>,
}

/// The writer thread and the queue to it.
struct Writer<W: Write + Seek + Send + 'static> {
    queue: SyncSender<Vec<Message>>,
    thread: JoinHandle<Result<Recorder<W>, RecordError>>,
}

/// What the master hands the writer, in order.
enum Message {
    Tick(Tick),
    Event {
        t_ns: u64,
        level: Level,
        message: String,
    },
}

/// One tick's values, owned: a [`Frame`] without its borrows.
struct Tick {
    t_ns: u64,
    /// The frame's six signal groups' values, in [`Frame`]'s order.
    values: [Vec<f64>; 6],
    /// Body poses, on the ticks the writer wants them.
    poses: Vec<Pose>,
}

impl<W: Write + Seek + Send + 'static> BackgroundRecorder<W> {
    /// Moves `recorder` to a thread of its own.
    pub fn start(recorder: Recorder<W>) -> Self {
        let tf = recorder.tf_schedule();
        let (queue, inbox) = sync_channel(QUEUE_BATCHES);
        let (recycle, spare) = sync_channel(QUEUE_BATCHES * BATCH);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || write_all(recorder, &inbox, &recycle))
            .expect("spawning the recorder thread");
        BackgroundRecorder {
            writer: Some(Writer { queue, thread }),
            batch: Vec::with_capacity(BATCH),
            failure: None,
            tf,
            spare,
        }
    }

    /// Waits for the writer to write everything queued, then writes the
    /// scores, the outcome and the summary as [`Recorder::finish`] does;
    /// returns the sink, or the error that stopped the writer.
    pub fn finish(mut self, t_ns: u64, metrics: &Value, outcome: &Outcome) -> Result<W, RecordError> {
        match self.stop() {
            Some(recorder) => recorder.finish(t_ns, metrics, outcome),
            None => Err(self
                .failure
                .take()
                .expect("a writer that leaves no recorder has failed")),
        }
    }

    /// Queues `message` for the writer, handing the batch over when it is
    /// full; the writer's error if it has stopped.
    fn send(&mut self, message: Message) -> Result<(), String> {
        self.batch.push(message);
        if self.batch.len() < BATCH {
            return Ok(());
        }
        self.hand_over()
    }

    /// Hands the batch to the writer; its error if it has stopped.
    fn hand_over(&mut self) -> Result<(), String> {
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH));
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
        let mut tick = self.spare.try_recv().unwrap_or_else(|_| Tick {
            t_ns: 0,
            values: Default::default(),
            poses: Vec::new(),
        });
        tick.t_ns = frame.t_ns;
        let parts = frame.signals();
        for (values, signals) in tick.values.iter_mut().zip(parts) {
            values.clear();
            values.extend_from_slice(signals.values());
        }
        tick.poses.clear();
        if let Some(tf) = &mut self.tf
            && tf.due(frame.t_ns)
        {
            tick.poses.extend_from_slice(frame.poses);
            tf.advance();
        }
        self.send(Message::Tick(tick))
    }

    fn event(&mut self, t_ns: u64, level: Level, message: &str) -> Result<(), String> {
        self.send(Message::Event {
            t_ns,
            level,
            message: message.to_string(),
        })
    }

    fn wants_poses(&self, t_ns: u64) -> bool {
        self.tf.is_some_and(|tf| tf.due(t_ns))
    }
}

/// The writer thread: writes what comes from `inbox` until the master hangs
/// up, handing each tick back on `recycle`; returns the recorder to be
/// finished, or the first error.
fn write_all<W: Write + Seek>(
    mut recorder: Recorder<W>,
    inbox: &Receiver<Vec<Message>>,
    recycle: &SyncSender<Tick>,
) -> Result<Recorder<W>, RecordError> {
    let layouts = recorder.layouts().clone();
    for message in inbox.iter().flatten() {
        match message {
            Message::Tick(tick) => {
                let signals = |k: usize| Signals::new(&layouts[k], &tick.values[k]);
                recorder.write_frame(&Frame {
                    t_ns: tick.t_ns,
                    reference: signals(0),
                    plant: signals(1),
                    sensed: signals(2),
                    command: signals(3),
                    applied: signals(4),
                    internal: signals(5),
                    poses: &tick.poses,
                })?;
                // A full pool only means the master allocates a tick anew.
                let _ = recycle.try_send(tick);
            }
            Message::Event {
                t_ns,
                level,
                message,
            } => recorder.write_event(t_ns, level, &message)?,
        }
    }
    Ok(recorder)
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    use super::*;
    use crate::cosim::simulate;
    use crate::record::RunInfo;
    use crate::{assemble, scenario};

    fn bundled(name: &str) -> scenario::Scenario {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../scenarios/{name}.toml"));
        scenario::load(&path).expect("the bundled scenario loads")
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
        let mut run = assemble::run(&bundled(name));
        let layouts = assemble::recorded_layouts(&run);
        let recorder = Recorder::new(sink, &layouts, run.plant.bodies(), &info()).unwrap();
        let end = serde_json::json!({});
        if background {
            let mut recorder = BackgroundRecorder::start(recorder);
            let outcome = simulate(&mut run, &mut recorder);
            let sink = recorder.finish(0, &end, &outcome);
            (outcome, sink)
        } else {
            let mut recorder = recorder;
            let outcome = simulate(&mut run, &mut recorder);
            let sink = recorder.finish(0, &end, &outcome);
            (outcome, sink)
        }
    }

    #[test]
    fn the_writer_thread_writes_the_same_file_as_the_master_would() {
        // The 6-axis arm: every topic, /tf every 10 ms.
        let file = |background| {
            let (outcome, sink) = record("pd_ur16e_joint_move", Cursor::new(Vec::new()), background);
            assert_eq!(outcome, Outcome::Completed);
            sink.unwrap().into_inner()
        };
        let (inline, threaded) = (file(false), file(true));
        assert!(inline.len() > 100_000);
        assert!(inline == threaded, "the files differ");
    }

    /// A sink that refuses every write once `full` is set, as a full disk does.
    struct FillingDisk {
        inner: Cursor<Vec<u8>>,
        full: Arc<AtomicBool>,
    }

    impl Write for FillingDisk {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.full.load(Ordering::SeqCst) {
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

    #[test]
    fn a_failed_write_fails_the_run_and_finish_says_why() {
        let full = Arc::new(AtomicBool::new(false));
        let sink = FillingDisk {
            inner: Cursor::new(Vec::new()),
            full: Arc::clone(&full),
        };
        // The header and schemas are written when the recorder is made; the
        // first chunk's compressed data — streamed out as zstd fills a block,
        // at the first flush (0.25 s) at the latest — meets the full disk.
        let mut run = assemble::run(&bundled("pd_ur16e_joint_move"));
        let layouts = assemble::recorded_layouts(&run);
        let recorder = Recorder::new(sink, &layouts, run.plant.bodies(), &info()).unwrap();
        full.store(true, Ordering::SeqCst);
        let mut recorder = BackgroundRecorder::start(recorder);
        let outcome = simulate(&mut run, &mut recorder);
        let Outcome::Failed { t_s, reason } = &outcome else {
            panic!("the run completed on a full disk");
        };
        assert!(reason.starts_with("recording: ") && reason.contains("no space left"), "{reason}");
        // Told within the batches the master may have queued ahead.
        assert!(*t_s < 0.25 + 1e-3 * (BATCH * (QUEUE_BATCHES + 2)) as f64, "{t_s}");
        let error = recorder.finish(0, &serde_json::json!({}), &outcome).err().expect("an error");
        assert!(error.to_string().contains("no space left"), "{error}");
    }
}
