//! Path constraints: inequalities g_t(x_t) ≥ 0 on the state at every step
//! t = 1 … N (x_0 is given, and checked once when the problem is made).
//!
//! An arm's rows are the clearances of every link from every obstacle less
//! the margin, link-major (row i·K + k is link i against obstacle k):
//!
//! ```text
//!     g_ik(x) = d_k(segment_i(q)) − margin ≥ 0
//! ```
//!
//! with d_k the signed clearance of [`crate::model::obstacle`] (Witkin &
//! Kass 1988 keep their lamp clear of the hurdle the same way).
//!
//! A character's first rows keep its contact points off the ground while
//! they fly, one per contact point c: g_c(x_t) = d(p_c(q_t)) ≥ 0, d the
//! point's clearance from the floor y = 0 and the ground's blocks
//! ([`crate::model::ground::clearance`]; y_c on a flat floor). The row is
//! live at step t when the schedule holds c neither during step t nor
//! during step t − 1: a held point stays on the ground by the contact
//! dynamics, and ends its last held step there, so a row on it would only
//! repeat the dynamics (and make its multiplier ambiguous). A row that is
//! not live reads 1 with zero derivatives, so every step keeps the same row
//! count. After them come the obstacle rows, body-major as an arm's: row
//! C + i·K + k (C contact points) is body i's segment, from its joint o_i
//! to its far end o_i + l_i e_i, against obstacle k, less the margin, live
//! at every step (a body's extent along its axis is its length, and
//! [`crate::model::tree`] puts its joint and far end on that axis; a point
//! hung across a parent's axis is a joint of the child, not part of the
//! parent's segment).
//!
//! Every
//! solver and the KKT check see the rows through the functions here: their
//! count, values, Jacobian and multiplier-weighted Hessian. The derivatives
//! are forward-mode dual numbers through the very function that gives the
//! values, one seed per joint angle (second order: a dual number nested in
//! another, one column of the Hessian per pass); obstacle.rs says why they
//! are exact where the nearest point of a segment is unique.

use super::Ocp;
use crate::diff::{Dual, Real};
use crate::error::ProblemError;
use crate::model::dynamics::joint_positions;
use crate::model::ground;
use crate::model::obstacle::link_clearances;
use crate::model::tree::character::Character;
use crate::model::tree::kinematics::Frames;
use crate::model::tree::{MAX_BODIES, MAX_CONTACTS};
use crate::model::{Plant, MAX_LINKS};
use crate::numeric::maxima::{max_nan, positive_part};
use nalgebra::DMatrix;

/// Most rows of one step: an arm's every link against every obstacle, or a
/// character's every contact point and then every body against every
/// obstacle. A character has at most [`MAX_LINKS`] bodies (its coordinates
/// are bounded so, and each body adds one), so the character's bound is the
/// larger.
pub const MAX_PATH_ROWS: usize = MAX_CONTACTS + MAX_LINKS * super::MAX_OBSTACLES;

type D1 = Dual<f64, 1>;
/// Derivatives in the four coordinates of a segment's ends.
type D4 = Dual<f64, 4>;
/// First derivatives in every joint angle, each carrying one second
/// derivative.
type Nested = Dual<D1, MAX_LINKS>;

impl Ocp {
    /// Rows of g per step: an arm's n · (number of obstacles), a
    /// character's one per contact point and (number of bodies) · (number
    /// of obstacles).
    pub fn path_rows(&self) -> usize {
        match &self.model {
            Plant::Chain(d) => d.n() * self.obstacles.len(),
            Plant::Character(c) => c.tree.contacts.len() + c.tree.n() * self.obstacles.len(),
        }
    }

    /// g_t(x) into `out` (length [`path_rows`](Self::path_rows)).
    pub fn path_eval(&self, t: usize, x: &[f64], out: &mut [f64]) {
        let p = self.path_rows();
        match &self.model {
            Plant::Chain(d) => {
                let n = d.n();
                link_clearances(&d.chain, &x[..n], &self.obstacles, &mut out[..p]);
                for g in &mut out[..p] {
                    *g -= self.margin;
                }
            }
            Plant::Character(c) => self.character_rows(c, t, &x[..c.nq()], &mut out[..p]),
        }
    }

