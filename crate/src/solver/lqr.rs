//! A time-varying LQR about a finished plan: the feedback of a plan whose
//! solver keeps no gains (the SQP, the adjoint method), so that any plan can
//! be played in the engine with u_t = ū_t + K_t (x_t − x̄_t).
//!
//! About the plan (x̄, ū) the step F_t linearises to
//! δx_{t+1} = A_t δx_t + B_t δu_t, A_t = ∂F_t/∂x, B_t = ∂F_t/∂u (a
//! character's phase, its impact at a touchdown included). The gains
//! minimise the tracking cost
//!
//! ```text
//! Σ_{t<N} (δx_tᵀ Q δx_t + δu_tᵀ R δu_t) + δx_Nᵀ P_N δx_N
//! ```
//!
//! by the Riccati recursion (Anderson & Moore, *Optimal Control: Linear
//! Quadratic Methods*, 1990, §2.4), from P_N:
//!
//! ```text
//! S_t = R + B_tᵀ P_{t+1} B_t,   G_t = B_tᵀ P_{t+1} A_t,
//! K_t = −S_t⁻¹ G_t,             P_t = Q + A_tᵀ P_{t+1} A_t + G_tᵀ K_t.
//! ```
//!
//! R is the problem's own effort weight, Q = diag(position weight on q,
//! velocity weight on q̇) and P_N = `terminal` · Q. The defaults are the
//! middle of the range that works in the engine for arms and characters
//! alike (`tests/engine_playback.rs`, docs/online.md): a hundredfold softer
//! and the arms miss their goals by 0.4 rad or more, a tenfold stiffer on
//! rates and the biped's soft engine contacts ring until it falls.

use crate::diff::plant::jacobian;
use crate::error::ProblemError;
use crate::problem::{check_len, Ocp};
use nalgebra::DMatrix;

/// The tracking cost's weights, with defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrWeights {
    /// Q on each position coordinate. Default 100.
    pub position: f64,
    /// Q on each rate. Default 1.
    pub velocity: f64,
    /// P_N = `terminal` · Q. Default 10.
    pub terminal: f64,
}

impl Default for LqrWeights {
    fn default() -> Self {
        LqrWeights {
            position: 100.0,
            velocity: 1.0,
            terminal: 10.0,
        }
    }
}

