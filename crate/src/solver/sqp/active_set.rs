//! The torque box in the QP: a primal-dual active-set loop around the
//! Riccati solve (Hintermüller, Ito & Kunisch 2002, "The primal-dual active
//! set strategy as a semismooth Newton method"; Bergounioux, Ito & Kunisch
//! 1999).
//!
//! With the bounds lb ≤ u_t + δu_t ≤ ub and a working set W of components
//! fixed at a bound (δu_i = bound_i − u_i), the Riccati recursion solves the
//! equality-constrained QP with the free components only (riccati.rs). The
//! KKT conditions of the box are, with g_i = ∂ℒ_QP/∂δu_i (without bound
//! multipliers): g_i ≤ 0 at an upper bound, g_i ≥ 0 at a lower one, free
//! components strictly inside. Each pass
//! * adds every free component that the step carries beyond a bound, and
//! * releases every fixed component whose g_i has the wrong sign;
//!
//! it stops when W is unchanged, which is then the exact QP solution. The
//! loop is the semismooth Newton method on the complementarity conditions:
//! locally superlinear, and here warm-started from the previous SQP
//! iteration's set, so it usually needs one or two Riccati solves. If it has
//! not settled after `max_qp_iterations`, the last step is kept but
//! shortened to stay in the box (α_max ≤ 1), which still decreases the merit
//! (it solves a QP with a larger working set).
//!
//! Inside each solve, a stage that is not convex raises the regularisation δ
//! (see the SQP module doc).

use super::riccati::{LqError, LqProblem, Riccati};
use super::SqpSettings;
use crate::problem::Ocp;
use crate::solver::kkt::ACTIVE_TOL;
use crate::solver::method::Status;

/// Components of `us` at a bound (to ACTIVE_TOL) start in the working set.
pub fn initial_side(ocp: &Ocp, us: &[f64], side: &mut [i8]) {
    side.fill(0);
    if let Some(lim) = &ocp.umax {
        let nu = ocp.nu();
        for (r, &u) in us.iter().enumerate() {
            let l = lim[r % nu];
            let tol = ACTIVE_TOL * l.max(1.0);
            if u >= l - tol {
                side[r] = 1;
            } else if u <= -l + tol {
                side[r] = -1;
            }
        }
    }
}

/// Tolerance by which a free component may pass a bound before it is fixed
/// (the step is clamped into the box anyway).
fn bound_tol(l: f64) -> f64 {
    1e-11 * l.max(1.0)
}

/// Whether u + du keeps every free component in the box.
pub fn inside_box(ocp: &Ocp, us: &[f64], side: &[i8], du: &[f64]) -> bool {
    match &ocp.umax {
        None => true,
        Some(lim) => {
            let nu = ocp.nu();
            us.iter().zip(du).enumerate().all(|(r, (u, d))| {
                let l = lim[r % nu];
                side[r] != 0 || (u + d).abs() <= l + bound_tol(l)
            })
        }
    }
}

/// One Riccati solve, raising δ until every stage is convex.
fn regularised_solve(
    settings: &SqpSettings,
    lq: &LqProblem,
    ric: &mut Riccati,
    delta: &mut f64,
) -> Result<(), Status> {
    loop {
        match ric.solve(lq, settings.qp_penalty, *delta) {
            Ok(()) => return Ok(()),
            Err(LqError::NotConvex(t)) => {
                *delta = if *delta == 0.0 {
                    settings.reg_min
                } else {
                    *delta * settings.reg_growth
                };
                if delta.is_nan() || *delta > settings.reg_max {
                    return Err(Status::Stalled(format!(
                        "QP not convex at step {t} even with regularisation {:.1e}",
                        settings.reg_max
                    )));
                }
            }
            Err(LqError::Singular) => {
                return Err(Status::Stalled(
                    "linearised state constraints are dependent or unreachable \
                     (singular Schur complement)"
                        .into(),
                ))
            }
        }
    }
}

/// Puts each path row in the piece of its augmented term that the last
/// solve's step lands in (μ − ρ(g + Gδx) > 0: quadratic), the path rows'
/// share of the semismooth Newton loop; returns how many moved.
fn settle_path(lq: &mut LqProblem, dx: &[f64], du: &[f64], rho: f64) -> usize {
    let mut changes = 0;
    for i in lq.path..lq.path_on.len() {
        let on = lq.path_ref[i] - rho * lq.path_step(i, dx, du) > 0.0;
        if on != lq.path_on[i] {
            lq.path_on[i] = on;
            changes += 1;
        }
    }
    changes
}

/// Solves the QP with the box and the path rows by the primal-dual
/// active-set loop, starting from and updating the working set `side` and
/// `lq.path_on`. Returns α_max, the largest step in (0, 1] along the final
/// step that keeps u in the box.
pub fn solve(
    ocp: &Ocp,
    settings: &SqpSettings,
    us: &[f64],
    side: &mut [i8],
    lq: &mut LqProblem,
    ric: &mut Riccati,
    delta: &mut f64,
) -> Result<f64, Status> {
    let Some(lim) = &ocp.umax else {
        lq.fixed.fill(false);
        for _ in 0..settings.max_qp_iterations.max(1) {
            regularised_solve(settings, lq, ric, delta)?;
            if settle_path(lq, &ric.dx, &ric.du, settings.qp_penalty) == 0 {
                break;
            }
        }
        return Ok(1.0);
    };
    let nu = ocp.nu();
    let scale = us
        .iter()
        .enumerate()
        .fold(1.0f64, |a, (r, u)| a.max((2.0 * ocp.r[r % nu] * u).abs()));
    // A multiplier must be wrong by more than rounding before it is released.
    let mult_tol = 1e-10 * scale;
    for _ in 0..settings.max_qp_iterations.max(1) {
        for (r, &s) in side.iter().enumerate() {
            let l = lim[r % nu];
            lq.fixed[r] = s != 0;
            lq.fixed_val[r] = f64::from(s) * l - us[r];
        }
        regularised_solve(settings, lq, ric, delta)?;
        let mut changes = 0;
        for r in 0..side.len() {
            let l = lim[r % nu];
            let s = match side[r] {
                0 if us[r] + ric.du[r] > l + bound_tol(l) => 1,
                0 if us[r] + ric.du[r] < -l - bound_tol(l) => -1,
                1 if ric.gu[r] > mult_tol => 0,
                -1 if ric.gu[r] < -mult_tol => 0,
                s => s,
            };
            if s != side[r] {
                side[r] = s;
                changes += 1;
            }
        }
        changes += settle_path(lq, &ric.dx, &ric.du, settings.qp_penalty);
        if changes == 0 {
            return Ok(1.0);
        }
    }
    // Not settled: restore the working set the last step was solved with and
    // shorten the step to the box.
    for r in 0..side.len() {
        if lq.fixed[r] {
            side[r] = if lq.fixed_val[r] + us[r] > 0.0 { 1 } else { -1 };
        } else {
            side[r] = 0;
        }
    }
    let mut alpha: f64 = 1.0;
    for r in 0..side.len() {
        if side[r] != 0 {
            continue;
        }
        let l = lim[r % nu];
        let (u, d) = (us[r], ric.du[r]);
        if u + d > l {
            alpha = alpha.min(((l - u) / d).max(0.0));
        } else if u + d < -l {
            alpha = alpha.min(((-l - u) / d).max(0.0));
        }
    }
    if alpha < settings.min_step {
        return Err(Status::Stalled(
            "active-set loop on the torque box did not settle and no feasible step remains".into(),
        ));
    }
    Ok(alpha)
}
