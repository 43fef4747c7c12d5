//! The robot and its surroundings as spheres (seed Fig. 5.1 and 5.7): the
//! collision-free condition ‖c_j^rob(q) − c_k^obs‖ ≥ r_j^rob + r_k^obs for
//! every pair of a robot sphere and an obstacle sphere, and every robot
//! sphere inside the workspace box x_min ≤ c_x − r, c_x + r ≤ x_max, …

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::dynamics::{Scalar, link_frames};
use crate::robot::Robot;

/// A sphere fixed in the base frame: an obstacle or a piece of the
/// workspace boundary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    /// Centre in the base frame (m).
    pub center_m: [f64; 3],
    /// Radius (m).
    pub radius_m: f64,
}

/// A sphere carried by link `link` (1-based): its centre lies on the
/// segment from the origin of DH frame `link − 1` (the base for link 1) to
/// that of frame `link`, at fraction `along` of it (0 at the joint, 1 at
/// the next frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSphere {
    /// The link, 1 … dof.
    pub link: usize,
    /// Where the centre lies between the two frame origins.
    pub along: f64,
    /// Radius (m).
    pub radius_m: f64,
}

/// An axis-aligned box in the base frame; ±∞ (TOML `inf`) for an open side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    /// Lower corner (m).
    pub min_m: [f64; 3],
    /// Upper corner (m).
    pub max_m: [f64; 3],
}

/// The robot, the spheres that cover its links, the obstacle spheres and
/// the workspace box, with a safety margin on every clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct Workcell {
    /// The robot (its kinematics place the spheres).
    pub robot: Robot,
    /// The tool-centre point in the last link frame (m).
    pub tool_m: [f64; 3],
    /// Spheres on the robot's links.
    pub robot_spheres: Vec<LinkSphere>,
    /// Spheres in the base frame the robot's spheres must not touch.
    pub obstacles: Vec<Sphere>,
    /// The box the robot's spheres must stay inside.
    pub workspace: Option<Aabb>,
    /// Clearance demanded beyond contact (m).
    pub margin_m: f64,
}

/// Something a robot sphere may touch.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Contact {
    /// Obstacle k.
    Obstacle(usize),
    /// The face of the workspace box on `axis` at `bound`; `side` +1 for
    /// the upper face, −1 for the lower.
    Face { axis: usize, bound: f64, side: f64 },
}

