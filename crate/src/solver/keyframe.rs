//! The initial guess of a character: a pose sequence interpolated between
//! the start and the goal, with the joint torques that hold each pose
//! against gravity.
//!
//! The PD guess ([`super::pd`]) rolls a feedback law out through the
//! dynamics, which needs every coordinate actuated; a floating root is not,
//! and an open-loop rollout of a lamp falls over. So this guess is not a
//! rollout: its states need not satisfy the dynamics, and a solver that
//! keeps states as variables (the SQP, by multiple shooting) starts from it
//! infeasibly, as Witkin & Kass (1988) start from a keyframed sketch. A
//! single-shooting solver keeps only its controls and rolls them out.
//!
//! The keyframes:
//! * q_t = q₀ + s_t (q_g − q₀) with s_t = t/N for the joints. A floating
//!   root that both stands and flies moves only in the air: a held point
//!   does not slide, so the ground the character covers it covers in
//!   flight, and its root's (x, y, φ₀) take s_t = (flight steps before t) /
//!   (all flight steps). A guess that slid the feet along the ground would
//!   drag them through whatever stands between start and goal (a hurdle),
//!   which a flight passes over. Otherwise (no flight, or no stance) the
//!   root too takes t/N;
//! * plus on a floating root's height, over each phase without contact
//!   from t₀ to t₁, the ballistic arc (g/2)(t − t₀)(t₁ − t) dt² of that
//!   flight's duration, times a lift k ≥ 1: the least of 1, 1.25, …, 4
//!   under which every body keeps the problem's margin from every
//!   obstacle through the flight (1 if none does, or without obstacles).
//!   A guess through a hurdle starts the solver on the wrong side of it;
//!   an arc above the ballistic one only adds to the defects the solver
//!   removes anyway;
//! * q̇_t the forward difference (q_{t+1} − q_t)/dt, and q̇_N from the goal;
//! * u_t the actuated part of h(q_t, 0): the torques that hold the pose if
//!   its root is held.

use super::method::Trajectory;
use crate::model::tree::character::Character;
use crate::model::tree::dynamics::bias;
use crate::model::tree::Root;
use crate::model::MAX_LINKS;
use crate::problem::Ocp;

/// The highest flight arc of the guess, in units of the ballistic one.
/// Past it an obstacle the arc does not clear is not one to hop over (a
/// ceiling, a wall), and the flight keeps the ballistic arc.
const MAX_LIFT: f64 = 4.0;

/// The keyframe guess of `ocp`'s character `c` (module doc).
pub fn keyframe_guess(ocp: &Ocp, c: &Character) -> Trajectory {
    let (nx, nu, nq, n) = (ocp.nx(), ocp.nu(), c.nq(), ocp.steps);
    let mut traj = Trajectory::zeros(nx, nu, n);
    let flights = flights(c);
    let flown: usize = flights.iter().map(|&(t0, t1)| t1 - t0).sum();
    // The root's coordinates (x, y, φ₀) of a floating root that both
    // stands and flies: the share of the flight steps done by state t.
    let root = (c.tree.root == Root::Floating && flown > 0 && flown < n).then_some(3);
    let pose = |t: usize, lift: &[f64], q: &mut [f64]| {
        let s = t as f64 / n as f64;
        let s_root = match root {
            Some(_) => {
                let done: usize = flights.iter().map(|&(t0, t1)| t.clamp(t0, t1) - t0).sum();
                done as f64 / flown as f64
            }
            None => s,
        };
        for i in 0..nq {
            let s = if i < root.unwrap_or(0) { s_root } else { s };
            q[i] = ocp.x0[i] + s * (ocp.goal[i] - ocp.x0[i]);
        }
        if c.tree.root == Root::Floating {
            for (&(t0, t1), k) in flights.iter().zip(lift) {
                if t0 <= t && t <= t1 {
                    let arc = (t - t0) as f64 * (t1 - t) as f64 * c.dt * c.dt;
                    q[1] += k * 0.5 * c.tree.gravity * arc;
                }
            }
        }
    };
    // Each flight's lift: the first of 1, 1.25, … MAX_LIFT under which
    // every body of every state of the flight keeps the margin from every
    // obstacle (the path rows after the ground rows).
    let mut lift = vec![1.0; flights.len()];
    if c.tree.root == Root::Floating && !ocp.obstacles.is_empty() {
        let nc = c.tree.contacts.len();
        let (mut x, mut g) = (vec![0.0; nx], vec![0.0; ocp.path_rows()]);
        let mut clear = |lift: &[f64], (t0, t1): (usize, usize)| {
            (t0..=t1).all(|t| {
                pose(t, lift, &mut x[..nq]);
                ocp.path_eval(t, &x, &mut g);
                g[nc..].iter().all(|&v| v >= 0.0)
            })
        };
        for j in 0..flights.len() {
            let mut trial = lift.clone();
            let mut k = 1.0;
            while k <= MAX_LIFT {
                trial[j] = k;
                if clear(&trial, flights[j]) {
                    lift[j] = k;
                    break;
                }
                k += 0.25;
            }
        }
    }
    for t in 0..=n {
        let x = &mut traj.xs[t * nx..(t + 1) * nx];
        pose(t, &lift, &mut x[..nq]);
    }
    for t in 0..=n {
        for i in 0..nq {
            traj.xs[t * nx + nq + i] = if t < n {
                (traj.xs[(t + 1) * nx + i] - traj.xs[t * nx + i]) / c.dt
            } else {
                ocp.goal[nq + i]
            };
        }
    }
    traj.xs[nq..nx].copy_from_slice(&ocp.x0[nq..nx]);
    let mut h = [0.0; MAX_LINKS];
    let zero = [0.0; MAX_LINKS];
    for t in 0..n {
        bias::<f64, MAX_LINKS>(
            &c.tree,
            &traj.xs[t * nx..t * nx + nq],
            &zero[..nq],
            &mut h[..nq],
        );
        let u = &mut traj.us[t * nu..(t + 1) * nu];
        u.copy_from_slice(&h[nq - nu..nq]);
        ocp.project_controls(u);
    }
    traj
}

