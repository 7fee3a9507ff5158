//! A solver-independent first-order optimality (KKT) check.
//!
//! For the Lagrangian
//!
//! ```text
//!   ℒ = J + Σ_t λ_{t+1}ᵀ (F(x_t, u_t) − x_{t+1}) + Σ_j ν_jᵀ c_j(x_{t_j}) + bound terms
//! ```
//!
//! stationarity in x gives the costate recursion
//! λ_N = Φ_x + C_Nᵀ ν_N, λ_t = 2Q(x_t − x_g) + F_xᵀ λ_{t+1} + C_tᵀ ν_t, and
//! stationarity in u requires g_t = 2R u_t + F_uᵀ λ_{t+1} = 0 on free
//! components, g ≤ 0 where u is at its upper limit and g ≥ 0 at its lower.
//!
//! λ is affine in the multipliers ν, so g = g⁰ + G ν; we choose ν by least
//! squares over the free components (m + 1 backward sweeps, one SVD of an
//! (N·n_free) × m matrix) and report the remaining residual. Nothing here
//! uses a solver's own multipliers, so it checks every solver the same way.

use super::method::Trajectory;
use crate::diff::step::jacobian;
use crate::problem::Ocp;
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Debug, PartialEq)]
pub struct KktReport {
    /// max |∇_u ℒ| over free components (and sign violations at bounds),
    /// divided by max(1, max |2 R u|).
    pub stationarity: f64,
    /// max-abs of equality residuals, dynamics defects and bound excess.
    pub violation: f64,
    /// Least-squares multipliers ν, in the order of `ocp.constraints`.
    pub multipliers: Vec<f64>,
}

/// Relative distance to a torque limit below which a component counts as active.
pub const ACTIVE_TOL: f64 = 1e-7;

/// F_x and F_u along a trajectory, and its violation: max-abs of the
/// equality residuals, the dynamics defects and the bound excess.
struct Linearisation {
    fx: Vec<DMatrix<f64>>,
    fu: Vec<DMatrix<f64>>,
    violation: f64,
}

fn linearise(ocp: &Ocp, traj: &Trajectory) -> Linearisation {
    let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let mut fx = vec![DMatrix::zeros(nx, nx); n_steps];
    let mut fu = vec![DMatrix::zeros(nx, nu); n_steps];
    let mut next = vec![0.0; nx];
    let mut defect: f64 = 0.0;
    for t in 0..n_steps {
        jacobian(
            &ocp.model,
            traj.x(t),
            traj.u(t),
            &mut next,
            &mut fx[t],
            &mut fu[t],
        );
        for (a, b) in next.iter().zip(traj.x(t + 1)) {
            defect = defect.max((a - b).abs());
        }
    }
    let violation = ocp
        .constraint_violation(&traj.xs)
        .max(defect)
        .max(ocp.bound_violation(&traj.us));
    Linearisation { fx, fu, violation }
}

/// Residual of one component g = ∂ℒ/∂u_t,i: |g| where u is free, and only
/// the part pushing into the box where u sits at a torque limit. The one
/// rule for every solver's first-order measure and for the checks.
pub fn projected_residual(ocp: &Ocp, u: f64, i: usize, g: f64) -> f64 {
    match &ocp.umax {
        Some(lim) if u >= lim[i] - ACTIVE_TOL * lim[i].max(1.0) => g.max(0.0),
        Some(lim) if u <= -lim[i] + ACTIVE_TOL * lim[i].max(1.0) => (-g).max(0.0),
        _ => g.abs(),
    }
}

