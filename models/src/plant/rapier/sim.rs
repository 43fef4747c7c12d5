//! The rapier world of one plant: bodies and multibody joints, the explicit
//! forces applied to them, and the step.
//!
//! Everything rapier-specific the plants need goes through [`Sim`], so that
//! the plants read as mechanics (a rotor, a spring, a segment) and the
//! pitfalls of rapier 0.36 are handled once: the default joint
//! damping is zeroed, user forces are cleared after every step, link
//! velocities are read from the generalized velocities (rapier's per-body
//! velocities of multibody links lag a step), and rapier runs one substep per
//! [`Sim::step`].

use rapier3d_f64::math::{Matrix, Pose as Iso, Rotation, Vector};
use rapier3d_f64::prelude::{
    GenericJointBuilder, JointAxesMask, MassProperties, Multibody, MultibodyIndex, PhysicsWorld,
    RigidBodyBuilder, RigidBodyHandle,
};

use crate::plant::{PlantError, Pose};

/// Index of the rotation about the joint frame's x axis in rapier's 6-DoF
/// spatial layout (`0..3` linear, `3..6` angular): a revolute joint's
/// coordinate.
const ANG_X: usize = 3;

/// Rotation that takes the x axis onto the z axis (−90° about y): rapier's
/// revolute joints turn about the x axis of their frames, the
/// Denavit–Hartenberg joints of this crate about z.
fn x_to_z() -> Rotation {
    Rotation::from_rotation_y(-std::f64::consts::FRAC_PI_2)
}

/// One generalized coordinate of a multibody: the `local`-th free DoF of the
/// joint that attaches `body` to its parent, at spatial axis `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Dof {
    body: RigidBodyHandle,
    axis: usize,
    local: usize,
}

/// A rapier world holding one plant, stepped one rapier substep at a time.
pub(super) struct Sim {
    world: PhysicsWorld,
    /// The fixed bodies multibodies hang from (base, rotor anchor, …).
    roots: Vec<RigidBodyHandle>,
    /// Every dynamic body, to clear the forces applied to it after a step.
    dynamic: Vec<RigidBodyHandle>,
}

impl Sim {
    /// An empty world with uniform gravity (m/s²), no contacts, one solver
    /// iteration (= one substep) per [`Sim::step`].
    pub fn new(gravity_mps2: [f64; 3]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::from_array(gravity_mps2);
        let params = &mut world.integration_parameters;
        params.num_solver_iterations = 1;
        params.max_ccd_substeps = 0;
        params.normalized_max_linear_velocity = f64::MAX;
        Sim {
            world,
            roots: Vec::new(),
            dynamic: Vec::new(),
        }
    }

    /// A fixed body at the world origin, root of the multibodies attached to it.
    pub fn fixed(&mut self) -> RigidBodyHandle {
        let handle = self.world.bodies.insert(RigidBodyBuilder::fixed());
        self.roots.push(handle);
        handle
    }

    /// A dynamic body with mass properties `mprops` in its own frame. It
    /// only moves once a joint attaches it to a fixed root.
    pub fn body(&mut self, mprops: MassProperties) -> RigidBodyHandle {
        let builder = RigidBodyBuilder::dynamic()
            .additional_mass_properties(mprops)
            .can_sleep(false);
        let handle = self.world.bodies.insert(builder);
        self.dynamic.push(handle);
        handle
    }

    /// Attaches `child` to `parent` by a revolute multibody joint about the
    /// z axis of `joint_in_parent` (a frame in `parent`'s body frame), the
    /// child's body frame being `child_in_joint` in the joint frame at zero
    /// angle: child pose = parent pose · joint_in_parent · Rot_z(φ) ·
    /// child_in_joint, φ the returned coordinate (0 at construction).
    pub fn revolute(
        &mut self,
        parent: RigidBodyHandle,
        child: RigidBodyHandle,
        joint_in_parent: Iso,
        child_in_joint: Iso,
    ) -> Dof {
        // rapier: child in parent = F1 · Rot_x(φ) · F2⁻¹. With X = Rot(x→z),
        // F1 = joint_in_parent · X and F2 = child_in_joint⁻¹ · X this is
        // joint_in_parent · Rot_z(φ) · child_in_joint.
        let x = Iso::from_rotation(x_to_z());
        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(joint_in_parent * x)
            .local_frame2(child_in_joint.inverse() * x)
            .contacts_enabled(false);
        self.insert_joint(parent, child, joint);
        Dof {
            body: child,
            axis: ANG_X,
            local: 0,
        }
    }

