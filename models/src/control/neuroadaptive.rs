//! Neuroadaptive backstepping (seed ch. 2, eq. 2.7–2.10): the backstepping
//! law with RBF auxiliary models learned online.

use super::backstepping::{Backstepping, BacksteppingState, MEASURED, internal_ports};
use super::rbf::RbfNetwork;
use super::{ControlError, ControlInput, ControlLaw, LawPorts};
use crate::dynamics::inverse_dynamics;
use crate::port::Port;
use crate::reference::ReferenceSample;
use crate::robot::Robot;

/// The gains of the auxiliary models and their adaptive laws (seed
/// eq. 2.8 and 2.10), F₁ = f₁·I and F₂ = f₂·I.
///
/// The seed's κ₁, κ₂ are one number for all joints; here each joint has
/// its own, κ = diag(κ_j) (equal κ_j give the seed's law). With one
/// auxiliary weight active, joint j's link stage and its weights form a
/// loop M_jj r̈ + K_r ṙ + κ_j² f ‖Φ‖² r ≈ 0, so its weights learn at
/// ω_j ≈ κ_j √(f ‖Φ‖² / M_jj) (J_j in place of M_jj for h̃): one κ for a
/// shoulder and a wrist, whose inertias differ by orders of magnitude,
/// makes the light joint's loop fast and lightly damped. On the planar
/// arm (M₂₂/M₁₁ ≈ 0.08) one κ = 10 with f = 5 oscillates even on the
/// exact model; κ_j ∝ √M_jj for f̃ and ∝ √J_j for h̃ does not.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptationGains {
    /// κ₁ (N·m) per joint: scales the weights of f̃ = κ₁ Ŵ₁ᵀΦ.
    pub kappa1: Vec<f64>,
    /// κ₂ (N·m) per joint: scales the weights of h̃ = κ₂ Ŵ₂ᵀΦ.
    pub kappa2: Vec<f64>,
    /// f₁ > 0: the adaptation gain F₁ = f₁·I of Ŵ₁.
    pub f1: f64,
    /// f₂ > 0: the adaptation gain F₂ = f₂·I of Ŵ₂.
    pub f2: f64,
    /// γ₁ ≥ 0: the leakage of Ŵ₁.
    pub gamma1: f64,
    /// γ₂ ≥ 0: the leakage of Ŵ₂.
    pub gamma2: f64,
    /// ω_f (rad/s): the bandwidth of the command filter f̃ passes through
    /// on its way into the virtual control (e.g. [`DEFAULT_FILTER_RAD_S`]).
    pub filter_rad_s: f64,
}

/// A command filter bandwidth ω_f (rad/s) for [`AdaptationGains`]: above
/// the rate the weights learn at (tens of rad/s), well below a 1 kHz
/// controller's sampling rate.
pub const DEFAULT_FILTER_RAD_S: f64 = 100.0;

