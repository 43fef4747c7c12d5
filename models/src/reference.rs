//! References: the desired motion, as a function of simulation time.
//!
//! Rest-to-rest references move every joint from `from` to `to` along one
//! normalized [`Profile`] s(τ), s(0) = 0 → s(T) = 1, so that all joints
//! start and stop together: q_d(t) = from + (to − from)·s(t − t₀). Each
//! reference knows when it starts and ends; the scores measure settling
//! from those times.

mod cartesian;
mod profile;

pub use cartesian::{
    CartesianLine, IK_TOLERANCE_M, ORIENTATION_ARM_M, inverse_kinematics, task_points,
};
pub use profile::{Profile, Quintic, SCurve, Step, Trapezoid};

/// The desired motion at one instant, per joint: position, velocity,
/// acceleration and jerk (the jerk feeds controllers that differentiate the
/// virtual control, e.g. backstepping).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReferenceSample {
    /// Desired position (rad).
    pub q: Vec<f64>,
    /// Desired velocity (rad/s).
    pub qd: Vec<f64>,
    /// Desired acceleration (rad/s²).
    pub qdd: Vec<f64>,
    /// Desired jerk (rad/s³).
    pub qddd: Vec<f64>,
}

impl ReferenceSample {
    /// A zero sample for `n` joints.
    pub fn zeros(n: usize) -> Self {
        ReferenceSample {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            qddd: vec![0.0; n],
        }
    }
}

/// A desired motion: a pure function of simulation time.
pub trait Reference: Send {
    /// Number of joints.
    fn dim(&self) -> usize;
    /// Writes the desired motion at time `t_s`, or says why there is none.
    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError>;
    /// When the motion starts (s).
    fn start_s(&self) -> f64;
    /// When the motion has reached its final value (s).
    fn end_s(&self) -> f64;
}

/// Why a reference has no desired motion at some time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A Cartesian path's point where the inverse kinematics finds no
    /// joint angles: out of the arm's reach, or at a singularity.
    #[error("the path leaves the arm's reach at normalized arc length {s:.4} (t = {t_s} s)")]
    Unreachable {
        /// The time asked for (s).
        t_s: f64,
        /// The normalized arc length there.
        s: f64,
    },
}

/// Rest-to-rest motion of all joints along one normalized profile.
#[derive(Debug, Clone)]
pub struct RestToRest<P: Profile> {
    from: Vec<f64>,
    to: Vec<f64>,
    start_s: f64,
    profile: P,
}

impl<P: Profile> RestToRest<P> {
    /// From `from` at `start_s` to `to` along `profile`.
    ///
    /// # Panics
    /// If `from` and `to` differ in length.
    pub fn new(from: Vec<f64>, to: Vec<f64>, start_s: f64, profile: P) -> Self {
        assert_eq!(
            from.len(),
            to.len(),
            "from and to must have one entry per joint"
        );
        RestToRest {
            from,
            to,
            start_s,
            profile,
        }
    }
}

impl<P: Profile + Send> Reference for RestToRest<P> {
    fn dim(&self) -> usize {
        self.from.len()
    }

    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError> {
        let [s, ds, dds, ddds] = self.profile.eval(t_s - self.start_s);
        for i in 0..self.from.len() {
            let delta = self.to[i] - self.from[i];
            out.q[i] = self.from[i] + delta * s;
            out.qd[i] = delta * ds;
            out.qdd[i] = delta * dds;
            out.qddd[i] = delta * ddds;
        }
        Ok(())
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn end_s(&self) -> f64 {
        self.start_s + self.profile.duration_s()
    }
}
