//! A flexible payload: a mass on a spring-damper, isotropic along the axes
//! it may move along and rigid along the others, mounted on the tool of an
//! arm — the seed's ch. 4 end-effector (identified there as a
//! second-order system of 2.55 Hz, ζ = 0.04, from an accelerometer at its
//! tip).

use rapier3d_f64::math::{Pose as Iso, Vector};
use rapier3d_f64::prelude::RigidBodyHandle;
use serde::{Deserialize, Serialize};

use super::sim::{Dof, Sim, mass_properties};
use crate::plant::{InvalidParameter, finite, non_negative, positive};

/// The payload as a scenario file names it (`[plant.payload]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadParams {
    /// Mass m (kg).
    pub mass_kg: f64,
    /// Natural frequency f_n of the mass on its spring with the mount held
    /// still (Hz): stiffness k = m (2π f_n)².
    pub natural_frequency_hz: f64,
    /// Damping ratio ζ: damping c = 2 ζ m 2π f_n.
    pub damping_ratio: f64,
    /// Where the mass sits, spring relaxed, in the tool frame (m).
    #[serde(default)]
    pub offset_m: [f64; 3],
    /// Radius of the mass, a solid sphere (m): its picture, and its
    /// rotary inertia 2/5 m r² about its centre.
    #[serde(default = "default_radius_m")]
    pub radius_m: f64,
    /// The axes of the mount frame the mass moves along on its springs;
    /// along the others it is held rigidly (default all three). One axis
    /// makes the payload a single mode, as a leaf spring or a parallel
    /// flexure is.
    #[serde(default)]
    pub flexible_axes: Axes,
}

/// A set of the axes x, y, z of a frame, at least one, written as a list of
/// their names (`["x", "z"]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axes([bool; 3]);

impl Axes {
    /// The names, in the order of the axes.
    const NAMES: [&'static str; 3] = ["x", "y", "z"];

    /// Per axis x, y, z, whether it is in the set.
    pub fn contains(&self) -> [bool; 3] {
        self.0
    }
}

impl Default for Axes {
    /// All three.
    fn default() -> Self {
        Axes([true; 3])
    }
}

impl Serialize for Axes {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let names: Vec<&str> = (0..3)
            .filter(|&i| self.0[i])
            .map(|i| Self::NAMES[i])
            .collect();
        names.serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for Axes {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let names = Vec::<String>::deserialize(deserializer)?;
        let mut set = [false; 3];
        for name in &names {
            let Some(i) = Self::NAMES.iter().position(|n| n == name) else {
                return Err(D::Error::custom(format!(
                    "unknown axis \"{name}\", expected \"x\", \"y\" or \"z\""
                )));
            };
            if std::mem::replace(&mut set[i], true) {
                return Err(D::Error::custom(format!("axis \"{name}\" is named twice")));
            }
        }
        if names.is_empty() {
            return Err(D::Error::custom(
                "name at least one axis of \"x\", \"y\", \"z\"",
            ));
        }
        Ok(Axes(set))
    }
}

fn default_radius_m() -> f64 {
    0.05
}

impl PayloadParams {
    /// Checks every parameter against what the model allows.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        positive("payload.mass_kg", self.mass_kg)?;
        positive("payload.natural_frequency_hz", self.natural_frequency_hz)?;
        non_negative("payload.damping_ratio", self.damping_ratio)?;
        for x in self.offset_m {
            finite("payload.offset_m", x)?;
        }
        positive("payload.radius_m", self.radius_m)
    }

    /// ω_n = 2π f_n (rad/s).
    pub fn natural_frequency_rad_s(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.natural_frequency_hz
    }

    /// Spring stiffness k = m ω_n² (N/m), the same along every axis.
    fn stiffness_n_per_m(&self) -> f64 {
        self.mass_kg * self.natural_frequency_rad_s().powi(2)
    }

    /// Damping c = 2 ζ m ω_n (N·s/m).
    fn damping_ns_per_m(&self) -> f64 {
        2.0 * self.damping_ratio * self.mass_kg * self.natural_frequency_rad_s()
    }
}

/// The finite-difference acceleration of a point over the last step,
/// a = (v_{n+1} − v_n)/h: with rapier's semi-implicit Euler it is the
/// acceleration the step applied, what an accelerometer averages over the
/// step (kinematic, gravity not included).
#[derive(Debug, Clone, Copy)]
pub(super) struct Accelerometer {
    velocity: Vector,
    acceleration: Vector,
}

impl Accelerometer {
    /// At rest, or moving at `velocity` with no acceleration measured yet.
    pub fn new(velocity: Vector) -> Self {
        Accelerometer {
            velocity,
            acceleration: Vector::ZERO,
        }
    }

    /// Takes the velocity at the end of a step of `dt_s`.
    pub fn update(&mut self, velocity: Vector, dt_s: f64) {
        self.acceleration = (velocity - self.velocity) / dt_s;
        self.velocity = velocity;
    }