    /// Attaches `child` to `parent` by a multibody joint free in the
    /// translations along the axes of `frame_in_parent` that `free` marks
    /// and locked in the others and in rotation: child pose = parent pose ·
    /// frame_in_parent · Trans(s), s the coordinates along the free axes (0
    /// at construction), returned with their axis indices.
    pub fn translational(
        &mut self,
        parent: RigidBodyHandle,
        child: RigidBodyHandle,
        frame_in_parent: Iso,
        free: [bool; 3],
    ) -> Vec<(usize, Dof)> {
        let linear = [
            JointAxesMask::LIN_X,
            JointAxesMask::LIN_Y,
            JointAxesMask::LIN_Z,
        ];
        let locked = linear
            .iter()
            .zip(free)
            .filter(|(_, free)| !free)
            .fold(JointAxesMask::ANG_AXES, |mask, (axis, _)| mask | *axis);
        let joint = GenericJointBuilder::new(locked)
            .local_frame1(frame_in_parent)
            .contacts_enabled(false);
        self.insert_joint(parent, child, joint);
        (0..3)
            .filter(|&axis| free[axis])
            .enumerate()
            .map(|(local, axis)| {
                (
                    axis,
                    Dof {
                        body: child,
                        axis,
                        local,
                    },
                )
            })
            .collect()
    }

    fn insert_joint(
        &mut self,
        parent: RigidBodyHandle,
        child: RigidBodyHandle,
        joint: GenericJointBuilder,
    ) {
        self.world
            .multibody_joints
            .insert(parent, child, joint, false)
            .expect("a body is attached to one parent only, within one tree");
    }

    /// Ends construction: takes in the bodies' mass properties (rapier
    /// would only at the first step), zeroes rapier's default multibody
    /// damping (0.1 on every angular DoF) and places every body at
    /// its coordinates. Call before setting springs, damping, friction or
    /// initial coordinates: joining multibodies re-indexes them.
    pub fn finish(&mut self) {
        for &handle in &self.dynamic {
            self.world.bodies[handle]
                .recompute_mass_properties_from_colliders(&self.world.colliders);
        }
        for root in self.roots.clone() {
            if let Some(mb) = self.multibody_mut(root) {
                mb.damping_mut().fill(0.0);
            }
        }
        self.update_kinematics();
    }