impl Workcell {
    /// The finite faces of the workspace box.
    fn faces(&self) -> impl Iterator<Item = Contact> + '_ {
        let sides = self.workspace.iter().flat_map(|b| {
            let lower = (0..3).map(|axis| (axis, b.min_m[axis], -1.0));
            let upper = (0..3).map(|axis| (axis, b.max_m[axis], 1.0));
            lower.chain(upper)
        });
        sides
            .filter(|(_, bound, _)| bound.is_finite())
            .map(|(axis, bound, side)| Contact::Face { axis, bound, side })
    }

    /// How far from the base origin the centre of robot sphere `s` can
    /// ever be: Σ (|a_i| + |d_i|) over the joints before it, by the
    /// triangle inequality over the DH transforms (max(along, 1)·that of
    /// its own link).
    fn reach_m(&self, s: &LinkSphere) -> f64 {
        let length = |i: usize| {
            let dh = &self.robot.joints[i].dh;
            dh.a_m.abs() + dh.d_m.abs()
        };
        let before: f64 = (0..s.link - 1).map(length).sum();
        before + s.along.abs().max(1.0) * length(s.link - 1)
    }

    /// The pairs (robot sphere, contact) that some configuration can bring
    /// within the margin: the others can never be active and are no
    /// constraint. Worked out as they are walked (a few flops a pair), not
    /// kept: the constraints are evaluated in every derivative pass, and
    /// the fields may change between passes.
    fn pairs(&self) -> impl Iterator<Item = (usize, Contact)> + '_ {
        self.robot_spheres
            .iter()
            .enumerate()
            .flat_map(move |(j, s)| {
                let reach = self.reach_m(s) + s.radius_m + self.margin_m;
                let obstacles = self
                    .obstacles
                    .iter()
                    .enumerate()
                    .filter(move |(_, o)| Vector3::from(o.center_m).norm() - o.radius_m <= reach)
                    .map(|(k, _)| Contact::Obstacle(k));
                // A face lies bound·side from the base along its outward
                // normal.
                let faces = self.faces().filter(move |face| {
                    matches!(face, Contact::Face { bound, side, .. } if bound * side <= reach)
                });
                obstacles.chain(faces).map(move |contact| (j, contact))
            })
    }

    /// The number of constraint values [`Workcell::constraints`] writes:
    /// one per robot sphere and obstacle or finite face of the box that
    /// the sphere can reach.
    pub fn len(&self) -> usize {
        self.pairs().count()
    }

    /// Whether there is no constraint.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The centres of the robot spheres in the base frame at q.
    pub fn centers<D: Scalar>(&self, q: &[D]) -> Vec<Vector3<D>> {
        let frames = link_frames(&self.robot, q);
        let origin = |i: usize| {
            i.checked_sub(1)
                .map_or_else(Vector3::zeros, |k| frames[k].position)
        };
        self.robot_spheres
            .iter()
            .map(|s| {
                let (a, b) = (origin(s.link - 1), origin(s.link));
                a + (b - a) * D::from(s.along)
            })
            .collect()
    }

    /// The collision constraints g ≤ 0 at q into `out` (one per
    /// reachable pair), each a fraction of its pair's radii:
    /// (r_j + r_k + margin − ‖c_j − c_k‖)/(r_j + r_k) for robot sphere j
    /// and obstacle k, (r_j + margin ± (c_j − bound))/r_j for a face.
    pub fn constraints<D: Scalar>(&self, q: &[D], out: &mut [D]) {
        let centers = self.centers(q);
        for (value, (j, contact)) in out.iter_mut().zip(self.pairs()) {
            let (c, s) = (&centers[j], &self.robot_spheres[j]);
            *value = match contact {
                Contact::Obstacle(k) => {
                    let o = &self.obstacles[k];
                    let d = c - Vector3::from(o.center_m).map(D::from);
                    let reach = s.radius_m + o.radius_m;
                    (-d.dot(&d).sqrt() + reach + self.margin_m) / reach
                }
                Contact::Face { axis, bound, side } => {
                    ((c[axis] - bound) * side + s.radius_m + self.margin_m) / s.radius_m
                }
            };
        }
    }

    /// The true clearance at q (m): the smallest gap between a robot sphere
    /// and an obstacle or a face of the box, without the margin; negative
    /// when they overlap. ∞ with nothing to collide with.
    pub fn clearance_m(&self, q: &[f64]) -> f64 {
        let centers = self.centers(q);
        let mut gap = f64::INFINITY;
        for (c, s) in centers.iter().zip(&self.robot_spheres) {
            for o in &self.obstacles {
                let d = (c - Vector3::from(o.center_m)).norm();
                gap = gap.min(d - s.radius_m - o.radius_m);
            }
            for face in self.faces() {
                if let Contact::Face { axis, bound, side } = face {
                    gap = gap.min((bound - c[axis]) * side - s.radius_m);
                }
            }
        }
        gap
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The planar 2-link arm (links of 0.5 m and 0.4 m) with a sphere at
    /// its tip, in a box whose faces lie 0.8 m and 2 m from the base.
    fn workcell() -> Workcell {
        Workcell {
            robot: crate::robot::presets::planar_2link(),
            tool_m: [0.0; 3],
            robot_spheres: vec![LinkSphere {
                link: 2,
                along: 1.0,
                radius_m: 0.1,
            }],
            obstacles: vec![],
            workspace: Some(Aabb {
                min_m: [-0.8, -2.0, f64::NEG_INFINITY],
                max_m: [2.0, 0.8, f64::INFINITY],
            }),
            margin_m: 0.05,
        }
    }

    #[test]
    fn only_the_faces_a_sphere_can_reach_are_constraints() {
        let cell = workcell();
        let reach = cell.reach_m(&cell.robot_spheres[0]) + 0.1 + 0.05;
        assert!(reach > 0.8 && reach < 2.0, "reach {reach}");
        let faces: Vec<(usize, f64)> = cell
            .pairs()
            .filter_map(|(_, c)| match c {
                Contact::Face { axis, side, .. } => Some((axis, side)),
                Contact::Obstacle(_) => None,
            })
            .collect();
        // x ≥ −0.8 and y ≤ 0.8 are within reach; x ≤ 2 and y ≥ −2 are not.
        assert_eq!(faces, [(0, -1.0), (1, 1.0)]);
        assert_eq!(cell.len(), 2);
    }
}