    /// The last step's acceleration (m/s²).
    pub fn acceleration(&self) -> Vector {
        self.acceleration
    }
}

/// A point mass m on perpendicular springs k and dampers c along the
/// flexible axes of its mount frame on the tool, held rigidly along the
/// others:
///
/// ```text
/// m (ä_mount + s̈) = −k s − c ṡ + m g     (s the deflection, mount frame)
/// ```
///
/// so that with the mount held still each axis is the second-order system
/// s̈ + 2ζω_n ṡ + ω_n² s = 0 (seed ch. 4, eq. 4.1 with K = 1). The mass is a
/// multibody link free in translation along those axes relative to the
/// tool; the spring and damper forces are explicit (symplectic Euler with
/// the rest of the arm: no numerical damping, so the configured ζ is the
/// simulated one), applied to the mass and, reversed, to the tool
/// at the mass's position.
pub(super) struct Payload {
    mount: RigidBodyHandle,
    mount_frame: Iso,
    mass: RigidBodyHandle,
    /// The coordinates along the flexible axes, with their axis indices.
    dofs: Vec<(usize, Dof)>,
    params: PayloadParams,
    accelerometer: Accelerometer,
}

impl Payload {
    /// Mounts the payload on `mount`, its mount frame being the tool frame
    /// `tool_in_mount` moved by `params.offset_m`. Call before
    /// [`Sim::finish`].
    pub fn attach(
        sim: &mut Sim,
        mount: RigidBodyHandle,
        tool_in_mount: Iso,
        params: &PayloadParams,
    ) -> Self {
        let m = params.mass_kg;
        let i = 0.4 * m * params.radius_m.powi(2);
        let mass = sim.body(mass_properties(m, [0.0; 3], [i, i, i, 0.0, 0.0, 0.0]));
        let mount_frame =
            tool_in_mount * Iso::from_translation(Vector::from_array(params.offset_m));
        let dofs = sim.translational(mount, mass, mount_frame, params.flexible_axes.contains());
        Payload {
            mount,
            mount_frame,
            mass,
            dofs,
            params: params.clone(),
            accelerometer: Accelerometer::new(Vector::ZERO),
        }
    }

    /// Deflects the springs to their static equilibrium under `gravity` in
    /// the current pose, s = m Rᵀ g / k along the flexible axes, the arm at
    /// rest; call [`Sim::update_kinematics`] after.
    pub fn settle(&self, sim: &mut Sim, gravity_mps2: [f64; 3]) {
        let frame = sim.pose(self.mount) * self.mount_frame;
        let g = frame.rotation.inverse() * Vector::from_array(gravity_mps2);
        let s = (g * self.params.mass_kg / self.params.stiffness_n_per_m()).to_array();
        for &(axis, dof) in &self.dofs {
            sim.displace(dof, s[axis]);
        }
    }

    /// The mass and its picture radius (m).
    pub fn body(&self) -> (RigidBodyHandle, f64) {
        (self.mass, self.params.radius_m)
    }

    /// Deflection s of the mass from its relaxed position, in the mount
    /// frame (m); 0 along a rigid axis.
    pub fn deflection(&self, sim: &Sim) -> Vector {
        self.along_axes(|d| sim.position(d))
    }

    fn deflection_rate(&self, sim: &Sim) -> Vector {
        self.along_axes(|d| sim.velocity(d))
    }

    /// The vector of `value` of each flexible axis's coordinate, 0 along the
    /// rigid ones.
    fn along_axes(&self, value: impl Fn(Dof) -> f64) -> Vector {
        let mut v = [0.0; 3];
        for &(axis, dof) in &self.dofs {
            v[axis] = value(dof);
        }
        Vector::from_array(v)
    }

    /// Applies the spring and damper forces for the next step.
    pub fn apply(&self, sim: &mut Sim) {
        let local = -self.params.stiffness_n_per_m() * self.deflection(sim)
            - self.params.damping_ns_per_m() * self.deflection_rate(sim);
        let force = (sim.pose(self.mount) * self.mount_frame).rotation * local;
        let at = sim.pose(self.mass).translation;
        sim.add_force_at(self.mass, force, at);
        sim.add_force_at(self.mount, -force, at);
    }

    /// World velocity of the mass (m/s).
    fn velocity(&self, sim: &Sim) -> Vector {
        sim.point_velocity(self.mass, sim.pose(self.mass).translation)
    }

    /// Takes the state at the end of a step of `dt_s`.
    pub fn record(&mut self, sim: &Sim, dt_s: f64) {
        self.accelerometer.update(self.velocity(sim), dt_s);
    }

    /// The mass's world acceleration over the last step (m/s²).
    pub fn acceleration(&self) -> Vector {
        self.accelerometer.acceleration()
    }