    /// Recomputes every body's pose from the joint coordinates.
    pub fn update_kinematics(&mut self) {
        let world = &mut self.world;
        for &root in &self.roots {
            let Some(link) = world.multibody_joints.rigid_body_link(root).copied() else {
                continue;
            };
            let mb = world
                .multibody_joints
                .get_multibody_mut(link.multibody)
                .expect("the root's multibody");
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
    }

    fn multibody_mut(&mut self, body: RigidBodyHandle) -> Option<&mut Multibody> {
        let index = self.multibody_index(body)?;
        self.world.multibody_joints.get_multibody_mut(index)
    }

    fn multibody_index(&self, body: RigidBodyHandle) -> Option<MultibodyIndex> {
        self.world
            .multibody_joints
            .rigid_body_link(body)
            .map(|l| l.multibody)
    }

    /// The multibody of `dof` and the index of `dof` in its generalized
    /// vectors.
    fn locate(&self, dof: Dof) -> (&Multibody, usize, usize) {
        let link = self
            .world
            .multibody_joints
            .rigid_body_link(dof.body)
            .expect("a DoF's body is a multibody link");
        let mb = self
            .world
            .multibody_joints
            .get_multibody(link.multibody)
            .expect("the link's multibody");
        let assembly = mb.link(link.id).expect("the link").assembly_id();
        (mb, link.id, assembly + dof.local)
    }

    /// Runs `f` on the multibody of `dof` with the index of `dof` in its
    /// generalized vectors.
    fn with_dof<R>(&mut self, dof: Dof, f: impl FnOnce(&mut Multibody, usize, usize) -> R) -> R {
        let (_, link_id, index) = self.locate(dof);
        let mb = self
            .multibody_mut(dof.body)
            .expect("a DoF's body is a multibody link");
        f(mb, link_id, index)
    }

    /// A passive spring of stiffness `k` (rest at 0) on `dof`, integrated by
    /// rapier implicitly: backward Euler, frequency atan(ωh)/h, numerical
    /// damping ratio ≈ ωh/2.
    pub fn set_spring(&mut self, dof: Dof, k: f64) {
        self.with_dof(dof, |mb, link, _| {
            mb.link_mut(link)
                .expect("the link")
                .joint
                .set_spring(dof.axis, k, 0.0);
        });
    }

    /// A viscous damper `d` on `dof` (generalized force −d·v), implicit.
    pub fn set_damping(&mut self, dof: Dof, d: f64) {
        self.with_dof(dof, |mb, _, i| mb.damping_mut()[i] = d);
    }

    /// Dry (Coulomb) friction of at most `f` on `dof`, a velocity
    /// constraint of rapier's solver (MuJoCo's `frictionloss`): it holds
    /// the DoF at rest below `f` and opposes its motion with `f` above.
    pub fn set_friction(&mut self, dof: Dof, f: f64) {
        self.with_dof(dof, |mb, _, i| mb.frictions_mut()[i] = f);
    }

    /// Adds `x` to the coordinate of `dof`; call [`Sim::update_kinematics`]
    /// once all coordinates are set.
    pub fn displace(&mut self, dof: Dof, x: f64) {
        self.with_dof(dof, |mb, _, i| {
            let mut disp = vec![0.0; mb.ndofs()];
            disp[i] = x;
            mb.apply_displacements(&disp);
        });
    }

    /// Sets the generalized velocity of `dof`.
    #[cfg(test)]
    pub fn set_velocity(&mut self, dof: Dof, v: f64) {
        self.with_dof(dof, |mb, _, i| mb.generalized_velocity_mut()[i] = v);
    }

    /// The coordinate of `dof` (rad or m).
    pub fn position(&self, dof: Dof) -> f64 {
        let (mb, link, _) = self.locate(dof);
        mb.link(link).expect("the link").joint().coords()[dof.axis]
    }

    /// The generalized velocity of `dof` (rad/s or m/s).
    pub fn velocity(&self, dof: Dof) -> f64 {
        let (mb, _, i) = self.locate(dof);
        mb.generalized_velocity()[i]
    }

    /// The diagonal entry (M⁻¹)_dd of the inverse mass matrix of the
    /// multibody of `dof`, at the current configuration: the inverse of the
    /// inertia `dof` sees with every other DoF free.
    pub fn inverse_inertia(&mut self, dof: Dof) -> f64 {
        let (_, _, i) = self.locate(dof);
        let index = self.multibody_index(dof.body).expect("a multibody link");
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(index)
            .expect("the link's multibody");
        mb.dof_inverse_inertia(&self.world.bodies)[i]
    }

    /// The generalized gravity force on `dof`, Q = Σ_b J_b,vᵀ m_b g over
    /// the bodies of its multibody (N·m or N): the torque the joint must
    /// supply to hold the arm still is −Q.
    pub fn gravity_force(&self, dof: Dof) -> f64 {
        let (mb, _, i) = self.locate(dof);
        let index = self.multibody_index(dof.body);
        let gravity = self.world.gravity;
        self.dynamic
            .iter()
            .filter(|&&b| self.multibody_index(b) == index)
            .map(|&b| {
                let link = self
                    .world
                    .multibody_joints
                    .rigid_body_link(b)
                    .expect("a link")
                    .id;
                let jacobian = mb.body_jacobian(link);
                let v = Vector::new(jacobian[(0, i)], jacobian[(1, i)], jacobian[(2, i)]);
                self.world.bodies[b].mass_properties().local_mprops.mass() * gravity.dot(v)
            })
            .sum()
    }

    /// The world pose of `body`'s frame, current after a step.
    pub fn pose(&self, body: RigidBodyHandle) -> Iso {
        match self.world.multibody_joints.rigid_body_link(body) {
            Some(link) => *self
                .world
                .multibody_joints
                .get_multibody(link.multibody)
                .and_then(|mb| mb.link(link.id))
                .expect("the body's link")
                .local_to_world(),
            None => *self.world.bodies[body].position(),
        }
    }

    /// The world centre of mass, linear velocity of the centre of mass and
    /// angular velocity of `body`, from the generalized velocities and the
    /// body Jacobian J(q) (rapier's own per-body velocities of multibody
    /// links are those of the start of the last step).
    fn motion(&self, body: RigidBodyHandle) -> (Vector, Vector, Vector) {
        let com = self.pose(body)
            * self.world.bodies[body]
                .mass_properties()
                .local_mprops
                .local_com;
        let Some(link) = self.world.multibody_joints.rigid_body_link(body) else {
            return (com, Vector::ZERO, Vector::ZERO);
        };
        let mb = self
            .world
            .multibody_joints
            .get_multibody(link.multibody)
            .expect("the link's multibody");
        let twist = mb.body_jacobian(link.id) * mb.generalized_velocity();
        let v = Vector::new(twist[0], twist[1], twist[2]);
        let w = Vector::new(twist[3], twist[4], twist[5]);
        (com, v, w)
    }

    /// The world velocity of the point of `body` at world position `point`:
    /// v = v_c + ω × (p − c).
    pub fn point_velocity(&self, body: RigidBodyHandle, point: Vector) -> Vector {
        let (com, v, w) = self.motion(body);
        v + w.cross(point - com)
    }

    /// Adds a world torque to `body` for the next step (nothing on a fixed
    /// body).
    pub fn add_torque(&mut self, body: RigidBodyHandle, torque: Vector) {
        if let Some(rb) = self.world.bodies.get_mut(body).filter(|rb| rb.is_dynamic()) {
            rb.add_torque(torque, false);
        }
    }

    /// Adds a world force acting at world point `point` of `body` for the
    /// next step: the force at the centre of mass and the torque
    /// (p − c) × f, with c from the current pose.
    pub fn add_force_at(&mut self, body: RigidBodyHandle, force: Vector, point: Vector) {
        let com = self.pose(body)
            * self.world.bodies[body]
                .mass_properties()
                .local_mprops
                .local_com;
        if let Some(rb) = self.world.bodies.get_mut(body).filter(|rb| rb.is_dynamic()) {
            rb.add_force(force, false);
            rb.add_torque((point - com).cross(force), false);
        }
    }

    /// Advances the world by `dt_s` in one rapier substep, under the forces
    /// added since the last step, then clears those forces (they persist in
    /// rapier otherwise).
    pub fn step(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::Other(format!("step must be > 0 s, got {dt_s}")));
        }
        self.world.integration_parameters.dt = dt_s;
        self.world.step();
        for &handle in &self.dynamic {
            let rb = &mut self.world.bodies[handle];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        if !self.world.quarantine().bodies().is_empty() {
            return Err(PlantError::NotFinite(
                "rapier disabled bodies whose state left the finite numbers".into(),
            ));
        }
        for mb in self.world.multibody_joints.multibodies() {
            if let Some(v) = mb.generalized_velocity().iter().find(|v| !v.is_finite()) {
                return Err(PlantError::NotFinite(format!("generalized velocity {v}")));
            }
        }
        Ok(())
    }

