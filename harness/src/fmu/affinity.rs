//! Keeping the master's thread and its fmpy worker on one CPU.
//!
//! The two work in lock-step: one waits while the other runs. On separate
//! CPUs every step pays two cross-CPU wake-ups, which on this project's
//! 2-core virtual machines cost 40–130 µs a round trip against about 3 µs
//! on one CPU (a pipe ping-pong, measured while building the worker). Since
//! only one of them runs at a time, sharing a CPU costs nothing. Workers
//! are spread over the CPUs the process may use, one after the other, so
//! that the parallel runs of a sweep do not pile onto one.

use std::process::Child;
use std::sync::atomic::{AtomicUsize, Ordering};

use rustix::process::Pid;
use rustix::thread::{CpuSet, sched_getaffinity, sched_setaffinity};

/// The calling thread and a worker pinned to one CPU; dropping it gives
/// the thread back the CPUs it had (drop it on the thread that made it).
#[derive(Debug)]
pub struct Pinned {
    previous: Option<CpuSet>,
}

impl Pinned {
    /// Pins the calling thread and `worker` to the next CPU of those the
    /// thread may run on. Does nothing where there is one CPU or the
    /// affinity cannot be read or set (it only costs speed).
    pub fn together(worker: &Child) -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let unpinned = Pinned { previous: None };
        let Ok(previous) = sched_getaffinity(None) else {
            return unpinned;
        };
        let allowed: Vec<usize> = (0..CpuSet::MAX_CPU)
            .filter(|&c| previous.is_set(c))
            .collect();
        if allowed.len() < 2 {
            return unpinned;
        }
        let mut one = CpuSet::new();
        one.set(allowed[NEXT.fetch_add(1, Ordering::Relaxed) % allowed.len()]);
        if sched_setaffinity(None, &one).is_err() {
            return unpinned;
        }
        let _ = sched_setaffinity(Some(Pid::from_child(worker)), &one);
        Pinned {
            previous: Some(previous),
        }
    }
}

impl Drop for Pinned {
    fn drop(&mut self) {
        if let Some(previous) = &self.previous {
            let _ = sched_setaffinity(None, previous);
        }
    }
}
