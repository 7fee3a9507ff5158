//! The report's Approach 1 update rule, transcribed faithfully onto the
//! discrete problem, kept only to show (in a test) that it cannot work.
//!
//! The report (§III.c, Appendix B; after Poulsen 2012) iterates
//!
//! 1. forward: x_{t+1} = F(x_t, u_t) from x₀;
//! 2. backward: λ_{t_f} = −[f_xᵀ]⁻¹ u_{t_f} "using the right pseudo-inverse
//!    of the 4×2 matrix f_x", then λ̇ᵀ = −L_x + λᵀf_x (§III.c) or
//!    λ̇ᵀ = −L_x − λᵀf_x (Appendix B), with L = uᵀu so L_x = 0;
//! 3. replace every control: u_tᵀ = −λ_tᵀ f_u.
//!
//! On the discrete problem: f_x is 4×4 and invertible, so the only 4×2
//! matrix whose transposed pseudo-inverse can multiply the 2-vector u is f_u;
//! we read the terminal rule as λ_N = −(F_uᵀ)⁺ u_{N−1} = −F_u (F_uᵀF_u)⁻¹ u_{N−1}
//! with F_u of the last step (the choice that makes u_{N−1} a fixed point of
//! step 3). The appendix sign becomes the discrete adjoint λ_t = F_xᵀ λ_{t+1}
//! (F_x = I + dt f_x for Euler); the §III.c sign becomes
//! λ_t = λ_{t+1} − dt f_xᵀ λ_{t+1} = (2I − F_x)ᵀ λ_{t+1}. Step 3 is
//! u_t ← −F_uᵀ λ_{t+1}, applied to all t at once with no step size.
//! Derivatives here are the AD ones, so the failure below is the rule's
//! alone, not the report's derivative slips.

use crate::diff::plant::jacobian;
use crate::problem::Ocp;
use nalgebra::{DMatrix, DVector};

/// Which of the report's two costate signs to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CostateSign {
    /// Appendix B, λ̇ = −f_xᵀλ: discretely λ_t = F_xᵀ λ_{t+1} (the correct adjoint).
    Appendix,
    /// §III.c, λ̇ = +f_xᵀλ: discretely λ_t = (2I − F_x)ᵀ λ_{t+1}.
    Text,
}

/// One iteration of the report's rule: rolls `us` out into `xs` and
/// replaces `us` wholesale. Returns `false` if F_uᵀF_u was singular or
/// anything became non-finite.
pub fn report_iteration(ocp: &Ocp, sign: CostateSign, us: &mut [f64], xs: &mut [f64]) -> bool {
    let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let mut fxs = vec![DMatrix::zeros(nx, nx); n_steps];
    let mut fus = vec![DMatrix::zeros(nx, nu); n_steps];
    xs[..nx].copy_from_slice(&ocp.x0);
    for t in 0..n_steps {
        let (done, rest) = xs.split_at_mut((t + 1) * nx);
        jacobian(
            &ocp.model,
            t,
            &done[t * nx..],
            &us[t * nu..(t + 1) * nu],
            &mut rest[..nx],
            &mut fxs[t],
            &mut fus[t],
        );
    }
    let fu = &fus[n_steps - 1];
    let gram = fu.transpose() * fu;
    let u_last = DVector::from_column_slice(&us[(n_steps - 1) * nu..n_steps * nu]);
    let z = match gram.lu().solve(&u_last) {
        Some(z) => z,
        None => return false,
    };
    let mut lam: DVector<f64> = -(fu * z);
    for t in (0..n_steps).rev() {
        let u_new = -(fus[t].transpose() * &lam);
        us[t * nu..(t + 1) * nu].copy_from_slice(u_new.as_slice());
        lam = match sign {
            CostateSign::Appendix => fxs[t].transpose() * &lam,
            CostateSign::Text => 2.0 * &lam - fxs[t].transpose() * &lam,
        };
    }
    us.iter().chain(xs.iter()).all(|v| v.is_finite())
}
