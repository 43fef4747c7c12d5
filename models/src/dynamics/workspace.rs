//! The robot's constants and the buffers of the dynamics, kept from one
//! call to the next.

use std::any::Any;
use std::cell::RefCell;

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::kinematics::{DhGeometry, JointTransform};
use super::newton_euler::Outward;
use super::{Frame, Scalar, check_lengths, inertia_tensor, vector};
use crate::robot::Robot;

/// What the dynamics needs of one joint and its link, worked out once from
/// the [`Robot`]: constants, which enter a product with a dual number as
/// plain factors (a scaling of each part, not a product of dual numbers).
#[derive(Debug, Clone, Copy)]
pub(super) struct JointModel {
    pub(super) geometry: DhGeometry,
    /// m_i.
    pub(super) mass: f64,
    /// The centre of mass c_i in frame i.
    pub(super) com: Vector3<f64>,
    /// I_i about the centre of mass, in frame i's axes.
    pub(super) inertia: Matrix3<f64>,
    /// r_i = ^{i−1}R_iᵀ p_i, from o_{i−1} to o_i in frame i: (a, d sin α,
    /// d cos α) whatever q.
    pub(super) r: Vector3<f64>,
    /// The joint axis z_{i−1} in frame i, ^{i−1}R_iᵀ z₀ = (0, sin α, cos α)
    /// whatever q.
    pub(super) axis: Vector3<f64>,
}

impl JointModel {
    fn new(joint: &crate::robot::Joint) -> Self {
        let geometry = DhGeometry::new(&joint.dh);
        let (sa, ca) = (geometry.sin_alpha, geometry.cos_alpha);
        JointModel {
            geometry,
            mass: joint.link.mass_kg,
            com: vector(&joint.link.com_m),
            inertia: inertia_tensor(&joint.link),
            r: vector(&[geometry.a_m, geometry.d_m * sa, geometry.d_m * ca]),
            axis: vector(&[0.0, sa, ca]),
        }
    }
}

/// The rigid-body dynamics of one [`Robot`] with its buffers: the joint
/// transforms and link frames at the last q (one sin/cos per joint, shared
/// by the Newton–Euler bias and the mass matrix), the Newton–Euler passes
/// and M(q) with its Cholesky factors, so that after [`Workspace::new`] no
/// call allocates.
///
/// The free functions of [`crate::dynamics`] are these methods on a
/// workspace of their own; a simulation that evaluates the dynamics
/// over and over keeps one. Generic over the scalar like them (`f64` by
/// default). The robot is copied in: a change to it afterwards needs a new
/// workspace.
#[derive(Debug, Clone)]
pub struct Workspace<D: Scalar = f64> {
    pub(super) joints: Vec<JointModel>,
    /// The robot's gravity (m/s², base frame).
    pub(super) gravity_mps2: [f64; 3],
    /// ^{i−1}T_i at the last q.
    pub(super) local: Vec<JointTransform<D>>,
    /// ^0T_i at the last q, once composed.
    pub(super) frames: Vec<Frame<D>>,
    /// Each joint's axis z_{i−1} and moment o_{i−1} × z_{i−1} in the base
    /// frame (its Plücker coordinates), for the mass matrix.
    pub(super) axes: Vec<(Vector3<D>, Vector3<D>)>,
    /// What the outward Newton–Euler pass leaves for the inward one.
    pub(super) outward: Vec<Outward<D>>,
    /// M(q), or (upper triangle) its factors L D Lᵀ after
    /// [`Workspace::forward_dynamics`].
    pub(super) mass: DMatrix<D>,
}

impl<D: Scalar> Workspace<D> {
    /// The workspace of `robot`.
    pub fn new(robot: &Robot) -> Self {
        let n = robot.dof();
        let joints: Vec<JointModel> = robot.joints.iter().map(JointModel::new).collect();
        Workspace {
            local: joints
                .iter()
                .map(|joint| joint.geometry.transform(D::from(0.0)))
                .collect(),
            joints,
            gravity_mps2: robot.gravity_mps2,
            frames: vec![Frame::identity(); n],
            axes: vec![(Vector3::zeros(), Vector3::zeros()); n],
            outward: vec![Outward::default(); n],
            mass: DMatrix::zeros(n, n),
        }
    }

    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The pose of every link frame 1…n in the base frame, as
    /// [`crate::dynamics::link_frames`].
    ///
    /// # Panics
    /// If `q` does not have one angle per joint.
    pub fn link_frames(&mut self, q: &[D]) -> &[Frame<D>] {
        self.set_configuration(q, true);
        &self.frames
    }

    /// The joint transforms ^{i−1}T_i at `q` (the one place that takes a
    /// sine and cosine of q) and, if `frames`, the link frames ^0T_i
    /// composed from them in the same pass.
    pub(super) fn set_configuration(&mut self, q: &[D], frames: bool) {
        check_lengths(self.dof(), &[q]);
        let mut pose: Option<Frame<D>> = None;
        let links = self
            .local
            .iter_mut()
            .zip(&mut self.frames)
            .zip(&self.joints);
        for (((transform, frame), joint), &qi) in links.zip(q) {
            let t = joint.geometry.transform(qi);
            *transform = t;
            if frames {
                // ^0T_1 is ^0T_1 itself: no product with the identity.
                let next = pose.map_or_else(|| t.frame(), |p| p.then(&t));
                *frame = next;
                pose = Some(next);
            }
        }
    }
}

/// How many workspaces a thread keeps for [`cached`] (robots × scalar
/// types); the one used longest ago goes first.
const KEPT_WORKSPACES: usize = 16;

thread_local! {
    /// This thread's workspaces, each with the robot it was made of, most
    /// recently used last.
    static KEPT: RefCell<Vec<Box<dyn Any>>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` on this thread's workspace of `robot` in the scalar `D`, made
/// on first use and kept, so that the free functions of
/// [`crate::dynamics`] — which a planner's derivative passes call over and
/// over in several scalar types — neither allocate nor work out the
/// robot's constants at every call. A workspace's buffers are written
/// before they are read in every call, so a kept one gives the results of
/// a new one to the bit. The workspace is taken out while `f` runs: a call
/// inside `f` for the same robot and scalar makes one of its own.
pub(super) fn cached<D: Scalar, R>(robot: &Robot, f: impl FnOnce(&mut Workspace<D>) -> R) -> R {
    type Entry<D> = (Robot, Workspace<D>);
    let kept = KEPT.with_borrow_mut(|kept| {
        let at = kept.iter().position(|entry| {
            entry
                .downcast_ref::<Entry<D>>()
                .is_some_and(|(of, _)| of == robot)
        })?;
        Some(kept.remove(at))
    });
    let mut entry = kept.unwrap_or_else(|| Box::new((robot.clone(), Workspace::<D>::new(robot))));
    let (_, workspace) = entry
        .downcast_mut::<Entry<D>>()
        .expect("found or made as an Entry<D>");
    let result = f(workspace);
    KEPT.with_borrow_mut(|kept| {
        if kept.len() == KEPT_WORKSPACES {
            kept.remove(0);
        }
        kept.push(entry);
    });
    result
}
