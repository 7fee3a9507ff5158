//! Contact phases: which contact points touch the ground at each step, and
//! the discrete step x_{t+1} = F_t(x_t, u_t) they make of a tree's dynamics.
//!
//! A schedule lists phases in order, each a number of steps and the named
//! contact points that stay on the ground during them: Witkin & Kass's
//! lamp (1988) stands on heel and toe, flies, and stands again; Crocoddyl's
//! contact sequences are the same (Mastalli et al., ICRA 2020). Over a step
//! of a phase its points are held by the rigid contact dynamics
//! ([`super::contact`]); at the first step of a phase, if points touch down
//! that the phase before did not hold, every point of the new phase takes
//! the plastic impact ([`super::impact`]) first:
//!
//! ```text
//!     x_{t+1} = F_t(x_t, u_t) = Φ_dt(I_t(x_t), u_t),
//! ```
//!
//! I_t the impact map at a touchdown step and the identity elsewhere, Φ_dt
//! one step of the integrator over q̈ from the contact dynamics of the
//! phase's points. So F_t keeps the state-space form every solver works
//! with, and its derivatives follow by dual numbers through both maps.
//! Lift-off needs no map: the points are simply no longer held.
//!
//! The step holds accelerations, not positions. A point held on a body
//! that cannot turn (a flat foot on heel and toe) stays exactly; a point a
//! body pivots about drifts by the scheme's global error: O(dt) for both
//! Euler schemes, whose position update misses the point's centripetal
//! term, and O(dt⁴) for RK4 (centimetres over 0.4 s of a fast pivot at
//! dt = 0.01 s with Euler; the tests measure it). A solver that needs the
//! points on the ground holds their positions as path constraints.

use super::contact::contact_dynamics;
use super::impact::impact;
use super::kinematics::contact_position;
use super::{Tree, MAX_ROWS};
use crate::model::ground::Block;
use crate::model::Integrator;
use crate::numeric::real::Real;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One phase of a schedule: `steps` steps during which the named contact
/// points touch the ground (none: flight).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Phase {
    pub name: String,
    pub steps: usize,
    #[serde(default)]
    pub contacts: Vec<String>,
}

/// A schedule that does not fit its tree, its step count or its start;
/// `field` paths are those of a problem's `phases`.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
pub enum ScheduleError {
    #[error("a schedule needs at least one phase")]
    Empty,
    #[error("phase {phase} has no steps")]
    NoSteps { phase: usize },
    #[error("the phases add up to {sum} steps, the problem has N = {steps}")]
    Sum { sum: usize, steps: usize },
    #[error("phase {phase}: no contact point is named '{name}' (the tree's: {known})")]
    Unknown {
        phase: usize,
        contact: usize,
        name: String,
        known: String,
    },
    #[error("phase {phase} names contact '{name}' twice")]
    Twice {
        phase: usize,
        contact: usize,
        name: String,
    },
    #[error(
        "the start has contact '{name}' on the ground ({y:.3e} m above it), but the first phase holds no point"
    )]
    StartsInFlight { name: String, y: f64 },
    #[error("the first phase holds contact '{name}', which the start has {y:.3e} m above the ground, off it")]
    StartsOffGround {
        contact: usize,
        name: String,
        y: f64,
    },
}

impl ScheduleError {
    /// The path of the offending field: `phases`, `phases[1].steps`,
    /// `phases[0].contacts[2]`.
    pub fn field(&self) -> String {
        match self {
            ScheduleError::Empty | ScheduleError::Sum { .. } => "phases".into(),
            ScheduleError::NoSteps { phase } => format!("phases[{phase}].steps"),
            ScheduleError::Unknown { phase, contact, .. }
            | ScheduleError::Twice { phase, contact, .. } => {
                format!("phases[{phase}].contacts[{contact}]")
            }
            ScheduleError::StartsInFlight { .. } => "phases[0].contacts".into(),
            ScheduleError::StartsOffGround { contact, .. } => {
                format!("phases[0].contacts[{contact}]")
            }
        }
    }
}