    /// Total kinetic energy of the dynamic bodies, Σ ½ m v_c² + ½ ωᵀ I ω (J).
    #[cfg(test)]
    pub fn kinetic_energy(&self) -> f64 {
        self.dynamic
            .iter()
            .map(|&body| {
                let (_, v, w) = self.motion(body);
                let mprops = &self.world.bodies[body].mass_properties().local_mprops;
                let rotation = Matrix::from_quat(self.pose(body).rotation);
                let inertia = rotation * mprops.reconstruct_inertia_matrix() * rotation.transpose();
                0.5 * mprops.mass() * v.length_squared() + 0.5 * w.dot(inertia * w)
            })
            .sum()
    }
}

/// Mass properties from a mass (kg), a centre of mass (m) and an inertia
/// tensor about the centre of mass (kg·m², [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]),
/// all in the body frame. rapier diagonalizes the tensor and inverts it, so
/// a principal moment below 10⁻⁶ of the largest (a slender rod about its
/// axis, a point mass) is raised to that floor: a negligible inertia that
/// keeps the inverse finite.
pub(super) fn mass_properties(
    mass_kg: f64,
    com_m: [f64; 3],
    inertia_kgm2: [f64; 6],
) -> MassProperties {
    let [xx, yy, zz, xy, xz, yz] = inertia_kgm2;
    let tensor = Matrix::from_cols(
        Vector::new(xx, xy, xz),
        Vector::new(xy, yy, yz),
        Vector::new(xz, yz, zz),
    );
    let mut mprops =
        MassProperties::with_inertia_matrix(Vector::from_array(com_m), mass_kg, tensor);
    let principal = mprops.principal_inertia();
    let floor = 1e-6 * principal.max_element().max(f64::MIN_POSITIVE);
    mprops.inv_principal_inertia = principal.map(|i| 1.0 / i.max(floor));
    mprops
}

