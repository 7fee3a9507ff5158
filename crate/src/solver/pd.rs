//! The computed-torque PD initial guess (report §III.b and Appendix B):
//!
//! ```text
//!     u_t = C(q_t, q̇_t) + G(q_t) + M(q_t) [K_p (q_d − q_t) + K_v (q̇_d − q̇_t)]
//! ```
//!
//! i.e. inverse dynamics of the desired acceleration, rolled out with the
//! problem's integrator. With q̇_d = 0 this is the report's
//! −K_v q̇_t. The report's §III.b writes M⁻¹ in front of the bracket and its
//! Appendix B writes M: M is right, since the bracket is an acceleration and
//! M maps accelerations to torques (with M⁻¹ the units do not even agree).
//! Under torque limits each u_t is clamped into the box before the step.
//!
//! The law needs every coordinate actuated: a character gets the keyframe
//! guess ([`super::keyframe`]) from every function here instead.

use super::keyframe::keyframe_guess;
use super::method::Trajectory;
use crate::error::ProblemError;
use crate::model::dynamics::inverse_dynamics;
use crate::model::Plant;
use crate::model::MAX_LINKS;
use crate::problem::{Ocp, PdGains};

/// Rolls the PD law out from x₀ over N steps.
pub fn pd_guess(ocp: &Ocp, gains: PdGains) -> Trajectory {
    pd_tracking(ocp, gains, |_| &ocp.goal)
}

/// The same law tracking a time-varying target state `target(t)` = [q_d; q̇_d].
pub fn pd_tracking<'a>(
    ocp: &'a Ocp,
    gains: PdGains,
    target: impl Fn(usize) -> &'a [f64],
) -> Trajectory {
    pd_perturbed(ocp, gains, target, |_, _| 0.0)
}

/// [`pd_tracking`] with `extra(t, i)` added to the desired acceleration of
/// joint i at step t: a torque perturbation M·extra that the feedback keeps
/// bounded, where added to the torques open loop it would grow with the
/// chain's instability.
pub fn pd_perturbed<'a>(
    ocp: &'a Ocp,
    gains: PdGains,
    target: impl Fn(usize) -> &'a [f64],
    extra: impl Fn(usize, usize) -> f64,
) -> Trajectory {
    let d = match &ocp.model {
        Plant::Chain(d) => d,
        Plant::Character(c) => return keyframe_guess(ocp, c),
    };
    let (nx, nu, n, chain) = (ocp.nx(), ocp.nu(), d.n(), &d.chain);
    let mut traj = Trajectory::zeros(nx, nu, ocp.steps);
    traj.xs[..nx].copy_from_slice(&ocp.x0);
    let mut qdd = [0.0; MAX_LINKS];
    for t in 0..ocp.steps {
        let (q, qd) = {
            let x = traj.x(t);
            (x[..n].to_vec(), x[n..].to_vec())
        };
        let goal = target(t);
        for i in 0..n {
            qdd[i] = gains.kp * (goal[i] - q[i]) + gains.kv * (goal[n + i] - qd[i]) + extra(t, i);
        }
        let u = &mut traj.us[t * nu..(t + 1) * nu];
        inverse_dynamics::<_, { crate::model::MAX_LINKS }>(
            chain,
            &q,
            &qd,
            &qdd[..n],
            chain.gravity,
            u,
        );
        ocp.project_controls(u);
        let (done, rest) = traj.xs.split_at_mut((t + 1) * nx);
        ocp.model.step(
            t,
            &done[t * nx..],
            &traj.us[t * nu..(t + 1) * nu],
            &mut rest[..nx],
        );
    }
    traj
}

/// Refuses a guess that is not finite, naming the first torque, state or
/// J that is not: gains far too high (K_p = 1e300) overflow the rollout,
/// and no figure computed from it (J, the terminal error) would mean
/// anything.
pub fn check_guess(ocp: &Ocp, g: &Trajectory) -> Result<(), ProblemError> {
    let first = |v: &[f64], row: usize, name: &str| {
        v.iter()
            .position(|x| !x.is_finite())
            .map(|k| (format!("{name}[{k}]"), v[k], k / row))
    };
    let bad = first(&g.us, g.nu.max(1), "us")
        .or_else(|| first(&g.xs, g.nx.max(1), "xs"))
        .or_else(|| {
            let j = ocp.cost(&g.xs, &g.us);
            (!j.is_finite()).then(|| ("J".to_string(), j, ocp.steps))
        });
    match bad {
        None => Ok(()),
        Some((what, value, step)) => Err(ProblemError::GuessNotFinite { what, value, step }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::preset;

    #[test]
    fn an_overflowing_guess_is_refused_naming_the_first_value() {
        let mut p = preset("seed").unwrap();
        let ocp = p.discretise().unwrap();
        check_guess(&ocp, &pd_guess(&ocp, ocp.pd)).unwrap();
        p.pd.kp = 1e300;
        let ocp = p.discretise().unwrap();
        let e = check_guess(&ocp, &pd_guess(&ocp, ocp.pd)).unwrap_err();
        assert_eq!(e.field(), "pd");
        assert!(
            matches!(&e, ProblemError::GuessNotFinite { what, .. } if what.starts_with("us[")),
            "{e}"
        );
        // Finite torques whose squares overflow: J is named.
        let mut g = pd_guess(&preset("seed").unwrap().discretise().unwrap(), ocp.pd);
        g.us.fill(1e200);
        g.xs.fill(0.0);
        let e = check_guess(&ocp, &g).unwrap_err();
        assert!(
            matches!(&e, ProblemError::GuessNotFinite { what, .. } if what == "J"),
            "{e}"
        );
    }

    #[test]
    fn pd_guess_reaches_near_goal_on_seed() {
        let ocp = preset("seed").unwrap().discretise().unwrap();
        let g = pd_guess(&ocp, ocp.pd);
        // Critically damped error after T = 2 s at ω = 5: (1 + ωT) e^{−ωT} ≈ 5e−4 of
        // the initial error; explicit Euler changes this only slightly.
        let err = ocp.terminal_error(&g.xs);
        assert!(err < 0.01, "terminal error {err}");
        assert!(err > 1e-6, "PD is not exact: {err}");
        // Computed torque makes the joint error follow ë = −K_p e − K_v ė
        // exactly, so after one Euler step q̇ = dt·K_p·(q_d − q₀).
        let n = 2;
        let x1 = g.x(1);
        for i in 0..n {
            let expect = ocp.dt() * 25.0 * (ocp.goal[i] - ocp.x0[i]);
            assert!((x1[n + i] - expect).abs() < 1e-12);
        }
    }

    #[test]
    fn pd_guess_respects_torque_limits() {
        let ocp = preset("seed_limited").unwrap().discretise().unwrap();
        let g = pd_guess(&ocp, ocp.pd);
        assert!(g.max_torque() <= 15.0);
        assert_eq!(ocp.bound_violation(&g.us), 0.0);
    }
}