/// A contact point counts as on the ground at the start if its height is
/// within this of y = 0, m: start poses are written to a few digits.
pub const GROUND_TOLERANCE: f64 = 1e-9;

/// A phase resolved against its tree: where it starts, its points (indices
/// into `tree.contacts`), and whether points touch down at its first step.
#[derive(Clone, Debug, PartialEq)]
struct Resolved {
    name: String,
    first: usize,
    steps: usize,
    active: Vec<usize>,
    touchdown: bool,
}

/// The phase of every step of a problem of N steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    phases: Vec<Resolved>,
    steps: usize,
}

impl Schedule {
    /// `phases` over `steps` steps of `tree`: each phase at least one step,
    /// together exactly `steps`, naming each of the tree's points at most once.
    pub fn new(tree: &Tree, phases: &[Phase], steps: usize) -> Result<Schedule, ScheduleError> {
        if phases.is_empty() {
            return Err(ScheduleError::Empty);
        }
        let mut out: Vec<Resolved> = Vec::with_capacity(phases.len());
        let mut first = 0;
        for (k, p) in phases.iter().enumerate() {
            if p.steps == 0 {
                return Err(ScheduleError::NoSteps { phase: k });
            }
            let mut active = Vec::with_capacity(p.contacts.len());
            for (j, name) in p.contacts.iter().enumerate() {
                let c = tree.contact(name).ok_or_else(|| ScheduleError::Unknown {
                    phase: k,
                    contact: j,
                    name: name.clone(),
                    known: tree
                        .contacts
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
                if active.contains(&c) {
                    return Err(ScheduleError::Twice {
                        phase: k,
                        contact: j,
                        name: name.clone(),
                    });
                }
                active.push(c);
            }
            let touchdown = match out.last() {
                Some(before) => active.iter().any(|c| !before.active.contains(c)),
                None => false,
            };
            out.push(Resolved {
                name: p.name.clone(),
                first,
                steps: p.steps,
                active,
                touchdown,
            });
            first += p.steps;
        }
        if first != steps {
            return Err(ScheduleError::Sum { sum: first, steps });
        }
        Ok(Schedule { phases: out, steps })
    }

    /// One phase, `all`, holding no point: the schedule of a problem without one.
    pub fn free(steps: usize) -> Schedule {
        Schedule {
            phases: vec![Resolved {
                name: "all".into(),
                first: 0,
                steps,
                active: Vec::new(),
                touchdown: false,
            }],
            steps,
        }
    }

    /// Refuses a start pose `q` that the first phase does not fit: a point
    /// on the ground (the floor or the top of a block of `ground`) while the
    /// first phase holds none, or a held point off it. The errors give a
    /// point's height above the surface under it.
    pub fn check_start(
        &self,
        tree: &Tree,
        q: &[f64],
        ground: &[Block],
    ) -> Result<(), ScheduleError> {
        let height = |c: usize| {
            let p = contact_position(tree, q, c);
            p[1] - crate::model::ground::height(ground, p[0])
        };
        let first = &self.phases[0];
        if first.active.is_empty() {
            if let Some((c, y)) = (0..tree.contacts.len())
                .map(|c| (c, height(c)))
                .find(|&(_, y)| y.abs() <= GROUND_TOLERANCE)
            {
                return Err(ScheduleError::StartsInFlight {
                    name: tree.contacts[c].name.clone(),
                    y,
                });
            }
        }
        for (j, &c) in first.active.iter().enumerate() {
            let y = height(c);
            if y.abs() > GROUND_TOLERANCE {
                return Err(ScheduleError::StartsOffGround {
                    contact: j,
                    name: tree.contacts[c].name.clone(),
                    y,
                });
            }
        }
        Ok(())
    }

    /// Each phase's name and step count, in order.
    pub fn spans(&self) -> impl Iterator<Item = (&str, usize)> {
        self.phases.iter().map(|p| (p.name.as_str(), p.steps))
    }

    /// N, the steps the schedule covers.
    pub fn steps(&self) -> usize {
        self.steps
    }

    fn at(&self, t: usize) -> &Resolved {
        assert!(
            t < self.steps,
            "step {t} is beyond the schedule's {}",
            self.steps
        );
        let k = self.phases.partition_point(|p| p.first <= t) - 1;
        &self.phases[k]
    }

    /// The name of step t's phase.
    pub fn name(&self, t: usize) -> &str {
        &self.at(t).name
    }

    /// The contact points held during step t.
    pub fn active(&self, t: usize) -> &[usize] {
        &self.at(t).active
    }

    /// Whether points touch down at the start of step t (the first step of
    /// a phase that holds a point the phase before did not).
    pub fn touchdown(&self, t: usize) -> bool {
        let p = self.at(t);
        p.touchdown && p.first == t
    }
}

/// q̈ of `tree` at (q, q̇) under u with the points `active` held.
fn acceleration<T: Real, const L: usize>(
    tree: &Tree,
    q: &[T],
    qd: &[T],
    u: &[T],
    active: &[usize],
    qdd: &mut [T],
) {
    let mut force = [T::zero(); MAX_ROWS];
    contact_dynamics::<T, L, MAX_ROWS>(tree, q, qd, u, active, qdd, &mut force[..2 * active.len()]);
}

/// x_{t+1} = F_t(x, u) (see the module doc) into `out`; x = [q; q̇] has
/// 2 · dof entries and `L` ≥ dof, `S` ≥ 2 · dof size the scratch.
#[allow(clippy::too_many_arguments)]
pub fn step<T: Real, const L: usize, const S: usize>(
    tree: &Tree,
    schedule: &Schedule,
    t: usize,
    integrator: Integrator,
    dt: f64,
    x: &[T],
    u: &[T],
    out: &mut [T],
) {
    let nq = tree.dof();
    let nx = 2 * nq;
    let active = schedule.active(t);
    let mut x0 = [T::zero(); S];
    x0[..nx].copy_from_slice(&x[..nx]);
    if schedule.touchdown(t) {
        let mut qd = [T::zero(); L];
        let mut impulse = [T::zero(); MAX_ROWS];
        impact::<T, L, MAX_ROWS>(
            tree,
            &x[..nq],
            &x[nq..nx],
            active,
            &mut qd[..nq],
            &mut impulse[..2 * active.len()],
        );
        x0[nq..nx].copy_from_slice(&qd[..nq]);
    }
    integrator.advance::<T, S>(dt, &x0[..nx], &mut out[..nx], |x, k| {
        k[..nq].copy_from_slice(&x[nq..nx]);
        acceleration::<T, L>(tree, &x[..nq], &x[nq..nx], u, active, &mut k[nq..nx]);
    });
}

#[cfg(test)]
mod tests {
    use super::super::energy::kinetic_energy;
    use super::super::fixtures::{biped, biped_pose, derivative_error, lamp};
    use super::super::kinematics::contact_velocity;
    use super::super::MAX_DOF;
    use super::*;
    use crate::numeric::dual::Dual;

    fn phase(name: &str, steps: usize, contacts: &[&str]) -> Phase {
        Phase {
            name: name.into(),
            steps,
            contacts: contacts.iter().map(|c| c.to_string()).collect(),
        }
    }

    /// The lamp's hop: stance on heel and toe, flight, stance.
    fn hop(steps: [usize; 3]) -> Vec<Phase> {
        vec![
            phase("stance", steps[0], &["heel", "toe"]),
            phase("flight", steps[1], &[]),
            phase("landing", steps[2], &["toe", "heel"]),
        ]
    }

    /// The lamp standing: foot flat on the ground from (0.1, 0) along +x.
    fn standing() -> Vec<f64> {
        vec![0.1, 0.0, 0.0, 1.4, -1.1]
    }

    #[test]
    fn a_schedule_finds_each_steps_phase_and_its_touchdown() {
        let l = lamp();
        let s = Schedule::new(&l, &hop([10, 5, 7]), 22).unwrap();
        assert_eq!(s.steps(), 22);
        assert_eq!(
            (
                s.name(0),
                s.name(9),
                s.name(10),
                s.name(14),
                s.name(15),
                s.name(21)
            ),
            ("stance", "stance", "flight", "flight", "landing", "landing")
        );
        assert_eq!(s.active(3), &[0, 1]);
        assert!(s.active(12).is_empty());
        assert_eq!(s.active(20), &[1, 0]);
        let touchdowns: Vec<usize> = (0..22).filter(|&t| s.touchdown(t)).collect();
        assert_eq!(
            touchdowns,
            [15],
            "only the landing's first step is a touchdown (lift-off is none)"
        );
        // A phase that keeps the points it had is no touchdown; one that adds a point is.
        let s = Schedule::new(
            &l,
            &[
                phase("a", 2, &["heel", "toe"]),
                phase("b", 2, &["heel"]),
                phase("c", 2, &["heel", "toe"]),
            ],
            6,
        )
        .unwrap();
        assert_eq!((0..6).filter(|&t| s.touchdown(t)).collect::<Vec<_>>(), [4]);
        let free = Schedule::free(7);
        assert!((0..7)
            .all(|t| free.name(t) == "all" && free.active(t).is_empty() && !free.touchdown(t)));
    }

    #[test]
    fn schedule_errors_name_their_field() {
        let l = lamp();
        let err = |phases: Vec<Phase>, steps: usize| Schedule::new(&l, &phases, steps).unwrap_err();
        assert_eq!(err(vec![], 10).field(), "phases");
        assert_eq!(err(hop([10, 0, 5]), 15).field(), "phases[1].steps");
        let sum = err(hop([10, 5, 5]), 21);
        assert_eq!(
            (sum.field(), sum.to_string()),
            (
                "phases".into(),
                "the phases add up to 20 steps, the problem has N = 21".into()
            )
        );
        let unknown = err(vec![phase("stance", 4, &["heel", "nose"])], 4);
        assert_eq!(unknown.field(), "phases[0].contacts[1]");
        assert!(
            unknown.to_string().contains("(the tree's: heel, toe)"),
            "{unknown}"
        );
        assert_eq!(
            err(vec![phase("stance", 4, &["toe", "toe"])], 4).field(),
            "phases[0].contacts[1]"
        );
        // The start must fit the first phase.
        let s = Schedule::new(&l, &hop([10, 5, 5]), 20).unwrap();
        assert_eq!(s.check_start(&l, &standing(), &[]), Ok(()));
        let mut lifted = standing();
        lifted[2] = 0.3; // the toe comes off the ground
        assert_eq!(
            s.check_start(&l, &lifted, &[]).unwrap_err().field(),
            "phases[0].contacts[1]"
        );
        let flying = Schedule::new(&l, &[phase("flight", 20, &[])], 20).unwrap();
        let e = flying.check_start(&l, &standing(), &[]).unwrap_err();
        assert_eq!(e.field(), "phases[0].contacts");
        assert!(e.to_string().contains("'heel'"), "{e}");
        lifted[1] = 0.5;
        assert_eq!(flying.check_start(&l, &lifted, &[]), Ok(()));
    }

    /// Runs `phases` from `x0` under the constant torque `u`; returns every state.
    fn run(
        tree: &Tree,
        phases: &[Phase],
        integrator: Integrator,
        dt: f64,
        x0: &[f64],
        u: &[f64],
    ) -> Vec<Vec<f64>> {
        let steps = phases.iter().map(|p| p.steps).sum();
        let s = Schedule::new(tree, phases, steps).unwrap();
        let mut xs = vec![x0.to_vec()];
        for t in 0..steps {
            let mut next = vec![0.0; x0.len()];
            step::<f64, MAX_DOF, { 2 * MAX_DOF }>(
                tree, &s, t, integrator, dt, &xs[t], u, &mut next,
            );
            xs.push(next);
        }
        xs
    }

    /// Held points stay put as far as the scheme integrates q̈. Heel and
    /// toe together hold the foot (four rows on its three coordinates):
    /// under torques that would tip it, it does not move at all. The toe
    /// alone lets the foot pivot, and then the toe drifts by the scheme's
    /// global error over the 0.4 s: first order for both Euler schemes
    /// (halving dt = 0.01 s halves it), fourth for RK4 (halving dt = 5 ms
    /// divides it by about 16), while the heel swings and a free foot moves by decimetres.
    #[test]
    fn held_points_stay_on_the_ground_to_the_schemes_order() {
        let l = lamp();
        let x0 = [standing(), vec![0.0; 5]].concat();
        let u = [6.0, -4.0];
        let drift = |integrator: Integrator, dt: f64, contacts: &[&str], c: usize| {
            let steps = (0.4 / dt).round() as usize;
            let xs = run(&l, &[phase("p", steps, contacts)], integrator, dt, &x0, &u);
            let (a, b) = (
                contact_position(&l, &x0[..5], c),
                contact_position(&l, &xs[steps][..5], c),
            );
            (a[0] - b[0]).hypot(a[1] - b[1])
        };
        for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            let flat = drift(integrator, 0.01, &["heel", "toe"], 0).max(drift(
                integrator,
                0.01,
                &["heel", "toe"],
                1,
            ));
            // RK4 reaches its asymptotic order at smaller steps.
            let h = if integrator == Integrator::Rk4 {
                0.005
            } else {
                0.01
            };
            let (coarse, fine) = (
                drift(integrator, h, &["toe"], 1),
                drift(integrator, h / 2.0, &["toe"], 1),
            );
            let pivot = drift(integrator, 0.005, &["toe"], 0);
            let free = drift(integrator, 0.005, &[], 0);
            println!("{integrator:?}: flat foot {flat:.1e} m; toe alone {coarse:.2e} m (dt = {h}), {fine:.2e} m (dt = {}), ratio {:.2}; the heel swings {pivot:.3} m; free heel {free:.3} m", h / 2.0, coarse / fine);
            assert!(flat < 1e-12, "{flat}");
            assert!(free > 0.01 && pivot > 0.01, "{free} {pivot}");
            // The Euler schemes' position drift is first order in all, RK4's fourth.
            let order = match integrator {
                Integrator::Rk4 => 12.0..20.0,
                _ => 1.6..2.4,
            };
            assert!(
                order.contains(&(coarse / fine)),
                "{integrator:?}: {coarse} / {fine}, outside {order:?}"
            );
        }
    }

    /// The lamp thrown onto the ground, landing on heel and toe: at the
    /// touchdown step the impact stops both points, so after the step their
    /// velocity is O(dt) of the fall's; the impact loses kinetic energy and
    /// gains none; and without the landing phase the points keep falling.
    #[test]
    fn a_touchdown_stops_the_points_and_gains_no_energy() {
        let l = lamp();
        // Foot flat 4 mm above the ground, falling at 2 m/s and drifting
        // forward: one step of flight (dt = 2 ms) brings it to the ground.
        let x0 = [
            vec![0.1, 0.004, 0.0, 1.4, -1.1],
            vec![0.5, -2.0, 0.0, 0.3, -0.2],
        ]
        .concat();
        let dt = 0.002;
        let phases = [
            phase("flight", 1, &[]),
            phase("landing", 20, &["heel", "toe"]),
        ];
        let xs = run(&l, &phases, Integrator::SemiImplicit, dt, &x0, &[0.0, 0.0]);
        let speed = |x: &[f64], c: usize| {
            let v = contact_velocity(&l, &x[..5], &x[5..], c);
            v[0].hypot(v[1])
        };
        let before = speed(&xs[1], 0).max(speed(&xs[1], 1));
        let after = speed(&xs[2], 0).max(speed(&xs[2], 1));
        println!(
            "touchdown: point speed {before:.3} m/s before, {after:.2e} m/s after the landing step"
        );
        assert!(before > 1.5 && after < 0.05 * before, "{before} → {after}");
        // The impact alone: its kinetic energy does not grow.
        let mut qd_plus = [0.0; 5];
        let mut impulse = [0.0; 4];
        impact::<f64, MAX_DOF, MAX_ROWS>(
            &l,
            &xs[1][..5],
            &xs[1][5..],
            &[0, 1],
            &mut qd_plus,
            &mut impulse,
        );
        let (t_minus, t_plus) = (
            kinetic_energy(&l, &xs[1][..5], &xs[1][5..]),
            kinetic_energy(&l, &xs[1][..5], &qd_plus),
        );
        assert!(
            t_plus <= t_minus && t_plus < 0.9 * t_minus,
            "{t_minus} → {t_plus}"
        );
        // Twenty steps of stance later the foot is where it landed, 4e-5 m
        // low (the step of flight overshoots by g·dt²).
        for c in 0..2 {
            let landed = contact_position(&l, &xs[2][..5], c);
            let later = contact_position(&l, &xs[21][..5], c);
            assert!(landed[1].abs() < 1e-4, "{landed:?}");
            let moved = (later[0] - landed[0]).hypot(later[1] - landed[1]);
            assert!(moved < 1e-12, "{landed:?} → {later:?}");
        }
        let falling = run(
            &l,
            &[phase("flight", 21, &[])],
            Integrator::SemiImplicit,
            dt,
            &x0,
            &[0.0, 0.0],
        );
        assert!(contact_position(&l, &falling[21][..5], 0)[1] < -0.05);
    }

    /// F_t's derivatives by dual numbers match central differences at a
    /// stance step and at a touchdown step (impact then stance), on the
    /// lamp and on the biped standing on one foot, for every scheme.
    #[test]
    fn step_derivatives_match_central_differences() {
        fn check<const K: usize>(
            tree: &Tree,
            phases: &[Phase],
            t: usize,
            integrator: Integrator,
            x: &[f64],
            u: &[f64],
        ) -> f64 {
            let steps = phases.iter().map(|p| p.steps).sum();
            let s = Schedule::new(tree, phases, steps).unwrap();
            let nx = x.len();
            let eval = |z: &[f64]| {
                let mut out = vec![0.0; nx];
                step::<f64, MAX_DOF, { 2 * MAX_DOF }>(
                    tree,
                    &s,
                    t,
                    integrator,
                    0.01,
                    &z[..nx],
                    &z[nx..],
                    &mut out,
                );
                out
            };
            let z: Vec<f64> = [x, u].concat();
            assert_eq!(z.len(), K);
            let zd: Vec<Dual<f64, K>> = z
                .iter()
                .enumerate()
                .map(|(i, &v)| Dual::var(v, i))
                .collect();
            let mut out = [Dual::<f64, K>::constant(0.0); 2 * MAX_DOF];
            step::<_, MAX_DOF, { 2 * MAX_DOF }>(
                tree,
                &s,
                t,
                integrator,
                0.01,
                &zd[..nx],
                &zd[nx..],
                &mut out[..nx],
            );
            let ad: Vec<Vec<f64>> = out[..nx].iter().map(|d| d.eps.to_vec()).collect();
            derivative_error(&eval, &z, &ad)
        }
        let l = lamp();
        let moving = [standing(), vec![0.2, -0.5, 0.1, 1.5, -2.0]].concat();
        let b = biped();
        let bx = [biped_pose(), vec![0.5, -0.3, 1.0, 2.0, -3.0, 1.5, 2.5]].concat();
        for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            let stance = check::<12>(&l, &hop([3, 2, 2]), 1, integrator, &moving, &[3.0, -2.0]);
            let touchdown = check::<12>(&l, &hop([3, 2, 2]), 5, integrator, &moving, &[3.0, -2.0]);
            let one_foot = check::<18>(
                &b,
                &[phase("air", 1, &[]), phase("right", 2, &["right foot"])],
                1,
                integrator,
                &bx,
                &[5.0, -3.0, 2.0, 1.0],
            );
            println!("{integrator:?}: F_t AD vs FD, relative: stance {stance:.1e}, touchdown {touchdown:.1e}, biped on one foot {one_foot:.1e}");
            for e in [stance, touchdown, one_foot] {
                assert!(e < 1e-6, "{e:e}");
            }
        }
    }
}
