//! The fmpy backend: the FMU runs in a Python worker process
//! (`harness/python/fmpy_worker.py`) driven over its standard input and
//! output in lock-step with the master.
//!
//! The protocol is the worker's module docstring: length-prefixed frames,
//! a one-byte tag, JSON for the one-off `I`nit and packed little-endian
//! f64 for every `S`tep, whose reply is the outputs (`V`) or an error
//! (`E`). Being a separate process, the worker can fail in every way
//! without taking the harness along: an error status comes back as `E`, a
//! crash as end-of-file (with the exit status and the tail of the worker's
//! standard error), a hang as a step that does not answer within the
//! timeout, after which the worker is killed.

use std::fmt::Display;
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

use rustix::event::{PollFd, PollFlags, Timespec, poll};

use super::affinity::Pinned;
use super::{Backend, FmuError, Setup, Stepped, Termination, Value};

/// The worker script, built in: it is written into each worker's scratch
/// folder, so the binary runs it without a checkout.
const WORKER: &str = include_str!("../../python/fmpy_worker.py");
/// The worker script's name in the scratch folder.
const WORKER_FILE: &str = "fmpy_worker.py";
/// How long the worker may take to start and to initialize the FMU.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(60);
/// How long the worker may take to quit before it is killed.
const QUIT_TIMEOUT: Duration = Duration::from_secs(5);
/// The worker's standard error, in its scratch folder.
const STDERR_LOG: &str = "worker-stderr.log";
/// How much of the worker's standard error an error keeps.
const STDERR_TAIL_BYTES: usize = 2000;

/// A running fmpy worker with its FMU initialized.
///
/// The worker gets a scratch folder of its own as `TMPDIR` (fmpy unpacks
/// the FMU there) with its standard error log in it; the folder is removed
/// when the worker is dropped, also after a crash or a kill, when the
/// worker itself could not clean up.
pub struct Worker {
    child: Child,
    stdin: ChildStdin,
    stdout: ChildStdout,
    step_timeout: Duration,
    frame: Vec<u8>,
    reply: Vec<u8>,
    /// The String outputs of the last `V` or `T` frame.
    strings: Vec<String>,
    // Dropped after the worker has exited (see `Drop`).
    _pinned: Pinned,
    scratch: tempfile::TempDir,
}

impl Worker {
    /// Starts `python` on the worker script, checks it has fmpy and
    /// initializes the FMU of `setup`, returning the worker and the
    /// outputs at the start time.
    ///
    /// # Errors
    ///
    /// When the interpreter cannot be started, has no fmpy, or the FMU
    /// fails to load or initialize (the worker's message, or its crash).
    pub fn start(
        python: &Path,
        setup: &Setup,
        step_timeout: Duration,
    ) -> Result<(Self, Vec<f64>), FmuError> {
        let fail = |reason: String| FmuError::Worker {
            file: setup.fmu.clone(),
            reason,
        };
        let scratch = tempfile::Builder::new()
            .prefix("settle-fmpy-worker-")
            .tempdir()
            .map_err(|e| fail(format!("cannot make the worker's scratch folder: {e}")))?;
        let stderr = std::fs::File::create(scratch.path().join(STDERR_LOG))
            .map_err(|e| fail(format!("cannot make the worker's log file: {e}")))?;
        let script = scratch.path().join(WORKER_FILE);
        std::fs::write(&script, WORKER)
            .map_err(|e| fail(format!("cannot write the worker script: {e}")))?;
        let mut child = Command::new(python)
            .arg("-u")
            .arg(&script)
            .env("TMPDIR", scratch.path())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .map_err(|e| fail(format!("cannot start {}: {e}", python.display())))?;
        let (stdin, stdout) = (
            child.stdin.take().expect("piped"),
            child.stdout.take().expect("piped"),
        );
        let mut worker = Worker {
            _pinned: Pinned::together(&child),
            child,
            stdin,
            stdout,
            step_timeout,
            frame: Vec::new(),
            reply: Vec::new(),
            strings: vec![String::new(); setup.outputs.string.len()],
            scratch,
        };
        worker.expect_ready().map_err(&fail)?;
        let initial = worker.initialize(setup).map_err(&fail)?;
        Ok((worker, initial))
    }

    /// Reads the worker's `R`eady frame.
    fn expect_ready(&mut self) -> Result<(), String> {
        match self.receive(STARTUP_TIMEOUT, &"starting")? {
            b'R' => Ok(()),
            b'E' => Err(self.error_text()),
            tag => Err(format!(
                "the worker sent frame {:?} instead of ready",
                tag as char
            )),
        }
    }

