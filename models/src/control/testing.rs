//! What the controllers' tests share: a closed loop on the Spong arm.

use super::{ControlInput, Controller};
use crate::plant::{FlexibleJointArm, Plant};
use crate::port::Signals;
use crate::reference::{Reference, ReferenceError, ReferenceSample};

/// A closed-loop run, sampled at every controller sample.
pub(crate) struct Run {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// q_d − q per sample, per joint (rad).
    pub error: Vec<Vec<f64>>,
    /// The controller's internal signals per sample.
    pub internal: Vec<Vec<f64>>,
}

impl Run {
    /// RMS over joints and samples of the link error from `from_s` on.
    pub fn rms_from(&self, from_s: f64) -> f64 {
        let (sum, count) = self
            .t
            .iter()
            .zip(&self.error)
            .filter(|(t, _)| **t >= from_s)
            .fold((0.0, 0), |(s, c), (_, e)| {
                (s + e.iter().map(|x| x * x).sum::<f64>(), c + e.len())
            });
        (sum / count as f64).sqrt()
    }
}

/// Runs `controller` on `plant` along `reference` for `duration_s`, one
/// controller sample every `dt_s`, the command held in between.
pub(crate) fn simulate(
    plant: &mut FlexibleJointArm,
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    duration_s: f64,
    dt_s: f64,
) -> Run {
    let n = reference.dim();
    let mut sample = ReferenceSample::zeros(n);
    let mut y = plant.outputs().zeros();
    let mut tau = controller.command_layout().zeros();
    let mut internal = controller.internal_layout().zeros();
    let mut run = Run {
        t: Vec::new(),
        error: Vec::new(),
        internal: Vec::new(),
    };
    let steps = (duration_s / dt_s).round() as usize;
    for k in 0..=steps {
        let t_s = k as f64 * dt_s;
        reference
            .sample(t_s, &mut sample)
            .expect("a sine is defined everywhere");
        plant.output(&mut y);
        let input = ControlInput {
            t_s,
            reference: &sample,
            measurement: Signals::new(plant.outputs(), &y),
        };
        controller
            .update(&input, &mut tau, &mut internal)
            .unwrap_or_else(|e| panic!("t = {t_s}: {e}"));
        run.t.push(t_s);
        run.error.push((0..n).map(|i| sample.q[i] - y[i]).collect());
        run.internal.push(internal.clone());
        if k < steps {
            plant
                .step(&tau, dt_s)
                .unwrap_or_else(|e| panic!("t = {t_s}: {e}"));
        }
    }
    run
}

/// q_d = centre + amplitude·sin(ωt) per joint: a motion that never ends.
pub(crate) struct Sine {
    /// Centre per joint (rad).
    pub centre: Vec<f64>,
    /// Amplitude per joint (rad).
    pub amplitude: Vec<f64>,
    /// ω (rad/s).
    pub omega: f64,
}

impl Reference for Sine {
    fn dim(&self) -> usize {
        self.centre.len()
    }

    fn sample(&self, t_s: f64, out: &mut ReferenceSample) -> Result<(), ReferenceError> {
        let (s, c) = (self.omega * t_s).sin_cos();
        let w = self.omega;
        for i in 0..self.dim() {
            let a = self.amplitude[i];
            out.q[i] = self.centre[i] + a * s;
            out.qd[i] = a * w * c;
            out.qdd[i] = -a * w * w * s;
            out.qddd[i] = -a * w * w * w * c;
        }
        Ok(())
    }

    fn start_s(&self) -> f64 {
        0.0
    }

    fn end_s(&self) -> f64 {
        f64::INFINITY
    }
}