/// The flights (t₀, t₁): the states that begin and end each run of steps
/// whose phase holds no point.
fn flights(c: &Character) -> Vec<(usize, usize)> {
    let s = &c.schedule;
    let mut out = Vec::new();
    let mut t = 0;
    while t < s.steps() {
        if s.active(t).is_empty() {
            let t0 = t;
            while t < s.steps() && s.active(t).is_empty() {
                t += 1;
            }
            out.push((t0, t));
        } else {
            t += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::obstacle::Obstacle;
    use crate::model::Plant;

    /// The least obstacle row (the rows after the ground rows) of the
    /// states `ts`.
    fn least_clearance(ocp: &Ocp, traj: &Trajectory, ts: std::ops::RangeInclusive<usize>) -> f64 {
        let Plant::Character(c) = &ocp.model else {
            unreachable!()
        };
        let mut g = vec![0.0; ocp.path_rows()];
        ts.map(|t| {
            ocp.path_eval(t, traj.x(t), &mut g);
            g[c.tree.contacts.len()..]
                .iter()
                .fold(f64::INFINITY, |m, &v| m.min(v))
        })
        .fold(f64::INFINITY, f64::min)
    }

    /// The hop's guess keeps the root still while the feet are held, and
    /// clears a box too tall for the ballistic arc by lifting the arc.
    #[test]
    fn the_guess_stands_still_on_the_ground_and_flies_over_obstacles() {
        let hop = crate::presets::preset("luxo_hop").unwrap();
        let ocp = hop.discretise().unwrap();
        let Plant::Character(c) = &ocp.model else {
            unreachable!()
        };
        let base = keyframe_guess(&ocp, c);
        let nx = ocp.nx();
        for t in (0..=40).chain(80..=120) {
            for i in 0..3 {
                let want = if t <= 40 { ocp.x0[i] } else { ocp.goal[i] };
                assert_eq!(base.xs[t * nx + i], want, "root coordinate {i} at {t}");
            }
        }
        // The ballistic apex of a 0.4 s flight, (g/2)(0.2 s)².
        let apex = 0.5 * 9.81 * 0.2 * 0.2;
        assert!((base.xs[60 * nx + 1] - apex).abs() < 1e-12);
        // A box 0.3 m tall midway: the ballistic arc passes the foot
        // through it, and the guess lifts the arc until it clears.
        let mut tall = hop.clone();
        tall.obstacles = vec![Obstacle::rect([0.3, 0.15], [0.02, 0.15])];
        tall.obstacle_margin = 0.005;
        let tall = tall.discretise().unwrap();
        assert!(least_clearance(&tall, &base, 40..=80) < 0.0);
        let guess = keyframe_guess(&tall, c);
        assert!(least_clearance(&tall, &guess, 40..=80) >= 0.0);
        let lift = guess.xs[60 * nx + 1] / apex;
        assert!(lift > 1.0 && lift <= MAX_LIFT, "lift {lift}");
        // Outside the flight only q̇_40, the difference into it, changes.
        for t in (0..40).chain(80..=120) {
            assert_eq!(
                guess.xs[t * nx..(t + 1) * nx],
                base.xs[t * nx..(t + 1) * nx]
            );
        }
    }
}