/// Neuroadaptive backstepping (seed ch. 2, eq. 2.7): [`Backstepping`]
/// with the nominal model terms f_n, h_n completed by auxiliary models of
/// what the nominal model gets wrong (inertias, stiffness, payload,
/// friction),
///
/// ```text
/// u = f_n + f̃ + K_r r,   τ = h_n + h̃ + D r + K ζ + K_s s
/// f̃(X) = κ₁ Ŵ₁ᵀ Φ(X),   h̃(X) = κ₂ Ŵ₂ᵀ Φ(X)                  (eq. 2.8)
/// ```
///
/// Φ the U Gaussian units of an [`RbfNetwork`] (eq. 2.9) over the
/// augmented state X = [q_dᵀ, q̇_dᵀ, q̈_dᵀ, qᵀ, θᵀ, q̇ᵀ, θ̇ᵀ]ᵀ
/// ([`augmented_state`]), whose centres and widths come from the initial
/// training stage ([`super::train`]); Ŵ₁, Ŵ₂ ∈ ℝ^{U×N} start at 0.
///
/// The excerpt leaves out the adaptive law (eq. 2.10) but names its gains
/// F₁, F₂ and γ₁, γ₂. This is the e-modification (K. S. Narendra, A. M.
/// Annaswamy, "A new adaptive law for robust adaptation without
/// persistent excitation", IEEE TAC 1987), in the form of the seed's
/// ref. \[16\] (F. L. Lewis, A. Yeşildirek, K. Liu, "Multilayer neural-net
/// robot controller with guaranteed tracking performance", IEEE TNN 1996;
/// Lewis, Jagannathan, Yeşildirek, *Neural Network Control of Robot
/// Manipulators and Nonlinear Systems*, 1999):
///
/// ```text
/// Ŵ̇₁ = F₁ (Φ(X) rᵀκ₁ − γ₁ ‖r‖ Ŵ₁)
/// Ŵ̇₂ = F₂ (Φ(X) sᵀκ₂ − γ₂ ‖s‖ Ŵ₂)
/// ```
///
/// f̃ enters the virtual control u, whose first and second derivatives the
/// motor stage needs (θ̇_a, θ̈_a), and the network's output moves — with
/// the weights and as X crosses the units — at rates no model gives. So f̃
/// reaches u through a critically damped second-order command filter of
/// bandwidth ω_f, f̄̈ = ω_f²(f̃ − f̄) − 2ω_f f̄̇, whose output's derivatives
/// are known exactly (command filtered backstepping: J. A. Farrell, M.
/// Polycarpou, M. Sharma, W. Dong, "Command filtered backstepping", IEEE
/// TAC 2009): u = f_n + f̄ + K_r r, and θ̇_a, θ̈_a stay the derivatives of
/// θ_a. The excerpt's eq. 2.7 adds f̃ directly, which is the limit
/// ω_f → ∞ with f̃'s rates left out; the filter's lag f̃ − f̄ is then the
/// perturbation instead. (On the planar arm's mismatched scenario
/// the two differ by about 1 % of the error.) The filter is integrated exactly over each sample,
/// f̃ held.
///
/// The gradient terms are what cancel the weight errors' terms
/// rᵀκ₁W̃₁ᵀΦ and sᵀκ₂W̃₂ᵀΦ in the derivative of
/// L + ½ tr(W̃₁ᵀF₁⁻¹W̃₁) + ½ tr(W̃₂ᵀF₂⁻¹W̃₂) (L of [`Backstepping`], the
/// auxiliary models entering the link and motor stages whose errors are
/// r and s); the leakage keeps the weights and errors uniformly
/// ultimately bounded without persistent excitation. e- rather than
/// σ-modification (−γ F Ŵ) because its leakage scales with the error: once
/// the arm tracks, it stops pulling the weights towards zero, so the
/// auxiliary models keep what they learned and the error is not left
/// proportional to γ — and it is the law whose gains are exactly the
/// seed's. Between samples the gradient term is integrated by Euler, the
/// leakage exactly (Ŵ ← Ŵ·exp(−dt f γ ‖r‖)), which is stable at any gain.
///
/// Internal signals: those of [`Backstepping`], then `f_nn` f̃, `f_filtered`
/// f̄ and `h_nn` h̃ (N·m, this sample's), `w1_norm` ‖Ŵ₁‖ and `w2_norm`
/// ‖Ŵ₂‖ (Frobenius, after the update) and `phi_max` max φᵢ(X).
#[derive(Debug, Clone)]
pub struct Neuroadaptive {
    base: Backstepping,
    network: RbfNetwork,
    gains: AdaptationGains,
    ports: LawPorts,
}

/// The state of a [`Neuroadaptive`] law.
#[derive(Debug, Clone)]
pub struct NeuroadaptiveState {
    base: BacksteppingState,
    /// Ŵ₁, row-major U × N.
    w1: Vec<f64>,
    /// Ŵ₂, row-major U × N.
    w2: Vec<f64>,
    /// When the last sample was taken (s).
    last_t_s: Option<f64>,
    /// The command filter's output f̄ and its rate.
    filtered: Vec<f64>,
    filtered_rate: Vec<f64>,
    /// Buffers for X, its projection and Φ.
    x: Vec<f64>,
    z: Vec<f64>,
    phi: Vec<f64>,
}

