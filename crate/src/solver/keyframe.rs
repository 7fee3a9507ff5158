//! The initial guess of a character: a pose sequence interpolated between
//! the start and the goal, with the joint torques that hold each pose
//! against gravity on the points its phase holds.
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
//!   under which, through the flight, every body keeps the problem's
//!   margin from every obstacle and every flying contact point keeps clear
//!   of the ground's blocks (1 if none does, or with neither).
//!   A guess through a hurdle starts the solver on the wrong side of it;
//!   an arc above the ballistic one only adds to the defects the solver
//!   removes anyway;
//! * q̇_t the forward difference (q_{t+1} − q_t)/dt, and q̇_N from the goal;
//! * u_t the torques that hold the pose still, M q̈ + h = S u + Jᵀ λ at
//!   q̇ = q̈ = 0, with the ground forces λ of the points step t's phase
//!   holds: [`holding_torques`]. In flight nothing holds the body, and u_t
//!   is the actuated part of h(q_t, 0), the torques that would hold the
//!   pose if its root were held (a leg hanging from a torso).
//!
//! The ground forces matter when the root is not what stands on the
//! ground. The lamp's and the hopper's root is a foot: its points do not
//! move with the joints (J_a = 0), so their torques are the root-held ones
//! either way. The biped's root is its torso: a root-held guess would give
//! its stance legs the torques of legs hanging from the hip, and they
//! would fold under the body's weight at every stance step of the guess.

