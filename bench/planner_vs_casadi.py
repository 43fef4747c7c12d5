#!/usr/bin/env python3
"""settle's planner against CasADi + IPOPT on the same transcription.

Usage:
    python3 bench/planner_vs_casadi.py [--scenario FILE|NAME] [--scenario-bin PATH]
                                       [--ipopt-initial-tf S] [--json]

The scenario (default scenarios/plan_wafer_case1.toml; a NAME is looked up as
scenarios/NAME.toml) must have a `planned` reference and a `[plan]` table.
Its problem is solved twice:

(a) by settle: `PATH plan SCENARIO --json`, run 3 times; its "solve_time_s"
    (best of 3), "tf_s", "iterations", "max_violation" and "status". PATH is
    --scenario-bin, by default target/release/scenario in the repository.
    settle's solve time covers the whole `solve` call (models/src/planning/
    solver.rs): every solve, the refinement's included, and the checks on
    500 samples between the knots; its first round ("rounds"[0]) solves the
    problem IPOPT solves here, the transcription with the limits at the knots
    only, to an optimality error of 1e-5 (a round before the last ends there
    when its limits are exceeded between the knots, as they are on every
    bundled plan).
(b) by IPOPT through CasADi's nlpsol (SX expressions, exact Hessian, IPOPT's
    default options and linear solver, MUMPS) on the transcription settle
    makes (models/src/planning/task.rs, arm.rs, workcell.rs, transcription.rs):
    - N + 1 Chebyshev–Lobatto knots ζ_k = −cos(kπ/N), the barycentric
      differentiation matrix D and the Clenshaw–Curtis weights w_k
      (chebyshev.rs);
    - the joints as triple integrators with ζ-scaled derivatives: state
      x = (q, ṽ, ã) = (q, (t_f/2) q̇, (t_f/2)² q̈), control u = (t_f/2)³ q⃛;
      decision vector z = (x at every knot, u at every knot, t_f) in settle's
      order; collocation (D X − (ṽ, ã, u))/s = 0 at every knot, s = the
      largest joint travel (at least 0.1 rad);
    - rest at `from` and at `to` (as fixed variables; settle: equality
      rows), t_f in [10⁻³ s, max_tf_s];
    - at every knot: |q^(k)| ≤ limit for velocity, acceleration and jerk,
      written as −1 ≤ x̃/((t_f/2)^k·limit) ≤ 1; |τ| and |τ̇| ≤ their limits
      as −1 ≤ τ/limit ≤ 1, τ by Newton–Euler written here in CasADi symbols
      from the robot's DH table and link inertias (the UR16e), τ̇ its
      directional derivative along (q̇, q̈, q⃛) (ca.jtimes); the tool-centre point's
      ζ-acceleration J(q)ã + J̇(q, ṽ)ṽ no longer than (t_f/2)²·limit; every
      (robot sphere, obstacle sphere) pair and every (robot sphere, finite
      face of the workspace box) pair that settle's reach test keeps, with
      the collision margin. The robot spheres sit on the segments between the
      standard-DH frame origins, computed here by forward kinematics in
      CasADi symbols from the robot's DH table. The constraint functions
      are settle's values (fractions of each constraint's scale) but for
      two rewritings of the same sets: settle's one-sided pair
      (±x̃ − b)/b ≤ 0 as the one two-sided row above, and the acceleration
      bound squared, ‖a‖² ≤ ((t_f/2)² limit)², smooth where a = 0 (at rest,
      at both ends). The distances stay ‖c_j − c_k‖: squared ones (the
      same set) took IPOPT 88 iterations instead of 26 on wafer case 2;
    - cost t_f + μ (t_f/2) Σ_k w_k Σ_j (u_kj/s)², the quadrature of
      t_f + μ ∫ Σ_j (u_j/s)² dt;
    - start: settle's straight line in joint space timed by
      35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ over the guessed t_f (initial_tf_s, or
      --ipopt-initial-tf for IPOPT alone: a plan with several local optima,
      such as the UR16e's around its obstacle, lets the reader find the
      one settle reached from another start), the
      ζ-scaled derivatives of that motion at the knots.
    Timed: the wall time of the solver call alone (the expressions and the
    nlpsol object are built beforehand), best of 3 calls from the same start;
    also IPOPT's own "Total seconds in IPOPT" and iteration count of that
    call. Its solution is checked as settle checks its own: the largest
    violation at the knots and on 500 evenly spaced samples of the
    interpolated solution, each a fraction of the constraint's scale, with
    settle's (unsquared) constraint values.

Prints a table, a row per solver: status, t_f, iterations, solve time (best
of 3), the solver's own time, the largest violation, and the ratio of
CasADi's solve time to settle's; then the relative difference of the two
t_f and whether settle meets its target (≤ 100 ms and faster than
CasADi). --json prints one JSON object instead:
    {"scenario", "settle": {...}, "casadi": {...}, "tf_relative_difference",
     "ratio", "target": {"settle_max_s", "met"}}

CasADi comes from bench/requirements-casadi.txt: the script makes its own
virtual environment bench/.venv-casadi from those pins on first use (and
again when they change) and re-executes itself in it, so `python3` of any
venv starts it. Exit status: 0 when both solvers ran (whatever their status),
1 when the scenario cannot be transcribed here or settle's binary fails,
2 for bad command-line arguments.
"""