    /// g_t(x) into `out` and ∂g_t/∂x into `jac`, row-major: row r is
    /// `jac[r·nx .. (r+1)·nx]`, zero in the q̇ columns.
    ///
    /// For an arm by the chain rule through the segment's ends: ∂d/∂a and
    /// ∂d/∂b from duals over the four end coordinates, and ∂p_j/∂q_m =
    /// R(p_j − p_m) for the joint positions (m < j, R the quarter turn; zero
    /// otherwise), since q_m turns everything beyond joint m about it. For a
    /// character by duals over q through the rows' values.
    pub fn path_jacobian(&self, t: usize, x: &[f64], out: &mut [f64], jac: &mut [f64]) {
        let chain = match &self.model {
            Plant::Chain(d) => &d.chain,
            Plant::Character(c) => return self.character_jacobian(c, t, x, out, jac),
        };
        let (n, k) = (chain.n(), self.obstacles.len());
        let mut p = [[0.0; 2]; MAX_LINKS + 1];
        joint_positions(chain, &x[..n], &mut p);
        for i in 0..n {
            let ends = [
                D4::var(p[i][0], 0),
                D4::var(p[i][1], 1),
                D4::var(p[i + 1][0], 2),
                D4::var(p[i + 1][1], 3),
            ];
            for (o, obstacle) in self.obstacles.iter().enumerate() {
                let d = obstacle.clearance([ends[0], ends[1]], [ends[2], ends[3]]);
                let r = i * k + o;
                out[r] = d.re - self.margin;
                let row = &mut jac[r * 2 * n..(r + 1) * 2 * n];
                row.fill(0.0);
                for (m, v) in row[..=i].iter_mut().enumerate() {
                    // R(a − p_m) for the near end (zero at m = i), R(b − p_m)
                    // for the far one, R(x, y) = (−y, x).
                    for (e, end) in [(0, i), (2, i + 1)] {
                        let (dx, dy) = (p[end][0] - p[m][0], p[end][1] - p[m][1]);
                        *v += d.eps[e] * -dy + d.eps[e + 1] * dx;
                    }
                }
            }
        }
    }

    /// Σ_r w_r ∇²g_t,r(x), written into the top-left nx × nx of `h`.
    pub fn path_weighted_hessian(&self, t: usize, x: &[f64], w: &[f64], h: &mut DMatrix<f64>) {
        let (n, p) = (self.model.nq(), self.path_rows());
        for c in 0..2 * n {
            for r in 0..2 * n {
                h[(r, c)] = 0.0;
            }
        }
        let mut g = [Nested::constant(D1::constant(0.0)); MAX_PATH_ROWS];
        for j in 0..n {
            self.nested_rows(t, x, j, &mut g[..p]);
            for i in 0..n {
                let mut s = 0.0;
                for r in 0..p {
                    s += w[r] * g[r].eps[i].eps[0];
                }
                h[(i, j)] = s;
            }
        }
    }

    /// The rows in nested duals: the outer directions seeded with every
    /// coordinate of q, the inner one with coordinate `inner`.
    fn nested_rows(&self, t: usize, x: &[f64], inner: usize, out: &mut [Nested]) {
        let n = self.model.nq();
        let mut q = [Nested::constant(D1::constant(0.0)); MAX_LINKS];
        Nested::hessian_column(&x[..n], inner, &mut q);
        match &self.model {
            Plant::Chain(d) => link_clearances(&d.chain, &q[..n], &self.obstacles, out),
            Plant::Character(c) => self.character_rows(c, t, &q[..n], out),
        }
    }

    /// max over t = 1 … N and every row of (−g)₊: how far a trajectory
    /// enters the margin. NaN if any state is.
    pub fn path_violation(&self, xs: &[f64]) -> f64 {
        let mut worst: f64 = 0.0;
        self.each_path_step(xs, |_, g| {
            for &v in g {
                worst = max_nan(worst, positive_part(-v));
            }
        });
        worst
    }