impl NeuroadaptiveState {
    /// Ŵ₁ and Ŵ₂, each row-major U × N.
    pub fn weights(&self) -> [&[f64]; 2] {
        [&self.w1, &self.w2]
    }
}

/// The augmented state X = [q_dᵀ, q̇_dᵀ, q̈_dᵀ, qᵀ, θᵀ, q̇ᵀ, θ̇ᵀ]ᵀ of seed
/// §2.2 (7N numbers) into `out`.
///
/// # Panics
/// If `out` does not have 7N elements.
pub fn augmented_state(
    reference: &ReferenceSample,
    [q, qd, theta, thetad]: [&[f64]; 4],
    out: &mut [f64],
) {
    let n = q.len();
    assert_eq!(out.len(), 7 * n, "X has 7N elements");
    let parts = [&reference.q, &reference.qd, &reference.qdd];
    for (chunk, part) in out.chunks_mut(n).zip(
        parts
            .into_iter()
            .map(Vec::as_slice)
            .chain([q, theta, qd, thetad]),
    ) {
        chunk.copy_from_slice(&part[..n]);
    }
}

/// The augmented state the arm of nominal model `model` would be in if it
/// followed `reference` exactly: q = q_d, and the motors where Spong's
/// model puts them, θ = q_d + K⁻¹ τ_s with τ_s = M q̈_d + C q̇_d + g the
/// transmitted torque, θ̇ = q̇_d + K⁻¹ τ̇_s (the damper's share neglected).
/// What the initial training stage can place the units along before any
/// run is recorded.
pub fn planned_augmented_state(model: &Robot, reference: &ReferenceSample, out: &mut [f64]) {
    use num_dual::Dual64;
    let lift = |a: &[f64], b: &[f64]| -> Vec<Dual64> {
        a.iter().zip(b).map(|(&a, &b)| Dual64::new(a, b)).collect()
    };
    let torque = inverse_dynamics(
        model,
        &lift(&reference.q, &reference.qd),
        &lift(&reference.qd, &reference.qdd),
        &lift(&reference.qdd, &reference.qddd),
        &model.gravity_mps2,
    );
    let k = |i: usize| model.joints[i].drive.stiffness_nm_per_rad;
    let n = model.dof();
    let theta: Vec<f64> = (0..n)
        .map(|i| reference.q[i] + torque[i].re / k(i))
        .collect();
    let thetad: Vec<f64> = (0..n)
        .map(|i| reference.qd[i] + torque[i].eps / k(i))
        .collect();
    augmented_state(
        reference,
        [&reference.q, &reference.qd, &theta, &thetad],
        out,
    );
}

impl Neuroadaptive {
    /// The neuroadaptive law on `base` with the units of `network`.
    ///
    /// # Panics
    /// If the network's input is not the 7N numbers of X for the N joints
    /// of `base` (the scenario loader checks this before).
    pub fn new(base: Backstepping, network: RbfNetwork, gains: AdaptationGains) -> Self {
        let n = base.model().dof();
        assert_eq!(network.input_dim(), 7 * n, "the network's input is not X");
        assert!(
            gains.kappa1.len() == n && gains.kappa2.len() == n,
            "one κ per joint"
        );
        let mut ports = internal_ports(n);
        ports.extend([
            Port::new("f_nn", "N·m", n, "auxiliary model f̃ = κ₁Ŵ₁ᵀΦ(X)"),
            Port::new(
                "f_filtered",
                "N·m",
                n,
                "f̃ through the command filter, into u",
            ),
            Port::new("h_nn", "N·m", n, "auxiliary model h̃ = κ₂Ŵ₂ᵀΦ(X)"),
            Port::new("w1_norm", "1", 1, "‖Ŵ₁‖ (Frobenius)"),
            Port::new("w2_norm", "1", 1, "‖Ŵ₂‖ (Frobenius)"),
            Port::new(
                "phi_max",
                "1",
                1,
                "max φᵢ(X), the closest unit's activation",
            ),
        ]);
        Neuroadaptive {
            base,
            network,
            gains,
            ports: LawPorts::motor_torque(MEASURED, n, ports),
        }
    }
}