/// A world pose in the plant's 3D-picture form.
pub(super) fn picture_pose(pose: &Iso) -> Pose {
    Pose {
        translation_m: pose.translation.to_array(),
        rotation_xyzw: pose.rotation.to_array(),
    }
}

/// The rigid transform Rot_z(θ) · Trans_z(d) · Trans_x(a) · Rot_x(α) of a
/// standard Denavit–Hartenberg joint (J. Denavit, R. S. Hartenberg, ASME J.
/// Appl. Mech. 1955; the distal convention of [`crate::robot`]).
pub(super) fn dh_transform(theta: f64, d: f64, a: f64, alpha: f64) -> Iso {
    Iso::from_rotation(Rotation::from_rotation_z(theta))
        * Iso::from_translation(Vector::new(0.0, 0.0, d))
        * Iso::from_translation(Vector::new(a, 0.0, 0.0))
        * Iso::from_rotation(Rotation::from_rotation_x(alpha))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_revolute_joint_turns_the_child_about_the_z_axis_of_its_frame() {
        // Joint frame 1 m along x of the base, child frame 0.5 m further
        // along x: at φ = 90° the child origin is at (1, 0.5, 0), its x axis
        // along the world y.
        let mut sim = Sim::new([0.0; 3]);
        let base = sim.fixed();
        let child = sim.body(mass_properties(
            1.0,
            [0.0; 3],
            [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        ));
        let joint_in_base = Iso::from_translation(Vector::X);
        let child_in_joint = Iso::from_translation(Vector::new(0.5, 0.0, 0.0));
        let dof = sim.revolute(base, child, joint_in_base, child_in_joint);
        sim.finish();
        sim.displace(dof, std::f64::consts::FRAC_PI_2);
        sim.update_kinematics();
        let pose = sim.pose(child);
        assert!((pose.translation - Vector::new(1.0, 0.5, 0.0)).length() < 1e-12);
        assert!((pose.rotation * Vector::X - Vector::Y).length() < 1e-12);
        assert_eq!(sim.position(dof), std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn inertia_tensor_keeps_its_off_diagonal_terms() {
        // A tensor with products of inertia is diagonalized by rapier and
        // must come back whole.
        let tensor = [2.0, 3.0, 4.0, 0.5, -0.3, 0.2];
        let mprops = mass_properties(1.5, [0.1, 0.2, 0.3], tensor);
        let m = mprops.reconstruct_inertia_matrix();
        let [xx, yy, zz, xy, xz, yz] = tensor;
        let expected = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]];
        for (i, row) in expected.iter().enumerate() {
            for (j, &e) in row.iter().enumerate() {
                assert!(
                    (m.col(j)[i] - e).abs() < 1e-12,
                    "I[{i}][{j}] = {}",
                    m.col(j)[i]
                );
            }
        }
        assert_eq!(mprops.local_com, Vector::new(0.1, 0.2, 0.3));
    }
}