/// The gains K_t of the tracking LQR about (`xs`, `us`) of `ocp`, flat
/// N·nu·nx, row-major per step, as [`crate::solver::Method::feedback`] gives
/// a DDP's.
pub fn tracking_gains(
    ocp: &Ocp,
    xs: &[f64],
    us: &[f64],
    w: &LqrWeights,
) -> Result<Vec<f64>, ProblemError> {
    let (nx, nu, steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    check_len("xs", xs, (steps + 1) * nx)?;
    check_len("us", us, steps * nu)?;
    let nq = nx / 2;
    let q = DMatrix::from_fn(nx, nx, |i, j| match (i == j, i < nq) {
        (false, _) => 0.0,
        (true, true) => w.position,
        (true, false) => w.velocity,
    });
    let r = DMatrix::from_fn(nu, nu, |i, j| if i == j { ocp.r[i] } else { 0.0 });
    let mut p = &q * w.terminal;
    let (mut a, mut b) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    let mut next = vec![0.0; nx];
    let mut gains = vec![0.0; steps * nu * nx];
    for t in (0..steps).rev() {
        let (x, u) = (&xs[t * nx..(t + 1) * nx], &us[t * nu..(t + 1) * nu]);
        jacobian(&ocp.model, t, x, u, &mut next, &mut a, &mut b);
        let pb = &p * &b;
        let s = &r + b.transpose() * &pb;
        let g = pb.transpose() * &a;
        let Some(chol) = s.cholesky() else {
            return Err(ProblemError::NonFinite {
                field: "xs".into(),
                index: t * nx,
                value: f64::NAN,
            });
        };
        let k = -chol.solve(&g);
        p = &q + a.transpose() * &p * &a + g.transpose() * &k;
        p = (&p + p.transpose()) * 0.5;
        for i in 0..nu {
            for j in 0..nx {
                gains[(t * nu + i) * nx + j] = k[(i, j)];
            }
        }
    }
    Ok(gains)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Plant;
    use crate::presets::preset;
    use crate::solver::keyframe::keyframe_guess;
    use nalgebra::DVector;

    /// K_s from the batch form of the tail s … N of the same problem: with
    /// δx = Φ δx_s + Γ δu stacked over t = s … N, the cost is
    /// δuᵀ(R̄ + ΓᵀQ̄Γ)δu + 2 δuᵀΓᵀQ̄Φ δx_s + const, so
    /// δu* = −(R̄ + ΓᵀQ̄Γ)⁻¹ ΓᵀQ̄Φ δx_s and K_s is its first nu rows. (Over a
    /// whole character's horizon the unstable stance makes Γ reach 1e8 and
    /// the batch matrix too ill-conditioned to factor; the recursion is not.)
    fn batch_gain(ocp: &Ocp, xs: &[f64], us: &[f64], w: &LqrWeights, s: usize) -> DMatrix<f64> {
        let (nx, nu) = (ocp.nx(), ocp.nu());
        let n = ocp.steps - s;
        let (mut a, mut b) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
        let mut next = vec![0.0; nx];
        let mut phi = DMatrix::zeros((n + 1) * nx, nx);
        let mut gamma = DMatrix::zeros((n + 1) * nx, n * nu);
        phi.view_mut((0, 0), (nx, nx)).fill_with_identity();
        for t in 0..n {
            let i = s + t;
            jacobian(
                &ocp.model,
                i,
                &xs[i * nx..(i + 1) * nx],
                &us[i * nu..(i + 1) * nu],
                &mut next,
                &mut a,
                &mut b,
            );
            let row = phi.rows(t * nx, nx) * 1.0;
            phi.rows_mut((t + 1) * nx, nx).copy_from(&(&a * row));
            let prev = gamma.rows(t * nx, nx) * 1.0;
            let mut here = &a * prev;
            here.view_mut((0, t * nu), (nx, nu)).copy_from(&b);
            gamma.rows_mut((t + 1) * nx, nx).copy_from(&here);
        }
        let nq = nx / 2;
        let qbar = DVector::from_fn((n + 1) * nx, |i, _| {
            let c = if i % nx < nq { w.position } else { w.velocity };
            if i / nx == n {
                c * w.terminal
            } else {
                c
            }
        });
        let rbar = DVector::from_fn(n * nu, |i, _| ocp.r[i % nu]);
        let qg = DMatrix::from_diagonal(&qbar) * &gamma;
        let h = DMatrix::from_diagonal(&rbar) + gamma.transpose() * &qg;
        let rhs = qg.transpose() * &phi;
        let du = -h.cholesky().expect("H is positive definite").solve(&rhs);
        du.rows(0, nu) * 1.0
    }

    /// Compares K_s with the batch form's, s = N − `tail`.
    fn compare(task: &str, steps: usize, tail: usize) {
        let mut p = preset(task).unwrap();
        if p.tree.is_none() {
            p.steps = steps;
        }
        let ocp = p.discretise().unwrap();
        let g = match &ocp.model {
            Plant::Chain(_) => crate::solver::pd::pd_guess(&ocp, ocp.pd),
            Plant::Character(c) => keyframe_guess(&ocp, c),
        };
        let w = LqrWeights::default();
        let k = tracking_gains(&ocp, &g.xs, &g.us, &w).unwrap();
        let (nx, nu) = (ocp.nx(), ocp.nu());
        let s = ocp.steps - tail;
        let batch = batch_gain(&ocp, &g.xs, &g.us, &w, s);
        let at = |k: &[f64]| DMatrix::from_row_slice(nu, nx, &k[s * nu * nx..(s + 1) * nu * nx]);
        let err = (at(&k) - &batch).amax() / batch.amax();
        println!("{task}: ‖K_{s} − batch‖∞ / ‖batch‖∞ = {err:.2e}");
        assert!(err < 1e-8, "{task}: {err:e}");
        // The comparison discriminates: other weights give other gains.
        let other = LqrWeights {
            position: 50.0,
            ..w
        };
        let k_other = tracking_gains(&ocp, &g.xs, &g.us, &other).unwrap();
        assert!(
            (at(&k_other) - &batch).amax() / batch.amax() > 1e-3,
            "{task}"
        );
    }

    #[test]
    fn riccati_gains_match_the_batch_least_squares_solution() {
        compare("seed", 40, 40);
        // the landing and the end of the flight, an impact between them
        compare("luxo_hop", 0, 50);
    }

    #[test]
    fn bad_plans_are_typed_errors() {
        let ocp = preset("seed").unwrap().discretise().unwrap();
        let g = crate::solver::pd::pd_guess(&ocp, ocp.pd);
        let e = tracking_gains(&ocp, &g.xs[1..], &g.us, &LqrWeights::default()).unwrap_err();
        assert_eq!(e.field(), "xs");
        let mut us = g.us.clone();
        us[5] = f64::NAN;
        let e = tracking_gains(&ocp, &g.xs, &us, &LqrWeights::default()).unwrap_err();
        assert!(e.to_string().contains("us[5]"), "{e}");
    }
}
