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
//! A character's rows keep its contact points off the ground while they
//! fly, one per contact point c: g_c(x_t) = y_c(q_t) ≥ 0. The row is live
//! at step t when the schedule holds c neither during step t nor during
//! step t − 1: a held point stays on the ground by the contact dynamics,
//! and ends its last held step there, so a row on it would only repeat the
//! dynamics (and make its multiplier ambiguous). A row that is not live
//! reads 1 with zero derivatives, so every step keeps the same row count.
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
use crate::model::obstacle::link_clearances;
use crate::model::tree::character::Character;
use crate::model::tree::kinematics::contact_position;
use crate::model::tree::MAX_CONTACTS;
use crate::model::{Plant, MAX_LINKS};
use crate::numeric::maxima::{max_nan, positive_part};
use nalgebra::DMatrix;

/// Most rows of one step: every link against every obstacle (an arm), or
/// every contact point (a character).
pub const MAX_PATH_ROWS: usize = {
    let arm = MAX_LINKS * super::MAX_OBSTACLES;
    if arm > MAX_CONTACTS {
        arm
    } else {
        MAX_CONTACTS
    }
};

type D1 = Dual<f64, 1>;
/// Derivatives in the four coordinates of a segment's ends.
type D4 = Dual<f64, 4>;
/// First derivatives in every joint angle, each carrying one second
/// derivative.
type Nested = Dual<D1, MAX_LINKS>;

impl Ocp {
    /// Rows of g per step: an arm's n · (number of obstacles), a
    /// character's one per contact point.
    pub fn path_rows(&self) -> usize {
        match &self.model {
            Plant::Chain(d) => d.n() * self.obstacles.len(),
            Plant::Character(c) => c.tree.contacts.len(),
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
            Plant::Character(c) => ground_rows(c, t, &x[..c.nq()], &mut out[..p]),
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
            Plant::Character(c) => return ground_jacobian(c, t, x, out, jac),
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
            Plant::Character(c) => ground_rows(c, t, &q[..n], out),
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

    /// Refuses a start pose, and (`goal_fixed`: every angle of x_N is
    /// prescribed) a goal pose, that comes closer to an obstacle than the
    /// margin: no trajectory through them keeps every step clear.
    pub(super) fn check_clear(&self, goal_fixed: bool) -> Result<(), ProblemError> {
        let p = self.path_rows();
        let mut g = [0.0; MAX_PATH_ROWS];
        let poses: &[(&'static str, &[f64])] = if goal_fixed {
            &[("start", &self.x0), ("goal", &self.goal)]
        } else {
            &[("start", &self.x0)]
        };
        if self.model.chain().is_none() {
            // A character's start is checked against its schedule.
            return Ok(());
        }
        for &(pose, x) in poses {
            self.path_eval(0, x, &mut g);
            for (r, &v) in g[..p].iter().enumerate() {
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

/// Whether contact point c's ground row is live at step t (module doc).
fn live(c: &Character, t: usize, point: usize) -> bool {
    let s = &c.schedule;
    let held = |k: usize| k < s.steps() && s.active(k).contains(&point);
    t >= 1 && !held(t) && !held(t - 1)
}

/// A character's rows at step t: each contact point's height where live,
/// 1 elsewhere.
fn ground_rows<T: Real>(c: &Character, t: usize, q: &[T], out: &mut [T]) {
    for (k, g) in out.iter_mut().enumerate() {
        *g = if live(c, t, k) {
            contact_position(&c.tree, q, k)[1]
        } else {
            T::cst(1.0)
        };
    }
}

/// [`ground_rows`] and their Jacobian (row-major, nx columns) by duals over q.
fn ground_jacobian(c: &Character, t: usize, x: &[f64], out: &mut [f64], jac: &mut [f64]) {
    type Dq = Dual<f64, MAX_LINKS>;
    let (nq, p) = (c.nq(), c.tree.contacts.len());
    let mut q = [Dq::constant(0.0); MAX_LINKS];
    for i in 0..nq {
        q[i] = Dq::var(x[i], i);
    }
    let mut g = [Dq::constant(0.0); MAX_CONTACTS];
    ground_rows(c, t, &q[..nq], &mut g[..p]);
    for r in 0..p {
        out[r] = g[r].re;
        let row = &mut jac[r * 2 * nq..(r + 1) * 2 * nq];
        row.fill(0.0);
        row[..nq].copy_from_slice(&g[r].eps[..nq]);
    }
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