use super::method::Trajectory;
use crate::model::tree::character::Character;
use crate::model::tree::contact::contact_dynamics;
use crate::model::tree::dynamics::bias;
use crate::model::tree::{schur, Root, Tree, MAX_ROWS};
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
    // every state of the flight keeps its path rows: the obstacle rows
    // and, with blocks on the ground, the flying points' ground rows.
    let mut lift = vec![1.0; flights.len()];
    if c.tree.root == Root::Floating && !(ocp.obstacles.is_empty() && c.ground.is_empty()) {
        let first = if c.ground.is_empty() {
            c.tree.contacts.len()
        } else {
            0
        };
        let (mut x, mut g) = (vec![0.0; nx], vec![0.0; ocp.path_rows()]);
        let mut clear = |lift: &[f64], (t0, t1): (usize, usize)| {
            (t0..=t1).all(|t| {
                pose(t, lift, &mut x[..nq]);
                ocp.path_eval(t, &x, &mut g);
                g[first..].iter().all(|&v| v >= 0.0)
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
    for t in 0..n {
        let q = &traj.xs[t * nx..t * nx + nq];
        let u = &mut traj.us[t * nu..(t + 1) * nu];
        holding_torques(&c.tree, q, c.schedule.active(t), u);
        ocp.project_controls(u);
    }
    traj
}

/// The joint torques u (`tree.nu()` entries) that hold pose q still with
/// the contact points `active` held: at q̇ = 0 the contact dynamics give
/// q̈(u) = a₀ + A u, affine in u (the forces are linear in u), and u is
/// the least-norm least-squares solution of A u = −a₀,
///
/// ```text
///     u = −A⁺ a₀ = −(AᵀA)⁺ Aᵀ a₀,
/// ```
///
/// with a₀ = q̈(0) and column i of A = q̈(e_i) − a₀, each from the very
/// contact dynamics the step integrates. When the pose balances over its
/// support, A u = −a₀ has solutions and u holds it exactly (q̈ = 0: the
/// held points' forces carry the rest); otherwise the residual is the
/// pose's tipping, which no torque can hold. Among the solutions the least
/// |u|: double support leaves the split of the weight between the feet
/// free. Without held points u is the actuated part of h(q, 0), the
/// torques that hold the pose if the root is held.
pub fn holding_torques(tree: &Tree, q: &[f64], active: &[usize], u: &mut [f64]) {
    let (nq, nu) = (tree.dof(), tree.nu());
    if active.is_empty() {
        let mut g = [0.0; MAX_LINKS];
        bias::<f64, MAX_LINKS>(tree, q, &[0.0; MAX_LINKS][..nq], &mut g[..nq]);
        u.copy_from_slice(&g[nq - nu..nq]);
        return;
    }
    let rest = [0.0; MAX_LINKS];
    let mut force = [0.0; MAX_ROWS];
    let mut qdd = |u: &[f64], out: &mut [f64]| {
        contact_dynamics::<f64, MAX_LINKS, MAX_ROWS>(
            tree,
            q,
            &rest[..nq],
            u,
            active,
            out,
            &mut force[..2 * active.len()],
        );
    };
    let mut a0 = [0.0; MAX_LINKS];
    qdd(&rest[..nu], &mut a0[..nq]);
    // Aᵀ by rows: row i is column i of A.
    let mut at = [[0.0; MAX_LINKS]; MAX_ROWS];
    let mut e = [0.0; MAX_LINKS];
    for (i, row) in at.iter_mut().enumerate().take(nu) {
        e[i] = 1.0;
        qdd(&e[..nu], &mut row[..nq]);
        e[i] = 0.0;
        for (v, b) in row[..nq].iter_mut().zip(&a0) {
            *v -= b;
        }
    }
    let mut r = [0.0; MAX_ROWS];
    for i in 0..nu {
        r[i] = -(0..nq).map(|m| at[i][m] * a0[m]).sum::<f64>();
    }
    pseudo_solve(nq, nu, &at, &r[..nu], u);
}

/// x = (A Aᵀ)⁺ r for the k × n matrix A given by its rows, by the pivoted
/// LDLᵀ pseudo-inverse of the contact dynamics (`model::tree::schur`), not
/// inlined so that its one f64 instance serves both.
#[inline(never)]
fn pseudo_solve(n: usize, k: usize, a: &[[f64; MAX_LINKS]; MAX_ROWS], r: &[f64], x: &mut [f64]) {
    let mut identity = [[0.0; MAX_LINKS]; MAX_LINKS];
    for (i, row) in identity.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let mut dq = [0.0; MAX_LINKS];
    schur::solve::<f64, MAX_LINKS, MAX_ROWS>(n, k, &identity, a, r, x, &mut dq[..n]);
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
    use crate::presets::preset;
    use crate::problem::Problem;

    fn start_and_tree(name: &str) -> (Vec<f64>, Tree) {
        let Problem { start, tree, .. } = preset(name).unwrap();
        let tree = tree.unwrap();
        (start[..tree.dof()].to_vec(), tree)
    }

    /// q̈ under u at rest with `active` held.
    fn acceleration(tree: &Tree, q: &[f64], u: &[f64], active: &[usize]) -> Vec<f64> {
        let nq = tree.dof();
        let mut qdd = vec![0.0; nq];
        let mut force = [0.0; MAX_ROWS];
        contact_dynamics::<f64, MAX_LINKS, MAX_ROWS>(
            tree,
            q,
            &vec![0.0; nq],
            u,
            active,
            &mut qdd,
            &mut force[..2 * active.len()],
        );
        qdd
    }

    /// Poses that balance over their support are held exactly: the biped
    /// on both feet (its hip midway, the legs mirror images), the hopper
    /// and the lamp on heel and toe. The biped's torques are not those of
    /// legs hanging from a held torso.
    #[test]
    fn balanced_poses_are_held_still() {
        for (name, points) in [
            ("biped_step", vec!["left foot", "right foot"]),
            ("hopper", vec!["heel", "toe"]),
            ("luxo_hop", vec!["heel", "toe"]),
        ] {
            let (q, tree) = start_and_tree(name);
            let active: Vec<usize> = points.iter().map(|p| tree.contact(p).unwrap()).collect();
            let mut u = vec![0.0; tree.nu()];
            holding_torques(&tree, &q, &active, &mut u);
            let qdd = acceleration(&tree, &q, &u, &active);
            let worst = qdd.iter().fold(0.0f64, |m, a| m.max(a.abs()));
            assert!(worst <= 1e-9, "{name}: q̈ = {qdd:?} under {u:?}");
            let mut hanging = vec![0.0; tree.nu()];
            holding_torques(&tree, &q, &[], &mut hanging);
            let apart = u
                .iter()
                .zip(&hanging)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            // Points on the root do not move with the joints (J_a = 0), so
            // the joints carry the same held or not; a torso-rooted leg
            // carries the body's weight only when its foot is held.
            if active.iter().all(|&c| tree.contacts[c].body == 0) {
                assert!(apart <= 1e-12, "{name}: {u:?} against {hanging:?}");
            } else {
                assert!(apart > 0.1, "{name}: {u:?} against {hanging:?}");
            }
        }
    }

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