/// One step of Ŵ̇ = F(Φ eᵀκ − γ ‖e‖ Ŵ) over `dt` (F = f·I): the leakage
/// exactly, the gradient by Euler.
fn adapt(w: &mut [f64], phi: &[f64], error: &[f64], kappa: &[f64], [f, gamma]: [f64; 2], dt: f64) {
    let norm = error.iter().map(|e| e * e).sum::<f64>().sqrt();
    let decay = (-dt * f * gamma * norm).exp();
    for (row, &phi) in w.chunks_mut(error.len()).zip(phi) {
        for ((w, &e), &k) in row.iter_mut().zip(error).zip(kappa) {
            *w = *w * decay + dt * f * k * phi * e;
        }
    }
}

/// κ Ŵᵀ Φ into `out`.
fn estimate(w: &[f64], phi: &[f64], kappa: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (row, &phi) in w.chunks(out.len()).zip(phi) {
        for ((o, w), k) in out.iter_mut().zip(row).zip(kappa) {
            *o += k * w * phi;
        }
    }
}

fn frobenius(w: &[f64]) -> f64 {
    w.iter().map(|w| w * w).sum::<f64>().sqrt()
}

impl ControlLaw for Neuroadaptive {
    type State = NeuroadaptiveState;

    fn initial_state(&self) -> NeuroadaptiveState {
        let n = self.base.model().dof();
        let u = self.network.neurons();
        NeuroadaptiveState {
            base: self.base.initial_state(),
            w1: vec![0.0; u * n],
            w2: vec![0.0; u * n],
            last_t_s: None,
            filtered: vec![0.0; n],
            filtered_rate: vec![0.0; n],
            x: vec![0.0; 7 * n],
            z: vec![0.0; self.network.plane_dim()],
            phi: vec![0.0; u],
        }
    }

    fn ports(&self) -> &LawPorts {
        &self.ports
    }

