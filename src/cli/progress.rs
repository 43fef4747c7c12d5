//! A progress bar for runs that take a while: simulated time, and how much
//! faster than real time it passes; shown on a terminal only, and only once
//! a run has taken [`SHOW_AFTER`] of wall time.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use harness::cosim::{Frame, Level, Observer};
use indicatif::{ProgressBar, ProgressStyle};

/// Wall time after which a run's bar appears.
const SHOW_AFTER: Duration = Duration::from_secs(2);

/// Ticks between two looks at the clock.
const TICKS_PER_LOOK: u32 = 512;

/// The progress of one run, as an [`Observer`] of the master.
pub struct Progress {
    name: String,
    duration_s: f64,
    started: Instant,
    bar: Option<ProgressBar>,
    /// Whether standard error is a terminal (no bar otherwise).
    shown: bool,
    ticks: u32,
}

impl Progress {
    /// The progress of the run of scenario `name`, `duration_s` long.
    pub fn new(name: &str, duration_s: f64) -> Self {
        Progress {
            name: name.to_string(),
            duration_s,
            started: Instant::now(),
            bar: None,
            shown: std::io::stderr().is_terminal(),
            ticks: 0,
        }
    }

    /// The bar at simulated time `t_s`, made once the run has taken long
    /// enough.
    fn show(&mut self, t_s: f64) {
        let wall = self.started.elapsed();
        if self.bar.is_none() && wall >= SHOW_AFTER {
            let bar = ProgressBar::new((self.duration_s * 1e3).round() as u64).with_style(
                ProgressStyle::with_template("{prefix} [{bar:20}] {msg}")
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(self.name.clone());
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_message(format!(
                "{t_s:.1}/{} s, {:.0}× real time",
                self.duration_s,
                t_s / wall.as_secs_f64()
            ));
            bar.set_position((t_s * 1e3).round() as u64);
        }
    }
}

impl Observer for Progress {
    fn frame(&mut self, frame: &Frame) -> Result<(), String> {
        self.ticks += 1;
        if self.shown && self.ticks.is_multiple_of(TICKS_PER_LOOK) {
            self.show(harness::cosim::seconds(frame.t_ns));
        }
        Ok(())
    }

    fn event(&mut self, _: u64, _: Level, _: &str) -> Result<(), String> {
        Ok(())
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