pub fn kkt(ocp: &Ocp, traj: &Trajectory) -> KktReport {
    let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let chain = &ocp.model.chain;
    let lin = linearise(ocp, traj);
    let (fxs, fus) = (&lin.fx, &lin.fu);
    // Constraint Jacobians, and the column offset of each constraint's rows.
    let m = ocp.constraint_rows();
    let mut cjac = Vec::with_capacity(ocp.constraints.len());
    let mut offset = Vec::with_capacity(ocp.constraints.len());
    let mut o = 0;
    for c in &ocp.constraints {
        let mut j = DMatrix::zeros(c.dim(), nx);
        c.jacobian(chain, traj.x(c.step), &mut j);
        cjac.push(j);
        offset.push(o);
        o += c.dim();
    }
    // g^b_t for b = 0 (cost only) and b = 1..=m (unit multiplier on row b−1).
    let rows = n_steps * nu;
    let mut g = DMatrix::<f64>::zeros(rows, m + 1);
    for b in 0..=m {
        let mut lam = DVector::<f64>::zeros(nx);
        let add_constraint = |t: usize, lam: &mut DVector<f64>| {
            if b == 0 {
                return;
            }
            for (k, c) in ocp.constraints.iter().enumerate() {
                let r = b - 1;
                if c.step == t && r >= offset[k] && r < offset[k] + c.dim() {
                    *lam += cjac[k].row(r - offset[k]).transpose();
                }
            }
        };
        if b == 0 {
            if let Some(w) = ocp.terminal_weight {
                for i in 0..nx {
                    lam[i] = 2.0 * w * (traj.x(n_steps)[i] - ocp.goal[i]);
                }
            }
        }
        add_constraint(n_steps, &mut lam);
        for t in (0..n_steps).rev() {
            let gu = fus[t].transpose() * &lam;
            for i in 0..nu {
                let cost = if b == 0 {
                    2.0 * ocp.r[i] * traj.u(t)[i]
                } else {
                    0.0
                };
                g[(t * nu + i, b)] = cost + gu[i];
            }
            let mut next_lam = fxs[t].transpose() * &lam;
            if b == 0 {
                for i in 0..nx {
                    next_lam[i] += 2.0 * ocp.q[i] * (traj.x(t)[i] - ocp.goal[i]);
                }
            }
            add_constraint(t, &mut next_lam);
            lam = next_lam;
        }
    }
    // Free components: those not at a torque limit.
    let is_free = |t: usize, i: usize| match &ocp.umax {
        None => true,
        Some(lim) => traj.u(t)[i].abs() < lim[i] - ACTIVE_TOL * lim[i].max(1.0),
    };
    let free: Vec<usize> = (0..rows).filter(|&r| is_free(r / nu, r % nu)).collect();
    let nu_vec = if m == 0 || free.is_empty() {
        DVector::zeros(m)
    } else {
        let mut a = DMatrix::zeros(free.len(), m);
        let mut rhs = DVector::zeros(free.len());
        for (k, &r) in free.iter().enumerate() {
            for b in 0..m {
                a[(k, b)] = g[(r, b + 1)];
            }
            rhs[k] = -g[(r, 0)];
        }
        let svd = a.svd(true, true);
        let eps = 1e-13 * svd.singular_values.max();
        svd.solve(&rhs, eps).unwrap_or_else(|_| DVector::zeros(m))
    };
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 1.0;
    for r in 0..rows {
        let (t, i) = (r / nu, r % nu);
        let mut v = g[(r, 0)];
        for b in 0..m {
            v += g[(r, b + 1)] * nu_vec[b];
        }
        worst = worst.max(projected_residual(ocp, traj.u(t)[i], i, v));
        scale = scale.max((2.0 * ocp.r[i] * traj.u(t)[i]).abs());
    }
    KktReport {
        stationarity: worst / scale,
        violation: lin.violation,
        multipliers: nu_vec.iter().copied().collect(),
    }
}

/// Residuals of the KKT conditions with the solver's own multipliers.
#[derive(Clone, Debug, PartialEq)]
pub struct CertificateReport {
    /// max |2R u_t + F_uᵀ λ_{t+1}| (sign-projected at active torque limits),
    /// divided by max(1, max |2R u|).
    pub u_stationarity: f64,
    /// max |2Q(x_t − x_g) + F_xᵀ λ_{t+1} − λ_t + C_tᵀ ν_t| over 1 ≤ t < N and
    /// |Φ_x − λ_N + C_Nᵀ ν_N|, divided by max(1, max |λ|).
    pub x_stationarity: f64,
    /// As in [`KktReport::violation`].
    pub violation: f64,
}