    fn update(
        &self,
        state: &mut NeuroadaptiveState,
        input: &ControlInput,
        command: &mut [f64],
        internal: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.base.model().dof();
        let m = input.measurement;
        let dt = state.last_t_s.map_or(0.0, |t| input.t_s - t);
        state.last_t_s = Some(input.t_s);
        augmented_state(
            input.reference,
            [m.get("q"), m.get("qd"), m.get("theta"), m.get("thetad")],
            &mut state.x,
        );
        self.network
            .activations(&state.x, &mut state.z, &mut state.phi);
        let (base, mine) = internal.split_at_mut(7 * n);
        let (f_nn, rest) = mine.split_at_mut(n);
        let (f_filtered, rest) = rest.split_at_mut(n);
        let (h_nn, norms) = rest.split_at_mut(n);
        let g = &self.gains;
        estimate(&state.w1, &state.phi, &g.kappa1, f_nn);
        estimate(&state.w2, &state.phi, &g.kappa2, h_nn);
        let w = g.filter_rad_s;
        let mut accel = vec![0.0; n];
        for i in 0..n {
            // ë + 2wė + w²e = 0 for e = f̄ − f̃ with f̃ held: e = (e₀ + (ė₀ +
            // w e₀)t)e^{−wt}, ė = (ė₀ − w(ė₀ + w e₀)t)e^{−wt}.
            let (e0, v0) = (state.filtered[i] - f_nn[i], state.filtered_rate[i]);
            let (b, decay) = (v0 + w * e0, (-w * dt).exp());
            let e = (e0 + b * dt) * decay;
            state.filtered_rate[i] = (v0 - w * b * dt) * decay;
            state.filtered[i] = f_nn[i] + e;
            accel[i] = -w * w * e - 2.0 * w * state.filtered_rate[i];
        }
        f_filtered.copy_from_slice(&state.filtered);
        let filtered = [&state.filtered[..], &state.filtered_rate, &accel];
        self.base
            .step(&mut state.base, input, (filtered, h_nn), command, base)?;
        let layout = &self.base.ports().internal;
        let (r, s) = (
            &base[layout.range("r").expect("a backstepping port")],
            &base[layout.range("s").expect("a backstepping port")],
        );
        adapt(
            &mut state.w1,
            &state.phi,
            r,
            &g.kappa1,
            [g.f1, g.gamma1],
            dt,
        );
        adapt(
            &mut state.w2,
            &state.phi,
            s,
            &g.kappa2,
            [g.f2, g.gamma2],
            dt,
        );
        norms[0] = frobenius(&state.w1);
        norms[1] = frobenius(&state.w2);
        norms[2] = state.phi.iter().copied().fold(0.0, f64::max);
        if norms.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(ControlError("the network's weights are not finite".into()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::testing::{Sine, simulate};
    use crate::control::{BacksteppingGains, Stateful, TrainingOptions, train};
    use crate::dynamics::gravity_torque;
    use crate::plant::FlexibleJointArm;
    use crate::reference::Reference;
    use crate::robot::presets;

    /// The planar arm's laws of `scenarios/ctrl_planar_{bs,nn}_*.toml`, the
    /// units placed along `reference` over `[0, placed_s]`.
    fn planar(reference: &dyn Reference, placed_s: f64, f: f64) -> (Backstepping, Neuroadaptive) {
        let robot = presets::planar_2link();
        let gains = BacksteppingGains {
            lambda: vec![20.0; 2],
            kr: vec![32.0, 2.7],
            kz: vec![100.0; 2],
            ks: vec![50.0, 20.0],
        };
        let mut sample = ReferenceSample::zeros(2);
        let samples: Vec<Vec<f64>> = (0..=(placed_s * 1e3) as usize)
            .map(|k| {
                reference.sample(k as f64 * 1e-3, &mut sample).unwrap();
                let mut x = vec![0.0; 14];
                planned_augmented_state(&robot, &sample, &mut x);
                x
            })
            .collect();
        let options = TrainingOptions {
            width_scale: 1.5,
            ..TrainingOptions::default()
        };
        let network = train(&samples, 2, &options).unwrap().network;
        let adaptation = AdaptationGains {
            kappa1: vec![10.0, 2.9],
            kappa2: vec![10.0, 6.3],
            f1: f,
            f2: f,
            gamma1: 0.1,
            gamma2: 0.1,
            filter_rad_s: DEFAULT_FILTER_RAD_S,
        };
        let base = Backstepping::new(robot, gains);
        (base.clone(), Neuroadaptive::new(base, network, adaptation))
    }

    /// The planar arm as it really is: softer, heavier, with friction (the
    /// `[model_error]` of `scenarios/ctrl_planar_*_mismatch.toml`).
    fn mismatched() -> Robot {
        let mut robot = presets::planar_2link();
        for j in &mut robot.joints {
            j.drive.stiffness_nm_per_rad *= 0.8;
            j.drive.motor_inertia_kgm2 *= 1.2;
            j.drive.coulomb_friction_nm = 2.0;
            j.drive.viscous_friction_nms_per_rad = 1.0;
            j.link.mass_kg *= 1.2;
            j.link.inertia_kgm2.iter_mut().for_each(|v| *v *= 1.2);
        }
        robot
    }

    fn sine() -> Sine {
        Sine {
            centre: vec![0.3, -0.3],
            amplitude: vec![0.5, 0.4],
            omega: 2.0,
        }
    }

    #[test]
    fn the_augmented_state_is_the_seeds_x_in_its_order() {
        let reference = ReferenceSample {
            q: vec![1.0, 2.0],
            qd: vec![3.0, 4.0],
            qdd: vec![5.0, 6.0],
            qddd: vec![99.0, 99.0],
        };
        let mut x = [0.0; 14];
        augmented_state(
            &reference,
            [&[7.0, 8.0], &[11.0, 12.0], &[9.0, 10.0], &[13.0, 14.0]],
            &mut x,
        );
        let expected: Vec<f64> = (1..=14).map(f64::from).collect();
        assert_eq!(x.to_vec(), expected);
    }

    #[test]
    fn the_planned_motors_hold_the_links_through_the_springs() {
        // At rest the motors sit K⁻¹g(q) ahead of the links.
        let robot = presets::planar_2link();
        let reference = ReferenceSample {
            q: vec![0.4, -0.3],
            ..ReferenceSample::zeros(2)
        };
        let mut x = [0.0; 14];
        planned_augmented_state(&robot, &reference, &mut x);
        let g = gravity_torque(&robot, &reference.q);
        for i in 0..2 {
            let k = robot.joints[i].drive.stiffness_nm_per_rad;
            assert!((x[8 + i] - (reference.q[i] + g[i] / k)).abs() < 1e-15);
            assert_eq!([x[10 + i], x[12 + i]], [0.0, 0.0]);
        }
    }

    #[test]
    fn without_adaptation_it_is_backstepping_to_the_bit() {
        let reference = sine();
        let (base, neuroadaptive) = planar(&reference, 3.2, 0.0);
        let run = |controller: &mut dyn crate::Controller| {
            let mut plant = FlexibleJointArm::new(&mismatched(), &[0.3, -0.3]).unwrap();
            simulate(&mut plant, controller, &reference, 1.0, 1e-3).error
        };
        let plain = run(&mut Stateful::new(base));
        let adaptive = run(&mut Stateful::new(neuroadaptive));
        assert!(
            plain
                .iter()
                .flatten()
                .zip(adaptive.iter().flatten())
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }

    #[test]
    fn the_weights_stay_bounded_over_a_60_s_run_and_the_error_falls() {
        // 60 s of a periodic motion (period π s) on the mismatched arm; the
        // units placed along one period. e-modification: the weights settle
        // instead of drifting, and the auxiliary models keep what they learn:
        // over the last 10 s the error was 1.5·10⁻⁴ rad RMS, backstepping's
        // 1.7·10⁻² (when this was written).
        let reference = sine();
        let (base, neuroadaptive) = planar(&reference, std::f64::consts::PI, 5.0);
        let layout = neuroadaptive.ports().internal.clone();
        let start = || FlexibleJointArm::new(&mismatched(), &[0.3, -0.3]).unwrap();
        let mut controller = Stateful::new(neuroadaptive);
        let nn = simulate(&mut start(), &mut controller, &reference, 60.0, 1e-3);
        let bs = simulate(
            &mut start(),
            &mut Stateful::new(base),
            &reference,
            60.0,
            1e-3,
        );
        let norms = |port: &str, from_s: f64, to_s: f64| {
            let range = layout.range(port).unwrap();
            nn.t.iter()
                .zip(&nn.internal)
                .filter(|(t, _)| **t >= from_s && **t < to_s)
                .map(|(_, internal)| internal[range.start])
                .fold(0.0f64, f64::max)
        };
        for port in ["w1_norm", "w2_norm"] {
            let (early, late) = (norms(port, 0.0, 30.0), norms(port, 30.0, 61.0));
            assert!(early.is_finite() && early > 0.0, "{port}: {early}");
            assert!(
                late <= 1.05 * early,
                "{port} grows: {early} in the first 30 s, {late} after"
            );
        }
        let last = |port: &str| nn.internal.last().unwrap()[layout.range(port).unwrap().start];
        let [w1, w2] = controller.state().weights();
        assert_eq!(frobenius(w1), last("w1_norm"));
        assert_eq!(frobenius(w2), last("w2_norm"));
        let (nn_rms, bs_rms) = (nn.rms_from(50.0), bs.rms_from(50.0));
        assert!(
            10.0 * nn_rms < bs_rms,
            "last 10 s: neuroadaptive {nn_rms:e}, backstepping {bs_rms:e} rad"
        );
    }
}