import argparse
import contextlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
VENV = REPO_ROOT / "bench" / ".venv-casadi"
REQUIREMENTS = REPO_ROOT / "bench" / "requirements-casadi.txt"
DEFAULT_SCENARIO = REPO_ROOT / "scenarios" / "plan_wafer_case1.toml"
DEFAULT_SCENARIO_BIN = REPO_ROOT / "target" / "release" / "scenario"
REPETITIONS = 3
DENSE_SAMPLES = 500
SETTLE_TARGET_S = 0.100


def venv_python() -> Path:
    """The interpreter of bench/.venv-casadi."""
    return VENV / "bin" / "python"


def in_venv() -> bool:
    """Whether this process runs in bench/.venv-casadi."""
    return Path(sys.prefix).resolve() == VENV.resolve()


def ensure_venv() -> None:
    """Makes bench/.venv-casadi from the pins unless it holds them already
    (a copy of the requirements file inside it records what it holds)."""
    stamp = VENV / REQUIREMENTS.name
    pins = REQUIREMENTS.read_text()
    if venv_python().exists() and stamp.is_file() and stamp.read_text() == pins:
        return
    print(f"making {VENV.relative_to(REPO_ROOT)} from {REQUIREMENTS.name} ...", file=sys.stderr)
    shutil.rmtree(VENV, ignore_errors=True)
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True, stdout=sys.stderr)
    pip = [str(venv_python()), "-m", "pip", "install", "--quiet", "-r", str(REQUIREMENTS)]
    subprocess.run(pip, check=True, stdout=sys.stderr)
    stamp.write_text(pins)


if __name__ == "__main__" and not in_venv():
    ensure_venv()
    os.execv(venv_python(), [str(venv_python()), str(Path(__file__).resolve()), *sys.argv[1:]])

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402