    /// Sends `I`nit and reads the initial outputs.
    fn initialize(&mut self, setup: &Setup) -> Result<Vec<f64>, String> {
        let message = init_message(setup).to_string();
        self.begin(b'I');
        self.frame.extend_from_slice(message.as_bytes());
        self.send()?;
        let mut outputs = vec![0.0; setup.outputs.len()];
        self.values(STARTUP_TIMEOUT, &"initializing the FMU", &mut outputs)?;
        Ok(outputs)
    }

    /// Starts a frame of tag `tag` in `self.frame`, its length left to
    /// [`Worker::send`].
    fn begin(&mut self, tag: u8) {
        self.frame.clear();
        self.frame.extend_from_slice(&[0; 4]);
        self.frame.push(tag);
    }

    /// Writes `self.frame`, its length prefix filled in.
    fn send(&mut self) -> Result<(), String> {
        let length =
            u32::try_from(self.frame.len() - 4).map_err(|_| "frame too long".to_string())?;
        self.frame[..4].copy_from_slice(&length.to_le_bytes());
        self.stdin
            .write_all(&self.frame)
            .and_then(|()| self.stdin.flush())
            .map_err(|e| self.died(&format!("writing to it failed ({e})")))
    }

    /// Waits up to `timeout` for a frame, reads it into `self.reply` and
    /// returns its tag (the body is [`Worker::body`]). `doing` names what the worker was asked.
    fn receive(&mut self, timeout: Duration, doing: &dyn Display) -> Result<u8, String> {
        if !self.readable_within(timeout)? {
            self.kill();
            return Err(format!(
                "the worker did not answer within {} s while {doing}; it was stopped",
                timeout.as_secs_f64()
            ));
        }
        let mut header = [0u8; 4];
        self.stdout
            .read_exact(&mut header)
            .map_err(|_| self.died(doing))?;
        let length = u32::from_le_bytes(header) as usize;
        if length == 0 {
            return Err("the worker sent an empty frame".to_string());
        }
        self.reply.resize(length, 0);
        self.stdout
            .read_exact(&mut self.reply)
            .map_err(|_| self.died(doing))?;
        Ok(self.reply[0])
    }

    /// Reads a `V` frame of `out.len()` values into `out`.
    fn values(
        &mut self,
        timeout: Duration,
        doing: &dyn Display,
        out: &mut [f64],
    ) -> Result<(), String> {
        let tag = self.receive(timeout, doing)?;
        self.values_of(tag, doing, out)
    }

    /// The values of the frame received with `tag`, which should be a `V`
    /// of `out.len()` values and the strings, into `out` and
    /// `self.strings`.
    fn values_of(&mut self, tag: u8, doing: &dyn Display, out: &mut [f64]) -> Result<(), String> {
        match tag {
            b'V' => read_values(&self.reply[1..], out, &mut self.strings),
            b'E' => Err(self.error_text()),
            tag => Err(format!(
                "the worker sent frame {:?} while {doing}",
                tag as char
            )),
        }
    }

    /// Whether the worker's output is readable within `timeout`.
    fn readable_within(&self, timeout: Duration) -> Result<bool, String> {
        let timeout = Timespec {
            tv_sec: timeout.as_secs() as _,
            tv_nsec: timeout.subsec_nanos().into(),
        };
        loop {
            let mut fds = [PollFd::new(&self.stdout, PollFlags::IN)];
            match poll(&mut fds, Some(&timeout)) {
                Ok(n) => return Ok(n > 0),
                Err(rustix::io::Errno::INTR) => {}
                Err(e) => return Err(format!("waiting for the worker failed: {e}")),
            }
        }
    }

    /// The body of the last frame received.
    fn body(&self) -> &[u8] {
        &self.reply[1..]
    }

    /// The text of an `E` frame.
    fn error_text(&self) -> String {
        format!("fmpy: {}", String::from_utf8_lossy(self.body()))
    }

    /// Why the worker stopped talking: its exit status and last words.
    fn died(&mut self, doing: &dyn Display) -> String {
        let status = self.child.wait().map_or_else(
            |e| format!("could not be waited for ({e})"),
            |s| s.to_string(),
        );
        format!(
            "the fmpy worker died while {doing} ({status}); the end of its standard error: {}",
            self.stderr_tail()
        )
    }