/// Checks a solver's multipliers stage by stage.
///
/// [`kkt`] recovers the costates by one backward sweep from ν, which is exact
/// in exact arithmetic but on unstable long horizons (chain5) amplifies
/// rounding by the open-loop sensitivity, ~1e14, so that its residual says
/// nothing there. Here every stage's equations are checked with the given
/// multipliers directly, so nothing propagates; it is a certificate check,
/// independent of how the solver found the multipliers.
pub fn certificate(ocp: &Ocp, traj: &Trajectory, m: &super::Multipliers) -> CertificateReport {
    let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let chain = &ocp.model.chain;
    let lin = linearise(ocp, traj);
    let lam = |t: usize| DVector::from_column_slice(&m.costates[(t - 1) * nx..t * nx]);
    let lam_scale = m.costates.iter().fold(1.0f64, |a, b| a.max(b.abs()));
    let mut gx = vec![DVector::<f64>::zeros(nx); n_steps + 1];
    let (mut worst_u, mut u_scale) = (0.0f64, 1.0f64);
    for t in 0..n_steps {
        let (fx, fu) = (&lin.fx[t], &lin.fu[t]);
        let l1 = lam(t + 1);
        let g = fu.transpose() * &l1;
        for i in 0..nu {
            let u = traj.u(t)[i];
            let v = 2.0 * ocp.r[i] * u + g[i];
            u_scale = u_scale.max((2.0 * ocp.r[i] * u).abs());
            worst_u = worst_u.max(projected_residual(ocp, u, i, v));
        }
        if t >= 1 {
            let mut r = fx.transpose() * &l1 - lam(t);
            for i in 0..nx {
                r[i] += 2.0 * ocp.q[i] * (traj.x(t)[i] - ocp.goal[i]);
            }
            gx[t] = r;
        }
    }
    let mut r = -lam(n_steps);
    if let Some(w) = ocp.terminal_weight {
        for i in 0..nx {
            r[i] += 2.0 * w * (traj.x(n_steps)[i] - ocp.goal[i]);
        }
    }
    gx[n_steps] = r;
    let mut o = 0;
    for c in &ocp.constraints {
        let mut j = DMatrix::zeros(c.dim(), nx);
        c.jacobian(chain, traj.x(c.step), &mut j);
        let nu_c = DVector::from_column_slice(&m.constraints[o..o + c.dim()]);
        gx[c.step] += j.transpose() * nu_c;
        o += c.dim();
    }
    let worst_x = gx[1..].iter().fold(0.0f64, |a, g| a.max(g.amax()));
    CertificateReport {
        u_stationarity: worst_u / u_scale,
        x_stationarity: worst_x / lam_scale,
        violation: lin.violation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Chain, Discrete, Integrator};
    use crate::problem::{ConstraintKind, PdGains, StateConstraint};

    /// A 1-link problem linearised to a double integrator has a closed-form
    /// optimum; here we instead check that the measure separates a
    /// stationary point from a perturbed one on a zero-gravity pendulum,
    /// where the minimum-effort solution for a rest-to-rest move is known to
    /// be antisymmetric and is found by solving the linear KKT system directly.
    #[test]
    fn measure_is_zero_at_an_lq_optimum_and_not_elsewhere() {
        // Zero gravity, 1 link, explicit Euler: x_{t+1} = A x_t + B u_t with
        // A = [[1, dt], [0, 1]], B = [0, dt / I_joint]: linear, so the
        // optimum is u = −½ R⁻¹ Bᵀ λ with λ_t = (Aᵀ)^{N−t} ν, i.e. solve for ν.
        let mut chain = Chain::uniform(1, 1.0, 1.0);
        chain.gravity = 0.0;
        let steps = 20;
        let dt = 0.05;
        let ocp = Ocp {
            model: Discrete {
                chain: chain.clone(),
                integrator: Integrator::Euler,
                dt,
            },
            x0: vec![0.0, 0.0],
            goal: vec![1.0, 0.0],
            steps,
            r: vec![1.0],
            q: vec![0.0, 0.0],
            terminal_weight: None,
            umax: None,
            constraints: vec![StateConstraint {
                step: steps,
                kind: ConstraintKind::State(vec![1.0, 0.0]),
            }],
            pd: PdGains::default(),
        };
        let ij = chain.links[0].inertia + chain.links[0].mass * 0.25;
        let a = nalgebra::Matrix2::new(1.0, dt, 0.0, 1.0);
        let bvec = nalgebra::Vector2::new(0.0, dt / ij);
        // x_N = A^N x0 + Σ A^{N−1−t} B u_t, u_t = −½ Bᵀ (Aᵀ)^{N−1−t} ν
        let mut gram = nalgebra::Matrix2::zeros();
        for t in 0..steps {
            let p = a.pow((steps - 1 - t) as u32) * bvec;
            gram += p * p.transpose();
        }
        let target = nalgebra::Vector2::new(1.0, 0.0);
        let nu = -2.0 * gram.try_inverse().unwrap() * target;
        let mut traj = Trajectory::zeros(2, 1, steps);
        for t in 0..steps {
            let p = a.pow((steps - 1 - t) as u32) * bvec;
            traj.us[t] = -0.5 * p.dot(&nu);
        }
        traj.rollout(&ocp);
        let rep = kkt(&ocp, &traj);
        assert!(rep.violation < 1e-12, "{rep:?}");
        assert!(rep.stationarity < 1e-10, "{rep:?}");
        // Perturb the controls but keep the endpoint: stationarity must fail.
        traj.us[3] += 0.1;
        traj.us[4] -= 0.2;
        traj.us[5] += 0.1;
        traj.rollout(&ocp);
        let rep = kkt(&ocp, &traj);
        assert!(rep.stationarity > 1e-3, "{rep:?}");
    }
}