    /// The least clearance, m, of any link or body from any obstacle over
    /// t = 1 … N of `xs` (negative inside one), without the margin: whether
    /// a motion the solver did not make, an engine's, clears the hurdle.
    /// `None` without obstacles; NaN if any state is.
    pub fn obstacle_clearance(&self, xs: &[f64]) -> Option<f64> {
        if self.obstacles.is_empty() {
            return None;
        }
        let rows = self.path_rows();
        let first = match &self.model {
            Plant::Chain(_) => 0,
            Plant::Character(c) => c.tree.contacts.len(),
        };
        let mut least = f64::INFINITY;
        self.each_path_step(xs, |_, g| {
            for &v in &g[first..rows] {
                least = if v.is_nan() || least.is_nan() {
                    f64::NAN
                } else {
                    least.min(v + self.margin)
                };
            }
        });
        Some(least)
    }

    /// `f(t, g(x_t))` for t = 1 … N of the states `xs` (flat, (N + 1) · 2n),
    /// nothing without path rows.
    pub fn each_path_step(&self, xs: &[f64], mut f: impl FnMut(usize, &[f64])) {
        let (nx, p) = (self.nx(), self.path_rows());
        if p == 0 {
            return;
        }
        let mut g = [0.0; MAX_PATH_ROWS];
        for t in 1..=self.steps {
            self.path_eval(t, &xs[t * nx..(t + 1) * nx], &mut g);
            f(t, &g[..p]);
        }
    }

    /// Refuses a start pose, and (`goal_fixed`: every coordinate of q_N is
    /// prescribed) a goal pose, where a link of an arm or a body of a
    /// character comes closer to an obstacle than the margin: no trajectory
    /// through them keeps every step clear.
    pub(super) fn check_clear(&self, goal_fixed: bool) -> Result<(), ProblemError> {
        let p = self.path_rows();
        let mut g = [0.0; MAX_PATH_ROWS];
        let poses: &[(&'static str, &[f64])] = if goal_fixed {
            &[("start", &self.x0), ("goal", &self.goal)]
        } else {
            &[("start", &self.x0)]
        };
        // A character's ground rows come first, and its start is checked
        // against its schedule; its obstacle rows follow, body-major.
        let first = match &self.model {
            Plant::Chain(_) => 0,
            Plant::Character(c) => c.tree.contacts.len(),
        };
        for &(pose, x) in poses {
            self.path_eval(0, x, &mut g);
            for (r, &v) in g[first..p].iter().enumerate() {
                if v < 0.0 {
                    let k = self.obstacles.len();
                    return Err(ProblemError::Blocked {
                        obstacle: r % k,
                        link: r / k,
                        pose,
                        clearance: v + self.margin,
                        margin: self.margin,
                    });
                }
            }
        }
        Ok(())
    }
}

impl Ocp {
    /// A character's rows at step t (module doc): each contact point's
    /// clearance from the ground where live, 1 elsewhere, then every body's clearance from
    /// every obstacle less the margin. One pass of the frames gives both,
    /// in any scalar, so duals through it give exact derivatives.
    fn character_rows<T: Real>(&self, c: &Character, t: usize, q: &[T], out: &mut [T]) {
        let tree = &c.tree;
        let f = Frames::<T, MAX_BODIES>::new(tree, q);
        let nc = tree.contacts.len();
        for (k, (g, point)) in out.iter_mut().zip(&tree.contacts).enumerate() {
            *g = if live(c, t, k) {
                ground::clearance(&c.ground, f.point(point.body, point.along, point.across))
            } else {
                T::cst(1.0)
            };
        }
        let k = self.obstacles.len();
        for (i, body) in tree.bodies.iter().enumerate() {
            let (a, b) = (f.origin[i], f.point(i, body.length, 0.0));
            for (o, obstacle) in self.obstacles.iter().enumerate() {
                out[nc + i * k + o] = obstacle.clearance(a, b) + (-self.margin);
            }
        }
    }