    /// The last [`STDERR_TAIL_BYTES`] of the worker's standard error.
    fn stderr_tail(&self) -> String {
        let text = std::fs::read(self.scratch.path().join(STDERR_LOG)).unwrap_or_default();
        let start = text.len().saturating_sub(STDERR_TAIL_BYTES);
        let tail = String::from_utf8_lossy(&text[start..]).trim().to_string();
        if tail.is_empty() {
            "(nothing)".into()
        } else {
            tail
        }
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Backend for Worker {
    fn step(
        &mut self,
        t_s: f64,
        h_s: f64,
        inputs: &[f64],
        outputs: &mut [f64],
    ) -> Result<Stepped, String> {
        self.begin(b'S');
        for x in [t_s, h_s].iter().chain(inputs) {
            self.frame.extend_from_slice(&x.to_le_bytes());
        }
        self.send()?;
        // Formatted only if the step fails: this is the hot path.
        let doing = format_args!("stepping from t = {t_s} s");
        match self.receive(self.step_timeout, &doing)? {
            b'T' if self.body().len() >= 9 => {
                let how = match self.reply[1] {
                    0 => Termination::Discarded,
                    1 => Termination::Asked,
                    other => return Err(format!("the worker sent a termination of kind {other}")),
                };
                let (last, values) = self.reply[2..].split_at(8);
                read_values(values, outputs, &mut self.strings)?;
                let t_s = f64::from_le_bytes(last.try_into().expect("8 bytes"));
                Ok(Stepped::Terminated { t_s, how })
            }
            tag => self.values_of(tag, &doing, outputs).map(|()| Stepped::Done),
        }
    }

    fn strings(&self) -> &[String] {
        &self.strings
    }
}

impl Drop for Worker {
    /// Asks the worker to terminate the FMU and quit; kills it if it does
    /// not within `QUIT_TIMEOUT` (5 s).
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(Some(_))) {
            return;
        }
        self.begin(b'Q');
        if self.send().is_ok() && self.receive(QUIT_TIMEOUT, &"quitting").is_ok() {
            let _ = self.child.wait();
        } else {
            self.kill();
        }
    }
}

/// A `V` body (or a `T` body after its time) into `out` and `strings`:
/// `out.len()` little-endian doubles, then per string a u32 byte length
/// and the UTF-8 bytes, each copied only when it changed.
fn read_values(body: &[u8], out: &mut [f64], strings: &mut [String]) -> Result<(), String> {
    let (doubles_wanted, strings_wanted) = (out.len(), strings.len());
    let wrong = || {
        format!(
            "the worker sent {} bytes of values, not {doubles_wanted} doubles and \
             {strings_wanted} strings",
            body.len()
        )
    };
    let (doubles, mut rest) = body.split_at_checked(8 * out.len()).ok_or_else(wrong)?;
    for (x, bytes) in out.iter_mut().zip(doubles.chunks_exact(8)) {
        *x = f64::from_le_bytes(bytes.try_into().expect("8 bytes"));
    }
    for kept in strings.iter_mut() {
        let (length, tail) = rest.split_at_checked(4).ok_or_else(wrong)?;
        let length = u32::from_le_bytes(length.try_into().expect("4 bytes")) as usize;
        let (text, tail) = tail.split_at_checked(length).ok_or_else(wrong)?;
        let text = String::from_utf8_lossy(text);
        if *kept != text {
            *kept = text.into_owned();
        }
        rest = tail;
    }
    match rest.is_empty() {
        true => Ok(()),
        false => Err(wrong()),
    }
}

/// The `I`nit frame's JSON body.
fn init_message(setup: &Setup) -> serde_json::Value {
    let start: Vec<_> = setup
        .values
        .iter()
        .map(|s| {
            let value = match &s.value {
                Value::Real(x) => serde_json::json!(x),
                Value::Integer(i) => serde_json::json!(i),
                Value::Boolean(b) => serde_json::json!(b),
                Value::String(text) => serde_json::json!(text),
            };
            serde_json::json!([s.kind.name(), s.value_reference, value])
        })
        .collect();
    let outputs: Vec<_> = setup
        .outputs
        .numbers
        .iter()
        .map(|g| serde_json::json!([g.kind.name(), g.value_references, g.values]))
        .collect();
    serde_json::json!({
        "fmu": setup.fmu,
        "instance": setup.instance,
        "start_time_s": setup.start_time_s,
        "start": start,
        "inputs": setup.inputs,
        "input_values": setup.input_values,
        "outputs": outputs,
        "string_outputs": setup.outputs.string,
    })
}
