//! How far a trajectory is from feasible, by kind of constraint: the
//! pieces whose maximum every solver reports as its one `violation`, so
//! that a plot can show which constraints an iterate still breaks. Each is
//! a max-abs over the steps (an inequality's excess (−g)₊), NaN if any
//! value it reads is, and computed from the trajectory alone: the defects
//! through the model's own step, the rows through the problem's functions.

use super::Ocp;
use crate::model::{Plant, MAX_STATE};
use crate::numeric::maxima::{max_nan, positive_part};

/// The largest violation of each kind of constraint along a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violations {
    /// max |x_{t+1} − F(x_t, u_t)|: the dynamics defects.
    pub dynamics: f64,
    /// The terminal condition's and the via-points' residuals.
    pub terminal: f64,
    /// The excess of any torque over its limit.
    pub torque: f64,
    /// A character's held-point force rows: f_n ≥ 0 and the friction cone.
    pub contact: f64,
    /// A character's flying contact points below the ground.
    pub ground: f64,
    /// Any body's (or link's) entry into an obstacle's margin.
    pub obstacles: f64,
}

impl Violations {
    /// The values in the order dynamics, terminal, torque, contact, ground,
    /// obstacles (the page's `VIOLATION_KINDS`).
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.dynamics,
            self.terminal,
            self.torque,
            self.contact,
            self.ground,
            self.obstacles,
        ]
    }
}

impl Ocp {
    /// Each kind's violation along the states `xs` ((N + 1) · n_x) and
    /// controls `us` (N · n_u).
    pub fn violations(&self, xs: &[f64], us: &[f64]) -> Violations {
        let (nx, nu) = (self.nx(), self.nu());
        let mut next = [0.0; MAX_STATE];
        let mut dynamics: f64 = 0.0;
        for t in 0..self.steps {
            let x = &xs[t * nx..(t + 1) * nx];
            self.model
                .step(t, x, &us[t * nu..(t + 1) * nu], &mut next[..nx]);
            for (a, b) in next[..nx].iter().zip(&xs[(t + 1) * nx..(t + 2) * nx]) {
                dynamics = max_nan(dynamics, (a - b).abs());
            }
        }
        // A character's first rows are its contact points' ground rows
        // (path.rs), one per point; the rest are obstacle rows.
        let ground_rows = match &self.model {
            Plant::Character(c) => c.tree.contacts.len(),
            Plant::Chain(_) => 0,
        };
        let (mut ground, mut obstacles): (f64, f64) = (0.0, 0.0);
        self.each_path_step(xs, |_, g: &[f64]| {
            for (r, &v) in g.iter().enumerate() {
                let excess = positive_part(-v);
                if r < ground_rows {
                    ground = max_nan(ground, excess);
                } else {
                    obstacles = max_nan(obstacles, excess);
                }
            }
        });
        Violations {
            dynamics,
            terminal: self.constraint_violation(xs),
            torque: self.bound_violation(us),
            contact: self.stage_violation(xs, us),
            ground,
            obstacles,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::presets::catalogue;
    use crate::solver::{Session, Settings, SolverKind};

    /// On every preset after three SQP iterations, the kinds' maximum is
    /// the violation the solver reports (which the SQP measures itself),
    /// each kind is where it belongs (no contact, ground or torque
    /// violation where the problem has none of those rows), and a defect
    /// put into one step shows up as a dynamics violation of its size.
    #[test]
    fn the_kinds_make_up_the_solvers_violation_and_each_sits_in_its_kind() {
        for p in catalogue() {
            let ocp = p.problem.discretise().unwrap();
            let mut s = Session::new(ocp.clone(), SolverKind::Sqp, &Settings::default());
            for _ in 0..3 {
                s.step();
            }
            let traj = s.method().trajectory().clone();
            let v = ocp.violations(&traj.xs, &traj.us);
            let worst = v.to_array().into_iter().fold(0.0, f64::max);
            let reported = s.summary().violation;
            assert!(
                (worst - reported).abs() <= 1e-12 * (1.0 + reported),
                "{}: kinds {v:?}, reported {reported}",
                p.name
            );
            if ocp.stage_rows() == 0 {
                assert_eq!(v.contact, 0.0, "{}", p.name);
            }
            if ocp.path_rows() == 0 {
                assert_eq!((v.ground, v.obstacles), (0.0, 0.0), "{}", p.name);
            }
            if ocp.umax.is_none() {
                assert_eq!(v.torque, 0.0, "{}", p.name);
            }
            let mut xs = traj.xs.clone();
            let nx = ocp.nx();
            xs[5 * nx] += 0.25;
            let w = ocp.violations(&xs, &traj.us);
            assert!(w.dynamics >= 0.25 - v.dynamics - 1e-12, "{}: {w:?}", p.name);
            let mut nan = traj.xs.clone();
            nan[5 * nx] = f64::NAN;
            assert!(
                ocp.violations(&nan, &traj.us).dynamics.is_nan(),
                "{}",
                p.name
            );
        }
    }
}