    /// [`Self::character_rows`] and their Jacobian (row-major, nx columns)
    /// by duals over q.
    fn character_jacobian(
        &self,
        c: &Character,
        t: usize,
        x: &[f64],
        out: &mut [f64],
        jac: &mut [f64],
    ) {
        type Dq = Dual<f64, MAX_LINKS>;
        let (nq, p) = (c.nq(), self.path_rows());
        let mut q = [Dq::constant(0.0); MAX_LINKS];
        for i in 0..nq {
            q[i] = Dq::var(x[i], i);
        }
        let mut g = [Dq::constant(0.0); MAX_PATH_ROWS];
        self.character_rows(c, t, &q[..nq], &mut g[..p]);
        for r in 0..p {
            out[r] = g[r].re;
            let row = &mut jac[r * 2 * nq..(r + 1) * 2 * nq];
            row.fill(0.0);
            row[..nq].copy_from_slice(&g[r].eps[..nq]);
        }
    }
}

/// Whether contact point c's ground row is live at step t (module doc).
fn live(c: &Character, t: usize, point: usize) -> bool {
    let s = &c.schedule;
    let held = |k: usize| k < s.steps() && s.active(k).contains(&point);
    t >= 1 && !held(t) && !held(t - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::obstacle::Obstacle;

    fn ocp() -> Ocp {
        let mut p = crate::presets::preset("seed").unwrap();
        p.obstacles = vec![
            Obstacle::circle([1.0, 1.2], 0.3),
            Obstacle::rect([-1.3, 0.3], [0.2, 0.2]),
        ];
        p.obstacle_margin = 0.05;
        p.discretise().unwrap()
    }

    /// The Jacobian and the weighted Hessian against central differences of
    /// the values, at poses where every nearest point is unique.
    #[test]
    fn derivatives_match_central_differences() {
        let ocp = ocp();
        let (nx, p) = (ocp.nx(), ocp.path_rows());
        assert_eq!(p, 4);
        let w = [0.7, -1.3, 2.1, 0.4];
        for x in [
            [0.6, 0.4, 0.0, 0.0],
            [1.9, -0.8, 0.3, -0.2],
            [2.4, 0.9, 0.0, 0.0],
        ] {
            let (mut g, mut jac) = ([0.0; 4], [0.0; 16]);
            ocp.path_jacobian(1, &x, &mut g, &mut jac);
            let mut h = DMatrix::zeros(nx, nx);
            ocp.path_weighted_hessian(1, &x, &w, &mut h);
            let eps = 1e-6;
            for i in 0..nx {
                let (mut xp, mut xm) = (x, x);
                xp[i] += eps;
                xm[i] -= eps;
                let (mut gp, mut gm) = ([0.0; 4], [0.0; 4]);
                let (mut jp, mut jm) = ([0.0; 16], [0.0; 16]);
                ocp.path_jacobian(1, &xp, &mut gp, &mut jp);
                ocp.path_jacobian(1, &xm, &mut gm, &mut jm);
                for r in 0..p {
                    let fd = (gp[r] - gm[r]) / (2.0 * eps);
                    assert!(
                        (jac[r * nx + i] - fd).abs() < 1e-7,
                        "x {x:?} row {r} col {i}"
                    );
                }
                for j in 0..nx {
                    let fd: f64 = (0..p)
                        .map(|r| w[r] * (jp[r * nx + j] - jm[r * nx + j]) / (2.0 * eps))
                        .sum();
                    assert!((h[(j, i)] - fd).abs() < 1e-6, "x {x:?} H[{j},{i}]");
                }
            }
        }
    }

    /// A start or a goal inside an obstacle's margin is refused, naming the
    /// obstacle; moving the obstacle away makes the same problem valid.
    #[test]
    fn blocked_start_and_goal_are_errors() {
        let mut p = crate::presets::preset("seed").unwrap();
        // seed starts along +x: (1, 0) is the elbow.
        p.obstacles = vec![
            Obstacle::circle([3.0, 3.0], 0.1),
            Obstacle::circle([1.0, 0.05], 0.1),
        ];
        let e = p.discretise().unwrap_err();
        assert_eq!(e.field(), "obstacles[1]");
        assert!(e.to_string().contains("start"), "{e}");
        p.obstacles[1].centre = [1.0, 0.5];
        assert!(p.discretise().is_ok());
        p.obstacle_margin = 0.5;
        assert_eq!(p.discretise().unwrap_err().field(), "obstacles[1]");
        p.obstacle_margin = -0.1;
        assert_eq!(p.discretise().unwrap_err().field(), "obstacle_margin");
        p.obstacle_margin = 0.0;
        p.obstacles[0].size[0] = f64::NAN;
        assert_eq!(p.discretise().unwrap_err().field(), "obstacles[0].size[0]");
        // The goal's elbow, at 3π/4: (cos, sin)(3π/4) · 1.
        let mut p = crate::presets::preset("seed").unwrap();
        let elbow = [
            (0.75 * std::f64::consts::PI).cos(),
            (0.75 * std::f64::consts::PI).sin(),
        ];
        p.obstacles = vec![Obstacle::circle(elbow, 0.05)];
        let e = p.discretise().unwrap_err();
        assert!(e.to_string().contains("goal"), "{e}");
        p.free_terminal = vec![0, 1];
        assert!(p.discretise().is_ok(), "a free goal pose is not refused");
    }

    /// A character's problem on `tree` in flight throughout (every ground
    /// row live from t = 1), started far from `obstacles`.
    fn character_ocp(tree: crate::model::tree::Tree, obstacles: Vec<Obstacle>) -> Ocp {
        let nq = tree.dof();
        let mut p = crate::presets::preset("luxo_hop").unwrap();
        let mut start = vec![0.0; 2 * nq];
        (start[0], start[1]) = (10.0, 1.0);
        p.goal = start.clone();
        p.start = start;
        p.tree = Some(tree);
        p.phases = vec![];
        p.free_terminal = vec![];
        p.obstacles = obstacles;
        p.obstacle_margin = 0.03;
        p.discretise().unwrap()
    }

    /// The largest errors of a character's path-row Jacobian and of its
    /// w-weighted Hessian at x against central differences (of the rows
    /// and of the Jacobian) into `worst`; neither depends on q̇.
    fn character_fd_errors(ocp: &Ocp, x: &[f64], w: &[f64], worst: &mut [f64; 2]) {
        let (nq, nx, p) = (ocp.model.nq(), ocp.nx(), ocp.path_rows());
        let (mut g, mut jac) = (vec![0.0; p], vec![0.0; p * nx]);
        ocp.path_jacobian(1, x, &mut g, &mut jac);
        let mut h = DMatrix::zeros(nx, nx);
        ocp.path_weighted_hessian(1, x, w, &mut h);
        let eps = 1e-6;
        for i in 0..nq {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[i] += eps;
            xm[i] -= eps;
            let (mut gp, mut gm) = (vec![0.0; p], vec![0.0; p]);
            let (mut jp, mut jm) = (vec![0.0; p * nx], vec![0.0; p * nx]);
            ocp.path_jacobian(1, &xp, &mut gp, &mut jp);
            ocp.path_jacobian(1, &xm, &mut gm, &mut jm);
            for r in 0..p {
                let fd = (gp[r] - gm[r]) / (2.0 * eps);
                worst[0] = worst[0].max((jac[r * nx + i] - fd).abs());
                assert_eq!(jac[r * nx + nq + i], 0.0, "no q̇ dependence");
            }
            for j in 0..nq {
                let fd: f64 = (0..p)
                    .map(|r| w[r] * (jp[r * nx + j] - jm[r * nx + j]) / (2.0 * eps))
                    .sum();
                worst[1] = worst[1].max((h[(j, i)] - fd).abs());
            }
        }
        for i in nq..nx {
            for j in 0..nx {
                assert_eq!(h[(i, j)], 0.0);
            }
        }
    }

    /// The lamp and the biped against a disc and a box: the rows' Jacobian
    /// and weighted Hessian against central differences, at random poses
    /// about the obstacles, with bodies clear of them, within the margin
    /// (negative rows) and inside the disc. Poses with a body inside the
    /// box are skipped: a segment across a box is deepest where two faces'
    /// depths are equal, a kink where the rows take one face's derivative
    /// (obstacle.rs), which no difference quotient reproduces.
    #[test]
    fn character_obstacle_rows_match_central_differences() {
        use crate::model::tree::fixtures::{biped, biped_pose, lamp, random_vec};
        use rand::{rngs::StdRng, SeedableRng};
        let obstacles = || {
            vec![
                Obstacle::circle([0.35, 0.3], 0.12),
                Obstacle::rect([0.1, 0.5], [0.15, 0.08]),
            ]
        };
        let mut rng = StdRng::seed_from_u64(17);
        let mut worst = [0.0f64; 2];
        let mut negative = 0;
        for (tree, centre) in [
            (lamp(), vec![0.0, 0.2, 0.4, 1.5, -1.0]),
            (biped(), biped_pose()),
        ] {
            let nc = tree.contacts.len();
            let ocp = character_ocp(tree, obstacles());
            let (nq, nx, p) = (ocp.model.nq(), ocp.nx(), ocp.path_rows());
            assert_eq!(p, nc + (nq - 2) * 2, "contacts, then bodies · obstacles");
            let mut tested = 0;
            while tested < 20 {
                let dq = random_vec(&mut rng, nq, 0.4);
                let mut x = vec![0.0; nx];
                for i in 0..nq {
                    x[i] = centre[i] + dq[i];
                }
                let w = random_vec(&mut rng, p, 2.0);
                let (mut g, mut jac) = (vec![0.0; p], vec![0.0; p * nx]);
                ocp.path_jacobian(1, &x, &mut g, &mut jac);
                let mut values = vec![0.0; p];
                ocp.path_eval(1, &x, &mut values);
                for (a, b) in g.iter().zip(&values) {
                    // The same function in duals and in f64, to rounding.
                    assert!((a - b).abs() <= 1e-15, "{a} against {b}");
                }
                // Rows nc + 2i (the disc) and nc + 2i + 1 (the box).
                if g[nc..].iter().skip(1).step_by(2).any(|&v| v < -ocp.margin) {
                    continue;
                }
                tested += 1;
                negative += g[nc..].iter().filter(|&&v| v < 0.0).count();
                character_fd_errors(&ocp, &x, &w, &mut worst);
            }
        }
        println!(
            "character obstacle rows: Jacobian {:.1e}, Hessian {:.1e}; {negative} negative rows",
            worst[0], worst[1]
        );
        assert!(negative > 0, "some poses put a body within the margin");
        assert!(worst[0] < 1e-7, "Jacobian {:e}", worst[0]);
        assert!(worst[1] < 1e-6, "Hessian {:e}", worst[1]);
    }

    /// The ground rows on a floor with two blocks, for the lamp and the
    /// biped: their Jacobian and weighted Hessian against central
    /// differences at random poses about the blocks, where a block's top,
    /// side or corner is what some point is nearest. Poses with a point
    /// inside the ground are skipped (the depth's kinks, as in the box).
    #[test]
    fn character_ground_rows_on_blocks_match_central_differences() {
        use crate::model::ground::Block;
        use crate::model::tree::fixtures::{biped, biped_pose, lamp, random_vec};
        use rand::{rngs::StdRng, SeedableRng};
        let mut rng = StdRng::seed_from_u64(29);
        let (mut worst, mut on_blocks) = ([0.0f64; 2], 0);
        for (tree, centre) in [
            (lamp(), vec![0.0, 0.12, 0.4, 1.5, -1.0]),
            (biped(), biped_pose()),
        ] {
            let nc = tree.contacts.len();
            let mut ocp = character_ocp(tree, vec![]);
            let blocks = vec![
                Block {
                    x: [-0.3, 0.05],
                    height: 0.1,
                },
                Block {
                    x: [0.05, 0.4],
                    height: 0.04,
                },
            ];
            if let Plant::Character(c) = &mut ocp.model {
                c.ground = blocks;
            }
            let Plant::Character(c) = &ocp.model else {
                unreachable!()
            };
            let (nq, nx) = (ocp.model.nq(), ocp.nx());
            let mut tested = 0;
            while tested < 20 {
                let dq = random_vec(&mut rng, nq, 0.3);
                let mut x = vec![0.0; nx];
                for i in 0..nq {
                    x[i] = centre[i] + dq[i];
                }
                let mut g = vec![0.0; nc];
                ocp.path_eval(1, &x, &mut g);
                if g.iter().any(|&v| v < 0.0) {
                    continue;
                }
                tested += 1;
                on_blocks += (0..nc)
                    .filter(|&k| {
                        let y =
                            crate::model::tree::kinematics::contact_position(&c.tree, &x[..nq], k)
                                [1];
                        g[k] < y
                    })
                    .count();
                let w = random_vec(&mut rng, nc, 2.0);
                character_fd_errors(&ocp, &x, &w, &mut worst);
            }
        }
        println!(
            "ground rows on blocks: Jacobian {:.1e}, Hessian {:.1e}; {on_blocks} rows nearest a block",
            worst[0], worst[1]
        );
        assert!(on_blocks > 0, "some point is nearest a block");
        assert!(worst[0] < 1e-7, "Jacobian {:e}", worst[0]);
        assert!(worst[1] < 1e-6, "Hessian {:e}", worst[1]);
    }

    /// The lamp's foot, lying inside a box, gives its row the depth of its
    /// middle below the box's top, negated, less the margin; a body far
    /// above the box a positive row; and the rows follow the ground rows.
    #[test]
    fn a_body_inside_a_box_gives_a_negative_row() {
        use crate::model::tree::fixtures::lamp;
        // The foot (0.4 m) from (0, 0) along +x, inside [−0.1, 0.5] × [−0.1, 0.1].
        let ocp = character_ocp(lamp(), vec![Obstacle::rect([0.2, 0.0], [0.3, 0.1])]);
        let (nx, p) = (ocp.nx(), ocp.path_rows());
        assert_eq!(p, 2 + 3);
        let mut x = vec![0.0; nx];
        // Leg and arm straight up from the foot's middle (0.2, 0).
        x[3] = std::f64::consts::FRAC_PI_2;
        let mut g = vec![0.0; p];
        ocp.path_eval(1, &x, &mut g);
        assert_eq!(&g[..2], &[0.0, 0.0], "heel and toe on the ground");
        assert!((g[2] - (-0.1 - ocp.margin)).abs() < 1e-12, "foot {}", g[2]);
        // The leg rises from (0.2, 0) through the box's top at y = 0.1.
        assert!((g[3] - (-0.1 - ocp.margin)).abs() < 1e-9, "leg {}", g[3]);
        // The arm starts 0.5 m up: 0.4 m above the box.
        assert!((g[4] - (0.4 - ocp.margin)).abs() < 1e-12, "arm {}", g[4]);
        let mut xs = vec![0.0; (ocp.steps + 1) * nx];
        xs[..nx].copy_from_slice(&ocp.x0);
        for t in 1..=ocp.steps {
            xs[t * nx..(t + 1) * nx].copy_from_slice(&ocp.x0);
        }
        assert_eq!(ocp.path_violation(&xs), 0.0);
        xs[5 * nx..6 * nx].copy_from_slice(&x);
        assert!((ocp.path_violation(&xs) - (0.1 + ocp.margin)).abs() < 1e-9);
        // A start inside the box is refused, naming the obstacle.
        let mut q = ocp.x0.clone();
        q[..nx / 2].copy_from_slice(&x[..nx / 2]);
        q[1] = 0.05;
        let mut bad = crate::presets::preset("luxo_hop").unwrap();
        bad.tree = Some(lamp());
        bad.phases = vec![];
        bad.free_terminal = vec![];
        bad.start = q;
        bad.goal = ocp.goal.clone();
        bad.obstacles = ocp.obstacles.clone();
        let e = bad.discretise().unwrap_err();
        assert_eq!(e.field(), "obstacles[0]", "{e}");
        assert!(e.to_string().contains("start"), "{e}");
    }

    #[test]
    fn violation_is_the_deepest_entry_and_propagates_nan() {
        let ocp = ocp();
        let nx = ocp.nx();
        let mut xs = vec![0.0; (ocp.steps + 1) * nx];
        assert_eq!(ocp.path_violation(&xs), 0.0);
        // Step 3 points the first link at the circle's centre (1, 1.2).
        xs[3 * nx] = 1.2f64.atan2(1.0);
        let v = ocp.path_violation(&xs);
        assert!(v > 0.3, "{v}");
        xs[7 * nx + 1] = f64::NAN;
        assert!(ocp.path_violation(&xs).is_nan());
    }
}