@dataclass(frozen=True)
class Link:
    """A link's mass (kg), centre of mass in its DH frame (m) and inertia
    tensor elements [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about it in that frame's
    axes (kg·m²)."""

    mass: float
    com: tuple
    inertia: tuple

    def tensor(self) -> "ca.DM":
        """The inertia tensor as a 3 × 3 matrix."""
        xx, yy, zz, xy, xz, yz = self.inertia
        return ca.DM([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass(frozen=True)
class Robot:
    """Standard DH rows (a_m, alpha_rad, d_m, theta_offset_rad), the links'
    inertias (None: kinematics only) and gravity (m/s², base frame)."""

    dh: list
    links: list | None
    gravity: tuple = (0.0, 0.0, -9.81)


# The robots this script can plan, as models/src/robot/presets.rs defines them.
ROBOTS = {
    "wafer_robot": Robot(dh=[(0.30, 0.0, 0.0, 0.0), (0.30, 0.0, 0.0, 0.0), (0.25, 0.0, 0.0, 0.0)], links=None),
    "ur16e": Robot(
        dh=[
            (0.0, np.pi / 2, 0.1807, 0.0),
            (-0.4784, 0.0, 0.0, 0.0),
            (-0.36, 0.0, 0.0, 0.0),
            (0.0, np.pi / 2, 0.17415, 0.0),
            (0.0, -np.pi / 2, 0.11985, 0.0),
            (0.0, 0.0, 0.11655, 0.0),
        ],
        links=[
            Link(7.369, (0.0, -0.016, 0.030), (0.03351, 0.03374, 0.02100, 0.00002, -0.00001, 0.00374)),
            Link(10.450, (0.302, 0.0, 0.160), (0.02796, 0.47558, 0.47635, -0.00010, -0.00720, 0.00003)),
            Link(4.321, (0.194, 0.0, 0.065), (0.01091, 0.12060, 0.11714, 0.00006, 0.01012, 0.00001)),
            Link(2.180, (0.0, -0.009, 0.011), (0.00609, 0.00245, 0.00579, -0.00001, 0.0, 0.00083)),
            Link(2.033, (0.0, 0.018, 0.012), (0.00389, 0.00219, 0.00363, -0.00001, 0.0, -0.00045)),
            Link(0.907, (0.0, 0.0, -0.044), (0.00117, 0.00118, 0.00084, 0.0, 0.0, 0.0)),
        ],
    ),
}
# [plan] keys settle supports that this transcription does not.
UNSUPPORTED = ("position_min_rad", "position_max_rad")
# The torque and torque-rate limits' [plan] keys.
TORQUE_KEYS = {"torque": "torque_limit_nm", "torque_rate": "torque_rate_limit_nm_per_s"}
# The limited derivative orders k (scaled by (t_f/2)^k) and their [plan] keys.
LIMIT_KEYS = {1: "velocity_limit_rad_per_s", 2: "acceleration_limit_rad_per_s2", 3: "jerk_limit_rad_per_s3"}


class ScenarioError(Exception):
    """A scenario this script cannot transcribe."""


@dataclass(frozen=True)
class Task:
    """A scenario's planning problem, as settle's `ArmTask::problem` makes it."""

    robot: Robot
    tool: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    degree: int
    initial_tf: float
    max_tf: float
    mu: float
    limits: dict
    torque_limits: dict
    tcp_acceleration_limit: float | None
    margin: float
    workspace: tuple | None
    obstacles: list
    robot_spheres: list

    @property
    def dh(self) -> list:
        """The robot's DH rows."""
        return self.robot.dh

    @property
    def dof(self) -> int:
        """The number of joints."""
        return len(self.dh)

    @property
    def travel(self) -> float:
        """The scale of every state and control: the largest move, ≥ 0.1 rad."""
        return max(0.1, float(np.max(np.abs(self.goal - self.start))))


def resolve_scenario(text: str) -> Path:
    """A scenario file, or scenarios/NAME.toml for a bare name."""
    path = Path(text)
    if path.is_file():
        return path.resolve()
    named = REPO_ROOT / "scenarios" / f"{text}.toml"
    if named.is_file():
        return named
    raise ScenarioError(f"no scenario file {text} (nor {named})")


def read_task(path: Path) -> Task:
    """The planning problem of the scenario at `path`."""
    doc = tomllib.loads(path.read_text())
    plan, reference, plant = doc.get("plan"), doc.get("reference", {}), doc.get("plant", {})
    if plan is None or reference.get("kind") != "planned":
        raise ScenarioError(f"{path.name} has no planned reference with a [plan] table")
    if plant.get("robot") not in ROBOTS:
        raise ScenarioError(f"robot {plant.get('robot')!r}: this script knows {sorted(ROBOTS)}")
    unsupported = [key for key in UNSUPPORTED if key in plan]
    if unsupported:
        raise ScenarioError(f"[plan] {', '.join(unsupported)}: not transcribed here")
    robot = ROBOTS[plant["robot"]]
    torque_limits = {k: np.array(plan[key], dtype=float) for k, key in TORQUE_KEYS.items() if key in plan}
    if torque_limits and robot.links is None:
        raise ScenarioError(f"torque limits on {plant['robot']}: this script has no inertias for it")
    workspace = plan.get("workspace")
    return Task(
        robot=robot,
        tool=np.array(plant.get("tool_m", [0.0, 0.0, 0.0]), dtype=float),
        start=np.array(reference["from"], dtype=float),
        goal=np.array(reference["to"], dtype=float),
        degree=plan["degree"],
        initial_tf=plan.get("initial_tf_s", 10.0),
        max_tf=plan.get("max_tf_s", 100.0),
        mu=plan.get("regularization", 0.0),
        limits={k: np.array(plan[key], dtype=float) for k, key in LIMIT_KEYS.items() if key in plan},
        torque_limits=torque_limits,
        tcp_acceleration_limit=plan.get("tcp_acceleration_limit_mps2"),
        margin=plan.get("collision_margin_m", 0.0),
        workspace=None if workspace is None else (workspace["min_m"], workspace["max_m"]),
        obstacles=[(np.array(o["center_m"], dtype=float), o["radius_m"]) for o in plan.get("obstacles", [])],
        robot_spheres=[(s["link"], s["along"], s["radius_m"]) for s in plan.get("robot_spheres", [])],
    )


# --- The Chebyshev–Lobatto grid (models/src/planning/chebyshev.rs) ---------


@dataclass(frozen=True)
class Grid:
    """N + 1 knots ζ_k = −cos(kπ/N), barycentric weights, D and w."""

    nodes: np.ndarray
    barycentric: np.ndarray
    differentiation: np.ndarray
    quadrature: np.ndarray

    @staticmethod
    def new(n: int) -> "Grid":
        """The grid of degree n."""
        k = np.arange(n + 1)
        nodes = -np.cos(k * np.pi / n)
        v = np.where(k % 2 == 0, 1.0, -1.0)
        v[[0, n]] *= 0.5
        return Grid(nodes, v, differentiation(nodes, v), clenshaw_curtis(n))

    def lagrange(self, zeta: float) -> np.ndarray:
        """The Lagrange polynomials ℓ_j(ζ) in barycentric form."""
        hit = np.flatnonzero(self.nodes == zeta)
        if hit.size:
            return (np.arange(len(self.nodes)) == hit[0]).astype(float)
        terms = self.barycentric / (zeta - self.nodes)
        return terms / terms.sum()


def differentiation(nodes: np.ndarray, v: np.ndarray) -> np.ndarray:
    """D_ij = (v_j/v_i)/(ζ_i − ζ_j), D_ii = −Σ_{j≠i} D_ij."""
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    d = (v[None, :] / v[:, None]) / diff
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(d, -d.sum(axis=1))
    return d


def clenshaw_curtis(n: int) -> np.ndarray:
    """w_j = (c_j/N)·[1 − Σ_{k=1}^{⌊N/2⌋} b_k/(4k² − 1)·cos(2kθ_j)]."""
    theta = np.arange(n + 1) * np.pi / n
    k = np.arange(1, n // 2 + 1)
    b = np.where(2 * k == n, 1.0, 2.0)
    sums = (b / (4.0 * k * k - 1.0) * np.cos(2.0 * np.outer(theta, k))).sum(axis=1)
    c = np.full(n + 1, 2.0)
    c[[0, n]] = 1.0
    return c / n * (1.0 - sums)


def smoothstep7(tau: np.ndarray) -> list:
    """[s, s′, s″, s‴] of s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (transcription.rs)."""
    t = np.clip(tau, 0.0, 1.0)
    t2, t3 = t * t, t * t * t
    return [
        t2 * t2 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3),
        t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3),
    ]


# --- The workcell (models/src/planning/workcell.rs) ------------------------


@dataclass(frozen=True)
class ObstaclePair:
    """Robot sphere `sphere` against obstacle `obstacle`."""

    sphere: int
    obstacle: int


@dataclass(frozen=True)
class FacePair:
    """Robot sphere `sphere` against the box face on `axis` at `bound`
    (`side` +1 for the upper face, −1 for the lower)."""

    sphere: int
    axis: int
    bound: float
    side: float


def faces(task: Task) -> list:
    """The finite faces (axis, bound, side) of the workspace box, lower ones first."""
    if task.workspace is None:
        return []
    lo, hi = task.workspace
    candidates = [(a, lo[a], -1.0) for a in range(3)] + [(a, hi[a], 1.0) for a in range(3)]
    return [f for f in candidates if np.isfinite(f[1])]


def reach(task: Task, link: int, along: float) -> float:
    """How far from the base a centre on `link` at `along` can ever be."""
    length = [abs(a) + abs(d) for a, _, d, _ in task.dh]
    return sum(length[: link - 1]) + max(abs(along), 1.0) * length[link - 1]


def contact_pairs(task: Task) -> list:
    """The pairs settle keeps: those some configuration can bring within the
    margin (Workcell::pairs), per robot sphere obstacles first, then faces."""
    pairs = []
    for j, (link, along, radius) in enumerate(task.robot_spheres):
        limit = reach(task, link, along) + radius + task.margin
        for k, (center, r) in enumerate(task.obstacles):
            if np.linalg.norm(center) - r <= limit:
                pairs.append(ObstaclePair(j, k))
        for axis, bound, side in faces(task):
            # The face lies bound·side from the base along its outward normal.
            if bound * side <= limit:
                pairs.append(FacePair(j, axis, bound, side))
    return pairs


# --- Kinematics in CasADi symbols (models/src/dynamics/kinematics.rs) -------


def dh_rotation(angle, alpha: float):
    """^{i−1}R_i of standard DH, Rot_z(angle)·Rot_x(α)."""
    c, s = ca.cos(angle), ca.sin(angle)
    ca_, sa = np.cos(alpha), np.sin(alpha)
    return ca.vertcat(ca.horzcat(c, -s * ca_, s * sa), ca.horzcat(s, c * ca_, -c * sa), ca.horzcat(0, sa, ca_))


def frame_origins(task: Task, q):
    """The base origin and the origins of DH frames 1…n (standard DH:
    Rot_z(q + offset)·Trans_z(d)·Trans_x(a)·Rot_x(α)), and frame n's rotation."""
    rotation, position = ca.SX.eye(3), ca.SX.zeros(3)
    origins = [position]
    for i, (a, alpha, d, offset) in enumerate(task.dh):
        angle = q[i] + offset
        position = position + rotation @ ca.vertcat(a * ca.cos(angle), a * ca.sin(angle), d)
        rotation = rotation @ dh_rotation(angle, alpha)
        origins.append(position)
    return origins, rotation


# --- Dynamics in CasADi symbols (models/src/dynamics/newton_euler.rs) -------


def inverse_dynamics(robot: Robot, q, qd, qdd):
    """τ = M(q)q̈ + C(q, q̇)q̇ + g(q) by recursive Newton–Euler in the link
    frames: outward ω_i = Rᵀ(ω_{i−1} + q̇_i z₀), ω̇_i = Rᵀ(ω̇_{i−1} + q̈_i z₀
    + q̇_i ω_{i−1} × z₀), a_i = Rᵀa_{i−1} + ω̇_i × r_i + ω_i × (ω_i × r_i)
    from a_0 = −g; inward f_i = R_{i+1}f_{i+1} + m_i a_ci, μ_i =
    R_{i+1}μ_{i+1} + r_i × f_i + c_i × m_i a_ci + I_i ω̇_i + ω_i × I_iω_i,
    τ_i = μ_i · Rᵀz₀, with r_i = (a, d sin α, d cos α) from o_{i−1} to o_i."""
    z0 = ca.DM([0.0, 0.0, 1.0])
    omega, omega_dot, accel = ca.SX.zeros(3), ca.SX.zeros(3), -ca.DM(robot.gravity)
    outward = []
    for i, ((a, alpha, d, offset), link) in enumerate(zip(robot.dh, robot.links, strict=True)):
        rotation = dh_rotation(q[i] + offset, alpha)
        r, c, inertia = ca.DM([a, d * np.sin(alpha), d * np.cos(alpha)]), ca.DM(link.com), link.tensor()
        omega_dot = rotation.T @ (omega_dot + qdd[i] * z0 + qd[i] * ca.cross(omega, z0))
        omega = rotation.T @ (omega + qd[i] * z0)
        accel = rotation.T @ accel + ca.cross(omega_dot, r) + ca.cross(omega, ca.cross(omega, r))
        force = link.mass * (accel + ca.cross(omega_dot, c) + ca.cross(omega, ca.cross(omega, c)))
        moment = ca.cross(c, force) + inertia @ omega_dot + ca.cross(omega, inertia @ omega)
        outward.append((rotation, r, force, moment, ca.DM([0.0, np.sin(alpha), np.cos(alpha)])))
    force, moment, torques = ca.SX.zeros(3), ca.SX.zeros(3), []
    outer = None
    for rotation, r, link_force, link_moment, axis in reversed(outward):
        if outer is None:
            force = link_force
            moment = ca.cross(r, force) + link_moment
        else:
            force = outer @ force + link_force
            moment = outer @ moment + ca.cross(r, force) + link_moment
        torques.append(ca.dot(moment, axis))
        outer = rotation
    return ca.vertcat(*reversed(torques))


def torque_function(robot: Robot) -> ca.Function:
    """(q, q̇, q̈, q⃛) ↦ (τ, τ̇): Newton–Euler and its directional derivative
    along the motion, dτ/dt = ∂τ/∂(q, q̇, q̈)·(q̇, q̈, q⃛)."""
    n = len(robot.dh)
    q, qd, qdd, qddd = (ca.SX.sym(name, n) for name in ("q", "qd", "qdd", "qddd"))
    tau = inverse_dynamics(robot, q, qd, qdd)
    tau_dot = ca.jtimes(tau, ca.vertcat(q, qd, qdd), ca.vertcat(qd, qdd, qddd))
    return ca.Function("torque", [q, qd, qdd, qddd], [tau, tau_dot])


@dataclass
class Knot:
    """The symbols of one knot and what the path constraints need of them."""

    v: ca.SX
    a: ca.SX
    u: ca.SX
    tf: ca.SX
    centers: list
    tcp_acceleration: ca.SX
    torques: dict

    @staticmethod
    def new(task: Task, x, u, tf) -> "Knot":
        """The knot at state x = (q, ṽ, ã), control u = j̃ and t_f: the robot
        spheres' centres, the TCP's ζ-acceleration J(q)ã + J̇(q, ṽ)ṽ and,
        where limited, the joint torques τ and their rates τ̇ (physical
        units, arm.rs `torque`): τ by Newton–Euler at q̇ = (2/t_f)ṽ,
        q̈ = (2/t_f)²ã, and τ̇ = ∂τ/∂q q̇ + ∂τ/∂q̇ q̈ + ∂τ/∂q̈ q⃛ with
        q⃛ = (2/t_f)³u."""
        n = task.dof
        q, v, a = x[:n], x[n : 2 * n], x[2 * n :]
        torques = {}
        if task.torque_limits:
            tau, tau_dot = torque_function(task.robot)(q, v * (2.0 / tf), a * (2.0 / tf) ** 2, u * (2.0 / tf) ** 3)
            torques = {k: {"torque": tau, "torque_rate": tau_dot}[k] for k in task.torque_limits}
        origins, rotation = frame_origins(task, q)
        centers = [
            origins[link - 1] + (origins[link] - origins[link - 1]) * along
            for link, along, _ in task.robot_spheres
        ]
        tcp = origins[-1] + rotation @ ca.DM(task.tool)
        jacobian = ca.jacobian(tcp, q)
        acceleration = jacobian @ a + ca.jacobian(jacobian @ v, q) @ v
        return Knot(v, a, u, tf, centers, acceleration, torques)

    def scaled(self, order: int):
        """The ζ-scaled derivative (t_f/2)^k q^(k) of order k = 1, 2, 3."""
        return {1: self.v, 2: self.a, 3: self.u}[order]

    def half_tf(self, order: int):
        """(t_f/2)^k."""
        return (0.5 * self.tf) ** order


def limit_ratios(task: Task, knot: Knot) -> list:
    """x̃/((t_f/2)^k·limit) per limited derivative order k, i.e. q^(k)/limit,
    then τ/limit and τ̇/limit where limited: within [−1, 1] when the limit
    holds (arm.rs `bounded`)."""
    ratios = [knot.scaled(k) / (knot.half_tf(k) * ca.DM(limit)) for k, limit in task.limits.items()]
    return ratios + [knot.torques[k] / ca.DM(limit) for k, limit in task.torque_limits.items()]


def clearances(task: Task, pairs: list, knot: Knot) -> list:
    """settle's collision values g ≤ 0 at a knot, one per pair (workcell.rs
    `constraints`): (r_j + r_k + margin − ‖c_j − c_k‖)/(r_j + r_k) for an
    obstacle, (r_j + margin ± (c_j − bound))/r_j for a face."""
    values = []
    for pair in pairs:
        center, radius = knot.centers[pair.sphere], task.robot_spheres[pair.sphere][2]
        if isinstance(pair, ObstaclePair):
            o_center, o_radius = task.obstacles[pair.obstacle]
            distance = ca.norm_2(center - ca.DM(o_center))
            values.append((radius + o_radius + task.margin - distance) / (radius + o_radius))
        else:
            values.append(((center[pair.axis] - pair.bound) * pair.side + radius + task.margin) / radius)
    return values


def tcp_bound(task: Task, knot: Knot):
    """(t_f/2)²·limit: the bound on the TCP's ζ-acceleration."""
    return knot.half_tf(2) * task.tcp_acceleration_limit


def nlp_constraints(task: Task, pairs: list, knot: Knot) -> list:
    """The path constraints at a knot for IPOPT, as (g, lower, upper): settle's
    values, but the acceleration bound squared (smooth at rest, a = 0)."""
    rows = [(ratio, -1.0, 1.0) for ratio in limit_ratios(task, knot)]
    rows += [(g, -np.inf, 0.0) for g in clearances(task, pairs, knot)]
    if task.tcp_acceleration_limit is not None:
        rows.append((ca.sumsqr(knot.tcp_acceleration) / tcp_bound(task, knot) ** 2, -np.inf, 1.0))
    return rows


def settle_excess(task: Task, pairs: list, knot: Knot):
    """The largest excess of a path constraint at a knot with settle's values
    (arm.rs `path`): max(0, g) or max(0, ‖h‖ − r), the worst of them."""
    excess = [ca.SX(0.0)]
    excess += [ca.mmax(ca.fabs(ratio)) - 1.0 for ratio in limit_ratios(task, knot)]
    excess += clearances(task, pairs, knot)
    if task.tcp_acceleration_limit is not None:
        excess.append(ca.norm_2(knot.tcp_acceleration) / tcp_bound(task, knot) - 1.0)
    return ca.mmax(ca.vertcat(*excess))


# --- The transcription (models/src/planning/transcription.rs) ---------------


class Transcription:
    """The transcribed problem over z = (x(T_k), u(T_k), k = 0…N; t_f)."""

    def __init__(self, task: Task):
        self.task = task
        self.grid = Grid.new(task.degree)
        self.knots = task.degree + 1
        self.n, self.m = 3 * task.dof, task.dof
        self.size = self.knots * (self.n + self.m) + 1
        self.pairs = contact_pairs(task)
        x, u, tf = ca.SX.sym("x", self.n), ca.SX.sym("u", self.m), ca.SX.sym("tf")
        self.excess = ca.Function(
            "excess", [x, u, tf], [settle_excess(task, self.pairs, Knot.new(task, x, u, tf))]
        )

    def split(self, z):
        """X (knots × n), U (knots × m) and t_f of z (symbols or numbers)."""
        k, n, m = self.knots, self.n, self.m
        if isinstance(z, np.ndarray):
            return z[: k * n].reshape(k, n), z[k * n : k * (n + m)].reshape(k, m), z[-1]
        return ca.reshape(z[: k * n], n, k).T, ca.reshape(z[k * n : k * (n + m)], m, k).T, z[-1]

    def rates(self, states, controls):
        """G = dx/dζ = (ṽ, ã, u) per knot (rows)."""
        parts = [states[:, self.m :], controls]
        return np.hstack(parts) if isinstance(states, np.ndarray) else ca.horzcat(*parts)

    def cost(self, z):
        """J = t_f + μ (t_f/2) Σ_k w_k Σ_j (u_kj/s)²."""
        _, controls, tf = self.split(z)
        energy = ca.sum1(ca.DM(self.grid.quadrature) * ca.sum2((controls / self.task.travel) ** 2))
        return tf + 0.5 * self.task.mu * tf * energy

    def nlp(self):
        """The NLP for nlpsol ({x, f, g}) and the bounds of g."""
        z = ca.SX.sym("z", self.size)
        states, controls, tf = self.split(z)
        defects = (
            ca.DM(self.grid.differentiation) @ states - self.rates(states, controls)
        ) / self.task.travel
        rows = [(ca.vec(defects.T), 0.0, 0.0)]
        for k in range(self.knots):
            knot = Knot.new(self.task, states[k, :].T, controls[k, :].T, tf)
            rows.extend(nlp_constraints(self.task, self.pairs, knot))
        g = ca.vertcat(*(r[0] for r in rows))
        lbg = np.concatenate([np.full(r[0].numel(), r[1]) for r in rows])
        ubg = np.concatenate([np.full(r[0].numel(), r[2]) for r in rows])
        return {"x": z, "f": self.cost(z), "g": g}, lbg, ubg

    def rest(self, q: np.ndarray) -> np.ndarray:
        """The state at rest at q."""
        return np.concatenate([q, np.zeros(2 * self.task.dof)])

    def variable_bounds(self):
        """lbx, ubx: the boundary conditions as fixed variables, t_f's range."""
        lbx, ubx = np.full(self.size, -np.inf), np.full(self.size, np.inf)
        last = (self.knots - 1) * self.n
        for first, state in [(0, self.rest(self.task.start)), (last, self.rest(self.task.goal))]:
            lbx[first : first + self.n] = ubx[first : first + self.n] = state
        lbx[-1], ubx[-1] = 1e-3, self.task.max_tf
        return lbx, ubx

    def straight_line(self) -> np.ndarray:
        """settle's start: the degree-7 rest-to-rest straight line over the
        guessed t_f, as ζ-scaled derivatives (t_f/2)^k q^(k) at the knots."""
        task, tf = self.task, self.task.initial_tf
        times = 0.5 * tf * (self.grid.nodes + 1.0)
        s = smoothstep7(times / tf)
        move = task.goal - task.start
        orders = [np.outer(s[k] / tf**k * (0.5 * tf) ** k, move) for k in range(4)]
        orders[0] += task.start
        states = np.hstack(orders[:3])
        return np.concatenate([states.ravel(), orders[3].ravel(), [tf]])

    def linear_violation(self, z: np.ndarray) -> float:
        """The largest collocation defect and boundary-condition error of z,
        per scale: settle projects a guess above 10⁻⁹ onto the constraints."""
        states, controls, _ = self.split(z)
        defects = (self.grid.differentiation @ states - self.rates(states, controls)) / self.task.travel
        ends = np.concatenate(
            [states[0] - self.rest(self.task.start), states[-1] - self.rest(self.task.goal)]
        )
        return float(max(np.abs(defects).max(), np.abs(ends).max() / self.task.travel))

    def worst_excess(self, states: np.ndarray, controls: np.ndarray, tf: float) -> float:
        """The largest path-constraint excess over the rows of states, controls."""
        return float(self.excess.map(len(states))(states.T, controls.T, tf).full().max())

    def violations(self, z: np.ndarray) -> dict:
        """The largest violations at the knots and between them, as settle's
        Report computes them (transcription.rs `violations`, `between_knots`)."""
        states, controls, tf = self.split(z)
        rates = self.grid.differentiation @ states
        at_knots = max(
            self.linear_violation(z),
            max(0.0, 1e-3 - tf) / 1e-3,
            max(0.0, tf - self.task.max_tf) / 1e-3,
            self.worst_excess(states, controls, tf),
        )
        zetas = (2.0 * np.arange(DENSE_SAMPLES) + 1.0) / DENSE_SAMPLES - 1.0
        lagrange = np.array([self.grid.lagrange(zeta) for zeta in zetas])
        x, u, xdot = lagrange @ states, lagrange @ controls, lagrange @ rates
        dynamics = np.abs(xdot - self.rates(x, u)).max() / self.task.travel
        between = max(dynamics, self.worst_excess(x, u, tf))
        return {"at_knots": at_knots, "between_knots": between, "max": max(at_knots, between)}


# --- The two solvers -------------------------------------------------------


def ipopt_report(log: str) -> tuple:
    """IPOPT's own "Total seconds in IPOPT" and iteration count from its log."""
    seconds = re.search(r"Total seconds in IPOPT\s*=\s*([0-9.eE+-]+)", log)
    iterations = re.search(r"Number of Iterations\.*:\s*(\d+)", log)
    return (
        float(seconds.group(1)) if seconds else None,
        int(iterations.group(1)) if iterations else None,
    )


def solve_casadi(task: Task) -> dict:
    """IPOPT on the transcription, best of REPETITIONS timed solver calls."""
    transcription = Transcription(task)
    guess = transcription.straight_line()
    defect = transcription.linear_violation(guess)
    if defect > 1e-9:
        raise ScenarioError(
            f"the straight line breaks the linear constraints by {defect:.1e}: settle would move it"
        )
    nlp, lbg, ubg = transcription.nlp()
    lbx, ubx = transcription.variable_bounds()
    options = {"print_time": False, "ipopt.print_level": 3, "ipopt.sb": "yes"}
    solver = ca.nlpsol("ipopt_on_settle", "ipopt", nlp, options)
    runs = []
    for _ in range(REPETITIONS):
        log = io.StringIO()
        with contextlib.redirect_stdout(log):
            start = time.perf_counter()
            result = solver(x0=guess, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            wall = time.perf_counter() - start
        runs.append((wall, result, solver.stats(), log.getvalue()))
    wall, result, stats, log = min(runs, key=lambda run: run[0])
    own_s, iterations = ipopt_report(log)
    z = np.array(result["x"]).ravel()
    return {
        "status": stats["return_status"],
        "tf_s": float(z[-1]),
        "iterations": iterations if iterations is not None else stats["iter_count"],
        "solve_time_s": wall,
        "solve_times_s": [run[0] for run in runs],
        "own_time_s": own_s,
        "function_time_s": sum(v for key, v in stats.items() if key.startswith("t_wall_nlp_")),
        "variables": transcription.size,
        "constraints": int(nlp["g"].numel()),
        "contact_pairs": len(transcription.pairs),
        "violation": transcription.violations(z),
    }


def solve_settle(binary: Path, scenario: Path) -> dict:
    """settle's planner, best of REPETITIONS runs of `scenario plan --json`."""
    if not binary.is_file():
        raise ScenarioError(f"no settle binary at {binary} (cargo build --release --bin scenario)")
    runs = []
    for _ in range(REPETITIONS):
        command = [str(binary), "plan", str(scenario), "--json"]
        done = subprocess.run(command, check=False, capture_output=True, text=True, cwd=REPO_ROOT)
        if done.returncode != 0:
            raise ScenarioError(f"{binary.name} plan failed: {done.stderr.strip()}")
        runs.append(json.loads(done.stdout))
    best = min(runs, key=lambda run: run["solve_time_s"])
    return {
        "status": best["status"],
        "tf_s": best["tf_s"],
        "iterations": best["iterations"],
        "solve_time_s": best["solve_time_s"],
        "solve_times_s": [run["solve_time_s"] for run in runs],
        "rounds": best["rounds"],
        "violation": {
            "at_knots": best["violation_at_knots"],
            "between_knots": best["violation_between_knots"],
            "max": best["max_violation"],
        },
    }


# --- Output -----------------------------------------------------------------


def summary(scenario: Path, settle: dict, casadi: dict) -> dict:
    """The JSON result."""
    ratio = casadi["solve_time_s"] / settle["solve_time_s"]
    return {
        "scenario": scenario.stem,
        "settle": settle,
        "casadi": casadi,
        "tf_relative_difference": (casadi["tf_s"] - settle["tf_s"]) / settle["tf_s"],
        "first_round_tf_relative_difference": (casadi["tf_s"] - settle["rounds"][0]["tf_s"])
        / settle["rounds"][0]["tf_s"],
        "ratio": ratio,
        "target": {
            "settle_max_s": SETTLE_TARGET_S,
            "met": settle["solve_time_s"] <= SETTLE_TARGET_S and ratio > 1.0,
        },
    }


def table_row(solver: str, run: dict, own_s: float | None, ratio: float) -> tuple:
    """One solver's cells of the table."""
    return (
        solver,
        run["status"],
        f"{run['tf_s']:.5f}",
        str(run["iterations"]),
        f"{run['solve_time_s']:.4f}",
        "—" if own_s is None else f"{own_s:.4f}",
        f"{run['violation']['max']:.2e}",
        f"{ratio:.2f}",
    )


def table(result: dict) -> str:
    """The result as a text table with its notes."""
    settle, casadi = result["settle"], result["casadi"]
    header = ("solver", "status", "t_f [s]", "iterations", "solve [s]", "own [s]", "violation", "ratio")
    rows = [
        header,
        table_row("settle (interior point)", settle, settle["solve_time_s"], 1.0),
        table_row("CasADi + IPOPT", casadi, casadi["own_time_s"], result["ratio"]),
    ]
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    met = "met" if result["target"]["met"] else "not met"
    lines += [
        "",
        (
            f"{result['scenario']}: the NLP has {casadi['variables']} variables and {casadi['constraints']}"
            f" constraints ({casadi['contact_pairs']} contact pairs per knot)"
        ),
        f"solve: best of {REPETITIONS}; settle's own solve_time_s, CasADi's the wall time of the solver call",
        (
            "own: the solver's own report of that run; IPOPT's \"Total seconds in IPOPT\", of which"
            f" {casadi['function_time_s']:.4f} s in CasADi's function evaluations"
        ),
        "violation: the largest at and between the knots, a fraction of each constraint's scale",
        "ratio: CasADi's solve time / settle's",
        (
            f"t_f: (CasADi − settle)/settle = {result['tf_relative_difference']:+.2e};"
            f" against settle's first round ({len(settle['rounds'])} in all, limits at the knots only,"
            " ended at an optimality error of 1e-5)"
            f" {result['first_round_tf_relative_difference']:+.2e}"
        ),
        f"target, settle ≤ {SETTLE_TARGET_S * 1e3:.0f} ms and faster than CasADi: {met}",
    ]
    return "\n".join(lines)


def main() -> int:
    """Solves the scenario with both solvers and prints the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario", default=str(DEFAULT_SCENARIO), help="scenario file or name (default: wafer case 1)"
    )
    parser.add_argument(
        "--scenario-bin", type=Path, default=DEFAULT_SCENARIO_BIN, help="settle's scenario binary"
    )
    parser.add_argument(
        "--ipopt-initial-tf", type=float, help="IPOPT's guessed t_f (s) instead of the scenario's initial_tf_s"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    try:
        scenario = resolve_scenario(args.scenario)
        task = read_task(scenario)
        if args.ipopt_initial_tf is not None:
            task = replace(task, initial_tf=args.ipopt_initial_tf)
        casadi = solve_casadi(task)
        settle = solve_settle(args.scenario_bin, scenario)
    except ScenarioError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    result = summary(scenario, settle, casadi)
    print(json.dumps(result) if args.json else table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