    /// The squared frequencies k (M⁻¹)_ss of the spring along each
    /// flexible axis, the rest of the arm free (rad²/s²): lower bounds of
    /// the arm's highest mode, as in
    /// [`super::drive::Transmission::mode_squared`].
    pub fn modes_squared(&self, sim: &mut Sim) -> Vec<f64> {
        let k = self.params.stiffness_n_per_m();
        self.dofs
            .iter()
            .map(|&(_, d)| k * sim.inverse_inertia(d))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::rapier::testing::damped_oscillation;

    /// The seed's ch. 4 payload on a fixed mount.
    fn seed_payload() -> PayloadParams {
        PayloadParams {
            mass_kg: 2.0,
            natural_frequency_hz: 2.55,
            damping_ratio: 0.04,
            offset_m: [0.0, 0.0, 0.3],
            radius_m: 0.05,
            flexible_axes: Axes::default(),
        }
    }

    #[test]
    fn free_decay_has_the_configured_frequency_and_damping() {
        // Released 1 cm off along x, the mass rings down as
        // e^(−ζω t) cos(ω√(1−ζ²) t): frequency within 1 %, ζ within 5 %.
        let params = seed_payload();
        let mut sim = Sim::new([0.0, 0.0, -9.81]);
        let base = sim.fixed();
        let mut payload = Payload::attach(&mut sim, base, Iso::IDENTITY, &params);
        sim.finish();
        payload.settle(&mut sim, [0.0, 0.0, -9.81]);
        sim.displace(payload.dofs[0].1, 0.01);
        sim.update_kinematics();
        let h = 1e-3;
        let x: Vec<f64> = (0..4000)
            .map(|_| {
                payload.apply(&mut sim);
                sim.step(h).unwrap();
                payload.record(&sim, h);
                payload.deflection(&sim).x
            })
            .collect();
        let fit = damped_oscillation(&x, h);
        let f = fit.natural_frequency_rad_s / (2.0 * std::f64::consts::PI);
        assert!((f - 2.55).abs() / 2.55 < 0.01, "f_n = {f} Hz");
        assert!(
            (fit.damping_ratio - 0.04).abs() / 0.04 < 0.05,
            "ζ = {}",
            fit.damping_ratio
        );
        // Static sag m g / k, undisturbed by the swing along x.
        let sag = -9.81 / params.natural_frequency_rad_s().powi(2);
        assert!((payload.deflection(&sim).z - sag).abs() < 1e-9 * sag.abs().max(1.0));
    }

    #[test]
    fn a_payload_flexible_along_one_axis_is_held_along_the_others() {
        // On a leaf spring along x under gravity along −z and pushed along
        // x, y and z at once: it rings along x at f_n and never leaves the
        // x axis, no sag along z.
        let params = PayloadParams {
            flexible_axes: toml::from_str::<Holder>("axes = [\"x\"]").unwrap().axes,
            ..seed_payload()
        };
        let mut sim = Sim::new([0.0, 0.0, -9.81]);
        let base = sim.fixed();
        let mut payload = Payload::attach(&mut sim, base, Iso::IDENTITY, &params);
        sim.finish();
        payload.settle(&mut sim, [0.0, 0.0, -9.81]);
        assert_eq!(payload.dofs.len(), 1);
        sim.displace(payload.dofs[0].1, 0.01);
        sim.update_kinematics();
        let h = 1e-3;
        let start = sim.pose(payload.mass).translation;
        let mut off_axis = 0.0f64;
        let x: Vec<f64> = (0..4000)
            .map(|_| {
                payload.apply(&mut sim);
                sim.add_force_at(
                    payload.mass,
                    Vector::new(0.0, 3.0, 5.0),
                    sim.pose(payload.mass).translation,
                );
                sim.step(h).unwrap();
                payload.record(&sim, h);
                let moved = sim.pose(payload.mass).translation - start;
                off_axis = off_axis.max(moved.y.abs()).max(moved.z.abs());
                payload.deflection(&sim).x
            })
            .collect();
        let fit = damped_oscillation(&x, h);
        let f = fit.natural_frequency_rad_s / (2.0 * std::f64::consts::PI);
        assert!((f - 2.55).abs() / 2.55 < 0.01, "f_n = {f} Hz");
        assert!(off_axis < 1e-9, "the mass left the x axis by {off_axis} m");
    }

    #[derive(serde::Deserialize)]
    struct Holder {
        #[serde(default)]
        axes: Axes,
    }

    #[test]
    fn flexible_axes_are_one_to_three_named_axes() {
        let parse = |text: &str| toml::from_str::<Holder>(text).map(|h| h.axes.contains());
        assert_eq!(parse("").unwrap(), [true; 3]);
        assert_eq!(parse("axes = [\"z\", \"x\"]").unwrap(), [true, false, true]);
        for (text, says) in [
            ("axes = []", "at least one axis"),
            ("axes = [\"x\", \"x\"]", "named twice"),
            ("axes = [\"w\"]", "unknown axis \"w\""),
        ] {
            let error = parse(text).unwrap_err().to_string();
            assert!(error.contains(says), "{text}: {error}");
        }
        let axes = toml::from_str::<Holder>("axes = [\"y\"]").unwrap().axes;
        assert_eq!(serde_json::to_string(&axes).unwrap(), "[\"y\"]");
    }
}
