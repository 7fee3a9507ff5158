//! Direct spacetime SQP (Witkin & Kass 1988, "Spacetime Constraints").
//!
//! All states x_1 … x_N and controls u_0 … u_{N−1} are unknowns of one
//! nonlinear program
//!
//! ```text
//!   min J(x, u)  s.t.  c_t = F(x_t, u_t) − x_{t+1} = 0   (defects, t = 0 … N−1)
//!                      h_j(x_{t_j}) = 0                  (via-points, hard terminal)
//!                      g(x_t) ≥ 0                        (path rows: obstacles, t ≥ 1)
//!                      −u_max ≤ u_t ≤ u_max              (torque box)
//! ```
//!
//! The path rows enter the QP through their augmented term (riccati.rs,
//! `LqProblem::set_path_rows`), settled by the same active-set loop as the
//! torque box, with multipliers μ ≥ 0 in ℒ's −Σ μ_tᵀg(x_t) and in the merit
//! through slacks (merit.rs).
//!
//! with Lagrangian ℒ = J + Σ_t λ_{t+1}ᵀ c_t + Σ_j ν_jᵀ h_j (+ bound terms).
//! Each iteration (Nocedal & Wright 2006, ch. 18; Betts 2010, ch. 2):
//!
//! 1. The QP model: the Hessian of ℒ stage by stage,
//!    H_t = diag(2Q, 2R) + Σ_i λ_{t+1,i} ∇²F_i(x_t, u_t) + Σ_{j: t_j = t} Σ_r ν_{j,r} ∇²h_{j,r},
//!    H_N = 2wI (soft terminal) + terminal curvature, and the constraints
//!    linearised: δx_{t+1} = F_x δx_t + F_u δu_t + c_t, C_j δx_{t_j} + h_j = 0.
//! 2. The QP is solved in O(N) by the Riccati recursion of riccati.rs. By
//!    default the state constraints enter it through the augmented term
//!    ν_refᵀ(Cδx + h) + ½ρ‖Cδx + h‖² at the current multipliers, the QP's
//!    multiplier being ν_ref + ρ(Cδx + h) (the method of multipliers, one
//!    inner solve per iteration); `exact_qp_constraints` meets them exactly
//!    with m + 1 right-hand sides and an m × m Schur complement. The
//!    Jacobians and the curvature Σ λᵀ∇²F come from one evaluation per stage
//!    (`diff::step::jacobian_and_weighted_hessian`; natively two stages per
//!    evaluation, one in each lane of a SIMD register, `numeric::lanes`,
//!    the same bits), and the line search evaluates F at its trial points
//!    with the model's `Discrete::step`, whose F those derivatives are, so
//!    that both see one F. Convexification: if a
//!    Cholesky factor of the reduced Q_uu fails, i.e. the Hessian is not
//!    positive definite on the null space of the linearised dynamics, δI is
//!    added to the x and u blocks of every H_t and the solve repeated with
//!    δ ← 10 δ (from `reg_min`). Between
//!    iterations δ is controlled like a Levenberg–Marquardt parameter: ÷10
//!    (to 0 below `reg_min`) after a full step, ×10 after a step accepted
//!    only at α < ¼, unchanged in between (the DDP's rule for μ: a trust
//!    region shrinks only on a poor step). It is reported as
//!    `regularization`.
//! 3. The torque box is handled by a primal-dual active-set loop on the QP
//!    (Hintermüller, Ito & Kunisch 2002), see active_set.rs: components in
//!    the working set are fixed at their bound, the reduced Riccati solved,
//!    free components beyond a bound are added and fixed ones whose
//!    multiplier has the wrong sign released, until the set is unchanged. It
//!    is warm-started from the previous iteration's set, so iterates stay in
//!    the box and the loop usually ends after one or two solves.
//! 4. Globalisation: backtracking Armijo search on a merit function (see
//!    merit.rs); the default is the augmented Lagrangian
//!    φ = J + yᵀc + ½ρ‖c‖² searched jointly in (z, y) (Schittkowski 1983),
//!    the ℓ1 exact penalty J + μ‖c‖₁ is an option. The test is nonmonotone
//!    (Grippo, Lampariello & Lucidi 1986): φ(α) is compared with the largest
//!    φ of the last few iterates, bounded by a fraction of J, instead of
//!    φ(0). From the presets' PD guesses both merits converge (seed,
//!    swingup2, chain5, seed_limited: 14, 64, 87, 35 iterations with the
//!    augmented Lagrangian, 16, 62, 99, 27 with ℓ1, `--settings
//!    '{"sqp":{"merit":"l1"}}'`), at other optima on chain5 and
//!    seed_limited; the ℓ1 penalty μ ≥ ‖y‖_∞ must exceed costates of ~10⁴
//!    (∝ 1/dt), which the augmented Lagrangian does not need. At each trial α the linear point z + αp is
//!    tried first, then (if rejected) the feedback point: the QP's policy
//!    δu = K δx + k closed around the nonlinear dynamics (`set_trial_feedback`),
//!    which is dynamically consistent and agrees with z + αp to first order;
//!    this is what makes far-from-solution progress possible. A trial whose
//!    ℓ1 violation exceeds θ_max = `violation_cap` · max(1, θ₀) is rejected
//!    (after Wächter & Biegler 2006, whose filter uses 10⁴; the setting says
//!    why 100 here). With the ℓ1 merit, if the full step fails, a
//!    second-order correction (the same QP with constraint values
//!    c(z) + c(z + p), N&W §18.3) is tried. The augmented Lagrangian does
//!    not suffer the Maratos effect it cures, where the correction would
//!    cost a Riccati solve per rejected full step for nothing, so it is not
//!    tried there.
//! 5. Multipliers move with the step: y ← y + α (y⁺ − y), y⁺ the QP's
//!    (costates λ_{t+1} = ∇V_{t+1} and Schur multipliers ν).
//!
//! Stopping: the measure `kkt` = max-abs over t of ∇_u ℒ = 2R u_t + F_uᵀ λ_{t+1}
//! (projected at active bounds) and of ∇_x ℒ = 2Q(x_t − x_g) + F_xᵀ λ_{t+1}
//! − λ_t + C_tᵀ ν, divided by max(1, max |2Ru|), with the solver's own
//! multipliers, and the violation (max of defects, constraint residuals and
//! bound excess) below their tolerances. Since defects count, the trajectory
//! is dynamically consistent at convergence.

mod active_set;
mod merit;
pub mod riccati;
mod settings;

pub use merit::MeritKind;
pub use settings::SqpSettings;

use super::kkt::projected_residual;
use super::method::{Measures, Method, Status, Trajectory};
use crate::diff::plant::{
    has_stage_pairs, jacobian, jacobian_and_weighted_hessian, jacobian_and_weighted_hessian2,
    weighted_hessian, PairOut,
};
use crate::model::{Integrator, Plant, MAX_STATE};
use crate::numeric::dense::all_finite;
use crate::numeric::maxima::{max_abs, max_nan, positive_part};
use crate::problem::Ocp;
use merit::{Merit, Multipliers};
use nalgebra::DMatrix;
use riccati::{Blocks, ConRows, LqProblem, Riccati};

pub struct Sqp {
    settings: SqpSettings,
    /// `settings.exact_hessian_kkt`, or its default for the plant.
    exact_kkt: f64,
    traj: Trajectory,
    trial: Trajectory,
    lq: LqProblem,
    ric: Riccati,
    /// λ_{t+1} at index t (flat N · n_x), the dynamics multipliers.
    lam: Vec<f64>,
    /// ν, the state-constraint multipliers, in the order of `ocp.constraints`.
    nu: Vec<f64>,
    /// The search direction p = (δx, δu) and the QP's multipliers.
    dx: Vec<f64>,
    du: Vec<f64>,
    lam_qp: Vec<f64>,
    nu_qp: Vec<f64>,
    /// μ ≥ 0, the path multipliers (flat (N + 1) · P, step 0's unused), the
    /// QP's, and the merit's slacks s and the QP's s⁺ = max(0, g + Gδx).
    mu: Vec<f64>,
    mu_qp: Vec<f64>,
    slack: Vec<f64>,
    slack_qp: Vec<f64>,
    /// Working set of the torque box: +1 upper, −1 lower, 0 free (N · n_u).
    side: Vec<i8>,
    /// Defects and constraint residuals of the trial point.
    trial_d: Vec<f64>,
    trial_c: Vec<f64>,
    /// g and the merit's path residuals s(α) − g of the trial point.
    trial_g: Vec<f64>,
    trial_e: Vec<f64>,
    /// F(x_t, u_t) of one stage, or of two in the stage-pair kernels.
    next: Vec<f64>,
    chess: DMatrix<f64>,
    /// The stage rows' weighted Hessian, (n_x + n_u)².
    shess: DMatrix<f64>,
    cost: f64,
    violation: f64,
    kkt: f64,
    delta: f64,
    merit: Merit,
    /// Largest ℓ1 violation a trial may have (after Wächter & Biegler 2006,
    /// θ_max = `violation_cap` · max(1, θ(z₀))): a safeguard against steps
    /// that trade any amount of infeasibility for cost while the penalty is
    /// still small.
    theta_max: f64,
    /// Steps taken by the second-order correction and the feedback trial.
    soc_steps: usize,
    feedback_steps: usize,
    /// Directional derivative of φ along p.
    dphi: f64,
    /// Largest step keeping the free components in the box (1 unless the
    /// active-set loop did not settle).
    alpha_max: f64,
    /// φ of the last `nonmonotone_memory` iterates, a ring (allocated once).
    merit_history: Vec<f64>,
    history_next: usize,
    /// `lq.h` already holds Σ λ_{t+1}ᵀ∇²F (0 where λ_{t+1} = 0) from
    /// `linearize`, which computed it with the Jacobians.
    hessians_ready: bool,
}

impl Sqp {
    pub fn new(ocp: &Ocp, settings: SqpSettings) -> Self {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        let mut cons = Vec::with_capacity(ocp.constraints.len());
        let mut offset = 0;
        for c in &ocp.constraints {
            cons.push(ConRows {
                step: c.step,
                offset,
                dim: c.dim(),
            });
            offset += c.dim();
        }
        let mut lq = LqProblem::new(n, nx, nu, cons);
        // The Euler schemes' block structure of F_x holds for an arm; a
        // character's impacts map q̇ at touchdowns, so its F_x is full.
        lq.blocks = match (&ocp.model, ocp.model.integrator()) {
            (Plant::Chain(_), Integrator::Euler) => Blocks::Euler(ocp.dt()),
            (Plant::Chain(_), Integrator::SemiImplicit) => Blocks::SemiImplicit(ocp.dt()),
            _ => Blocks::Full,
        };
        lq.exact_constraints = settings.exact_qp_constraints;
        lq.set_path_rows(ocp.path_rows(), ocp.stage_rows());
        let rows = lq.path_val.len();
        let ric = Riccati::new(&lq);
        let m = lq.m;
        let exact_kkt = settings.exact_hessian_kkt.unwrap_or(match ocp.model {
            Plant::Chain(_) => f64::INFINITY,
            Plant::Character(_) => settings::CHARACTER_EXACT_KKT,
        });
        Sqp {
            settings,
            exact_kkt,
            traj: Trajectory::zeros(nx, nu, n),
            trial: Trajectory::zeros(nx, nu, n),
            lq,
            ric,
            lam: vec![0.0; n * nx],
            nu: vec![0.0; m],
            dx: vec![0.0; (n + 1) * nx],
            du: vec![0.0; n * nu],
            lam_qp: vec![0.0; n * nx],
            nu_qp: vec![0.0; m],
            mu: vec![0.0; rows],
            mu_qp: vec![0.0; rows],
            slack: vec![0.0; rows],
            slack_qp: vec![0.0; rows],
            trial_g: vec![0.0; rows],
            trial_e: vec![0.0; rows],
            side: vec![0; n * nu],
            trial_d: vec![0.0; n * nx],
            trial_c: vec![0.0; m],
            next: vec![0.0; 2 * nx],
            chess: DMatrix::zeros(nx, nx),
            shess: DMatrix::zeros(nx + nu, nx + nu),
            cost: 0.0,
            violation: 0.0,
            kkt: f64::INFINITY,
            delta: 0.0,
            merit: Merit::new(settings.merit),
            theta_max: f64::INFINITY,
            soc_steps: 0,
            feedback_steps: 0,
            dphi: 0.0,
            alpha_max: 1.0,
            merit_history: Vec::with_capacity(settings.nonmonotone_memory),
            history_next: 0,
            hessians_ready: false,
        }
    }

    /// Linearises at the current iterate: F_x, F_u, defects, cost gradient,
    /// constraint values and Jacobians; then the measures J, violation, ‖c‖₁
    /// and the KKT measure with the current multipliers.
    fn linearize(&mut self, ocp: &Ocp) {
        let (nx, n) = (ocp.nx(), ocp.steps);
        let plant = &ocp.model;
        let lq = &mut self.lq;
        let traj = &self.traj;
        let mut viol: f64 = 0.0;
        // With the exact Hessian at every iterate (the default), H_t's
        // curvature Σ λ_{t+1}ᵀ∇²F comes with the Jacobian from one
        // evaluation (diff::step::jacobian_and_weighted_hessian): the
        // multipliers were updated with the step.
        let with_hessians = self.settings.exact_hessian && self.exact_kkt == f64::INFINITY;
        // Two stages at once where the lane kernels apply and both carry
        // curvature (every stage after the first iteration): diff::lanes,
        // the same bits. The rest, or all if a λ_{t+1} is zero, one by one.
        let nonzero = |lam: &[f64]| lam.iter().any(|&v| v != 0.0);
        let mut t = 0;
        if with_hessians && has_stage_pairs(&ocp.model) {
            while t + 1 < n {
                let (lam, lam1) = (
                    &self.lam[t * nx..(t + 1) * nx],
                    &self.lam[(t + 1) * nx..(t + 2) * nx],
                );
                if !(nonzero(lam) && nonzero(lam1)) {
                    break;
                }
                let (n0, n1) = self.next.split_at_mut(nx);
                let [a0, a1] = &mut lq.a[t..t + 2] else {
                    unreachable!()
                };
                let [b0, b1] = &mut lq.b[t..t + 2] else {
                    unreachable!()
                };
                let [h0, h1] = &mut lq.h[t..t + 2] else {
                    unreachable!()
                };
                jacobian_and_weighted_hessian2(
                    &ocp.model,
                    t,
                    [traj.x(t), traj.x(t + 1)],
                    [traj.u(t), traj.u(t + 1)],
                    [lam, lam1],
                    PairOut {
                        next: [n0, &mut n1[..nx]],
                        fx: [a0, a1],
                        fu: [b0, b1],
                        h: [h0, h1],
                    },
                );
                stage_terms(ocp, traj, t, &self.next[..nx], lq, &mut viol);
                stage_terms(ocp, traj, t + 1, &self.next[nx..], lq, &mut viol);
                t += 2;
            }
        }
        for t in t..n {
            let lam = &self.lam[t * nx..(t + 1) * nx];
            let next = &mut self.next[..nx];
            if with_hessians && nonzero(lam) {
                jacobian_and_weighted_hessian(
                    &ocp.model,
                    t,
                    traj.x(t),
                    traj.u(t),
                    lam,
                    next,
                    &mut lq.a[t],
                    &mut lq.b[t],
                    &mut lq.h[t],
                );
            } else {
                jacobian(
                    &ocp.model,
                    t,
                    traj.x(t),
                    traj.u(t),
                    next,
                    &mut lq.a[t],
                    &mut lq.b[t],
                );
                if with_hessians {
                    lq.h[t].fill(0.0);
                }
            }
            stage_terms(ocp, traj, t, next, lq, &mut viol);
        }
        // The Euler Jacobians have the blocks set in `new` by construction
        // (tested in diff::step); checking 400 stages each iteration cost
        // 1.8 %.
        debug_assert!(lq.has_blocks(lq.blocks));
        let xn = traj.x(n);
        for i in 0..nx {
            lq.g_n[i] = match ocp.terminal_weight {
                Some(w) => 2.0 * w * (xn[i] - ocp.goal[i]),
                None => 0.0,
            };
        }
        for (j, c) in ocp.constraints.iter().enumerate() {
            let r = lq.cons[j];
            let x = traj.x(c.step);
            c.eval(plant, x, &mut lq.c_val[r.offset..r.offset + r.dim]);
            c.jacobian(plant, x, &mut lq.c_jac[j]);
            for v in &lq.c_val[r.offset..r.offset + r.dim] {
                viol = max_nan(viol, v.abs());
            }
        }
        let p = lq.path;
        for t in 1..=n {
            if p == 0 {
                break;
            }
            ocp.path_jacobian(
                t,
                traj.x(t),
                &mut lq.path_val[t * p..(t + 1) * p],
                &mut lq.path_jac[t * p * nx..(t + 1) * p * nx],
            );
            for v in &lq.path_val[t * p..(t + 1) * p] {
                viol = max_nan(viol, positive_part(-v));
            }
        }
        let (s, base, nz) = (lq.stage, lq.stage_base(), nx + ocp.nu());
        for t in (0..n).filter(|_| s > 0) {
            let (i, r) = (base + t * s, t * s);
            ocp.stage_jacobian(
                t,
                traj.x(t),
                traj.u(t),
                &mut lq.path_val[i..i + s],
                &mut lq.stage_jac[r * nz..(r + s) * nz],
            );
            for v in &lq.path_val[i..i + s] {
                viol = max_nan(viol, positive_part(-v));
            }
        }
        self.hessians_ready = with_hessians;
        self.violation = max_nan(viol, ocp.bound_violation(&traj.us));
        self.cost = ocp.cost(&traj.xs, &traj.us);
        self.kkt = self.stationarity(ocp);
    }

    /// max |∇ℒ| in u (projected at active bounds) and x, scaled by
    /// max(1, max |2Ru|), at the current linearisation and multipliers.
    fn stationarity(&self, ocp: &Ocp) -> f64 {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        let k = nx + nu;
        let lq = &self.lq;
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 1.0;
        // Column slices of the column-major B_t, A_t: nalgebra's checked
        // (row, column) indexing cost more than the arithmetic here.
        for t in 0..n {
            let lam = &self.lam[t * nx..(t + 1) * nx];
            let u = self.traj.u(t);
            let b = lq.b[t].as_slice();
            let first = lq.stage_base() + t * lq.stage;
            for i in 0..nu {
                let mut g = lq.g[t * k + nx + i];
                scale = max_nan(scale, g.abs());
                for (bci, l) in b[i * nx..(i + 1) * nx].iter().zip(lam) {
                    g += bci * l;
                }
                // −H_uᵀμ of the stage rows.
                for r in first..first + lq.stage {
                    g -= lq.stage_jac[(r - lq.stage_base()) * k + nx + i] * self.mu[r];
                }
                let res = projected_residual(ocp, u[i], i, g);
                worst = max_nan(worst, res);
            }
            for r in first..first + lq.stage {
                worst = max_nan(worst, self.mu[r] * positive_part(lq.path_val[r]));
            }
        }
        let mut rx = [0.0; MAX_STATE];
        for t in 1..=n {
            // 2Q(x_t − x_g) + F_xᵀ λ_{t+1} − λ_t (t < N), Φ_x − λ_N (t = N).
            for i in 0..nx {
                let mut s = -self.lam[(t - 1) * nx + i];
                if t < n {
                    s += lq.g[t * k + i];
                    let a = &lq.a[t].as_slice()[i * nx..(i + 1) * nx];
                    for (aci, l) in a.iter().zip(&self.lam[t * nx..(t + 1) * nx]) {
                        s += aci * l;
                    }
                } else {
                    s += lq.g_n[i];
                }
                rx[i] = s;
            }
            for (j, c) in lq.cons.iter().enumerate() {
                if c.step != t {
                    continue;
                }
                for r in 0..c.dim {
                    for i in 0..nx {
                        rx[i] += lq.c_jac[j][(r, i)] * self.nu[c.offset + r];
                    }
                }
            }
            // −Gᵀμ, and complementarity: μ_r g_r = 0 (g_r ≥ 0 is in the
            // violation).
            for r in t * lq.path..(t + 1) * lq.path {
                let (mu, g) = (self.mu[r], &lq.path_jac[r * nx..(r + 1) * nx]);
                for i in 0..nx {
                    rx[i] -= g[i] * mu;
                }
                worst = max_nan(worst, mu * positive_part(lq.path_val[r]));
            }
            if t < n {
                let first = lq.stage_base() + t * lq.stage;
                for r in first..first + lq.stage {
                    let mu = self.mu[r];
                    let h = &lq.stage_jac[(r - lq.stage_base()) * k..];
                    for i in 0..nx {
                        rx[i] -= h[i] * mu;
                    }
                }
            }
            worst = max_nan(worst, max_abs(&rx[..nx]));
        }
        worst / scale
    }

    /// H_t and H_N: the Hessian of the Lagrangian at the current iterate and
    /// multipliers (or its Gauss–Newton part diag(2Q, 2R)).
    fn build_hessians(&mut self, ocp: &Ocp) {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        let plant = &ocp.model;
        let lq = &mut self.lq;
        let exact = self.settings.exact_hessian && self.kkt <= self.exact_kkt;
        let ready = std::mem::take(&mut self.hessians_ready);
        for t in 0..n {
            let h = &mut lq.h[t];
            let lam = &self.lam[t * nx..(t + 1) * nx];
            if ready {
                // Σ λᵀ∇²F from `linearize`.
            } else if exact && lam.iter().any(|&v| v != 0.0) {
                weighted_hessian(&ocp.model, t, self.traj.x(t), self.traj.u(t), lam, h);
            } else {
                h.fill(0.0);
            }
            // The diagonal through the column-major slice: nalgebra's
            // (row, column) indexing checks both and was most of this loop in
            // V8's code (chain5's SQP in headless Chromium, perf).
            let (k, h) = (nx + nu, h.as_mut_slice());
            for i in 0..nx {
                h[i * k + i] += 2.0 * ocp.q[i];
            }
            for i in 0..nu {
                h[(nx + i) * k + nx + i] += 2.0 * ocp.r[i];
            }
        }
        lq.h_n.fill(0.0);
        if let Some(w) = ocp.terminal_weight {
            for i in 0..nx {
                lq.h_n[(i, i)] = 2.0 * w;
            }
        }
        if !exact {
            return;
        }
        for (j, c) in ocp.constraints.iter().enumerate() {
            let r = lq.cons[j];
            let nu_j = &self.nu[r.offset..r.offset + r.dim];
            if nu_j.iter().all(|&v| v == 0.0) {
                continue;
            }
            c.weighted_hessian(plant, self.traj.x(c.step), nu_j, &mut self.chess);
            let h = if c.step == n {
                &mut lq.h_n
            } else {
                &mut lq.h[c.step]
            };
            for a in 0..nx {
                for b in 0..nx {
                    h[(a, b)] += self.chess[(a, b)];
                }
            }
        }
        // −Σ μ_r ∇²g_r, from ℒ's −μᵀg.
        let p = lq.path;
        let mut w = [0.0; crate::problem::path::MAX_PATH_ROWS];
        for t in 1..=n {
            let mu = &self.mu[t * p..(t + 1) * p];
            if mu.iter().all(|&v| v == 0.0) {
                continue;
            }
            for (w, m) in w.iter_mut().zip(mu) {
                *w = -m;
            }
            ocp.path_weighted_hessian(t, self.traj.x(t), &w[..p], &mut self.chess);
            let h = if t == n { &mut lq.h_n } else { &mut lq.h[t] };
            for a in 0..nx {
                for b in 0..nx {
                    h[(a, b)] += self.chess[(a, b)];
                }
            }
        }
        // −Σ μ_r ∇²h_r of the stage rows, over (x, u).
        let (s, nz) = (lq.stage, nx + nu);
        let mut w = [0.0; crate::problem::contact_force::MAX_STAGE_ROWS];
        for t in (0..n).filter(|_| s > 0) {
            let first = lq.stage_base() + t * s;
            let mu = &self.mu[first..first + s];
            if mu.iter().all(|&v| v == 0.0) {
                continue;
            }
            for (w, m) in w.iter_mut().zip(mu) {
                *w = -m;
            }
            let (x, u) = (self.traj.x(t), self.traj.u(t));
            ocp.stage_weighted_hessian(t, x, u, &w[..s], &mut self.shess);
            for a in 0..nz {
                for b in 0..nz {
                    lq.h[t][(a, b)] += self.shess[(a, b)];
                }
            }
        }
    }

    /// J of `trial`, with its defects and constraint residuals written to
    /// `trial_d`, `trial_c`. A `rolled_out` trial (the feedback one) was
    /// made by the step itself, x_{t+1} = F(x_t, u_t) with the very
    /// operations used here, so its defects are exactly zero and the second
    /// rollout is skipped (a non-finite rollout still gives a non-finite J).
    fn evaluate_trial(&mut self, ocp: &Ocp, rolled_out: bool) -> f64 {
        let (nx, n) = (ocp.nx(), ocp.steps);
        let plant = &ocp.model;
        let traj = &self.trial;
        if rolled_out {
            self.trial_d.fill(0.0);
        } else {
            for t in 0..n {
                ocp.model
                    .step(t, traj.x(t), traj.u(t), &mut self.next[..nx]);
                let x1 = traj.x(t + 1);
                for i in 0..nx {
                    self.trial_d[t * nx + i] = self.next[i] - x1[i];
                }
            }
        }
        for (j, c) in ocp.constraints.iter().enumerate() {
            let r = self.lq.cons[j];
            c.eval(
                plant,
                traj.x(c.step),
                &mut self.trial_c[r.offset..r.offset + r.dim],
            );
        }
        let p = self.lq.path;
        for t in 1..=n {
            if p == 0 {
                break;
            }
            ocp.path_eval(t, traj.x(t), &mut self.trial_g[t * p..(t + 1) * p]);
        }
        let (s, base) = (self.lq.stage, self.lq.stage_base());
        for t in (0..n).filter(|_| s > 0) {
            let i = base + t * s;
            ocp.stage_eval(t, traj.x(t), traj.u(t), &mut self.trial_g[i..i + s]);
        }
        ocp.cost(&traj.xs, &traj.us)
    }

    /// φ at the trial point, multipliers at step `alpha`; +∞ if its ℓ1
    /// violation exceeds θ_max. `rolled_out`: see [`Self::evaluate_trial`].
    fn trial_merit(&mut self, ocp: &Ocp, alpha: f64, rolled_out: bool) -> f64 {
        let j = self.evaluate_trial(ocp, rolled_out);
        for i in self.lq.path..self.trial_e.len() {
            let s = self.slack[i] + alpha * (self.slack_qp[i] - self.slack[i]);
            self.trial_e[i] = s - self.trial_g[i];
        }
        let theta: f64 = self
            .trial_d
            .iter()
            .chain(&self.trial_c)
            .map(|v| v.abs())
            .sum::<f64>()
            + path_l1(self.lq.path, &self.trial_g);
        if theta.is_nan() || theta > self.theta_max {
            return f64::INFINITY;
        }
        let y = self.multipliers_along();
        let r = [&self.trial_d[..], &self.trial_c, &self.trial_e];
        self.merit.value(j, r, &y, alpha)
    }

    /// The feedback trial: the QP policy closed around the nonlinear
    /// dynamics, ũ_t = u_t + α δu_t + K_t (x̃_t − x_t − α δx_t),
    /// x̃_{t+1} = F(x̃_t, ũ_t) from x̃_0 = x_0, clamped into the box. It agrees
    /// with the linear trial to first order in α p and has no defects.
    fn set_trial_feedback(&mut self, ocp: &Ocp, alpha: f64) {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        self.trial.xs[..nx].copy_from_slice(&self.traj.xs[..nx]);
        let mut e = [0.0; MAX_STATE];
        for t in 0..n {
            for i in 0..nx {
                e[i] = self.trial.xs[t * nx + i]
                    - self.traj.xs[t * nx + i]
                    - alpha * self.dx[t * nx + i];
            }
            let k = self.ric.gain(t);
            for i in 0..nu {
                let mut v = self.traj.us[t * nu + i] + alpha * self.du[t * nu + i];
                for c in 0..nx {
                    v += k[(i, c)] * e[c];
                }
                self.trial.us[t * nu + i] = v;
            }
            ocp.project_controls(&mut self.trial.us[t * nu..(t + 1) * nu]);
            let (done, rest) = self.trial.xs.split_at_mut((t + 1) * nx);
            ocp.model.step(
                t,
                &done[t * nx..],
                &self.trial.us[t * nu..(t + 1) * nu],
                &mut rest[..nx],
            );
        }
        if let (Some(lim), true) = (&ocp.umax, alpha == 1.0) {
            // Fixed components have zero gain rows, so they sit on their bound.
            for (r, s) in self.side.iter().enumerate() {
                if *s != 0 {
                    debug_assert!((self.trial.us[r] - f64::from(*s) * lim[r % nu]).abs() < 1e-9);
                }
            }
        }
    }

    /// The multipliers of the merit, with the QP's.
    fn multipliers_along(&self) -> Multipliers<'_> {
        Multipliers {
            lam: &self.lam,
            nu: &self.nu,
            mu: &self.mu,
            lam_qp: &self.lam_qp,
            nu_qp: &self.nu_qp,
            mu_qp: &self.mu_qp,
        }
    }

    /// The path rows after a QP solve: μ⁺ = max(0, μ − ρ(g + Gδx)), the
    /// QP's s⁺ = max(0, g + Gδx), and the merit's current slack
    /// s = max(0, g − μ/ρ_φ) (max(0, g) while ρ_φ = 0) with its residual
    /// s − g (merit.rs).
    fn path_after_qp(&mut self) {
        let (lq, rho) = (&mut self.lq, self.settings.qp_penalty);
        let penalty = self.merit.penalty;
        for i in lq.path..self.mu.len() {
            let c = lq.path_step(i, &self.dx, &self.du);
            self.mu_qp[i] = positive_part(lq.path_ref[i] - rho * c);
            self.slack_qp[i] = positive_part(c);
            let g = lq.path_val[i];
            self.slack[i] = if penalty > 0.0 {
                positive_part(g - self.mu[i] / penalty)
            } else {
                positive_part(g)
            };
            lq.path_res[i] = self.slack[i] - g;
        }
    }

    /// How much φ(α) may exceed φ(0) + η α Dφ: the nonmonotone reference
    /// max(φ of the current and the remembered iterates) − φ(0), at most
    /// `nonmonotone_slack` · J (settings.rs says why both).
    fn nonmonotone_allowance(&self, phi0: f64) -> f64 {
        let reference = self.merit_history.iter().fold(phi0, |a, &b| a.max(b));
        (reference - phi0).min(self.settings.nonmonotone_slack * self.cost.abs())
    }

    /// Puts φ of the iterate being left into the ring of the last
    /// `nonmonotone_memory`.
    fn remember_merit(&mut self, phi: f64) {
        let memory = self.settings.nonmonotone_memory;
        if memory == 0 {
            return;
        }
        if self.merit_history.len() < memory {
            self.merit_history.push(phi);
        } else {
            self.merit_history[self.history_next] = phi;
        }
        self.history_next = (self.history_next + 1) % memory;
    }

    /// trial = current + α p (p = (dx, du)), kept in the box; components in
    /// the working set land exactly on their bound at α = 1.
    fn set_trial(&mut self, ocp: &Ocp, alpha: f64) {
        for (o, (a, b)) in self
            .trial
            .xs
            .iter_mut()
            .zip(self.traj.xs.iter().zip(&self.dx))
        {
            *o = a + alpha * b;
        }
        for (o, (a, b)) in self
            .trial
            .us
            .iter_mut()
            .zip(self.traj.us.iter().zip(&self.du))
        {
            *o = a + alpha * b;
        }
        ocp.project_controls(&mut self.trial.us);
        if let (Some(lim), true) = (&ocp.umax, alpha == 1.0) {
            let nu = ocp.nu();
            for (r, s) in self.side.iter().enumerate() {
                if *s != 0 {
                    self.trial.us[r] = f64::from(*s) * lim[r % nu];
                }
            }
        }
    }
}

/// Stage s's defects d_s = F(x_s, u_s) − x_{s+1} (F in `next`) and cost
/// gradient into `lq`, max |d_s| into `viol`.
#[inline(always)]
fn stage_terms(
    ocp: &Ocp,
    traj: &Trajectory,
    s: usize,
    next: &[f64],
    lq: &mut LqProblem,
    viol: &mut f64,
) {
    let (nx, nu) = (traj.nx, traj.nu);
    let k = nx + nu;
    // Each slice cut to its length once, so the loops carry no bounds checks.
    let (next, x1) = (&next[..nx], traj.x(s + 1));
    let (d, g) = (
        &mut lq.d[s * nx..(s + 1) * nx],
        &mut lq.g[s * k..(s + 1) * k],
    );
    for i in 0..nx {
        let di = next[i] - x1[i];
        d[i] = di;
        *viol = max_nan(*viol, di.abs());
    }
    let (x, u) = (traj.x(s), traj.u(s));
    for i in 0..nx {
        g[i] = 2.0 * ocp.q[i] * (x[i] - ocp.goal[i]);
    }
    for i in 0..nu {
        g[nx + i] = 2.0 * ocp.r[i] * u[i];
    }
}

/// Σ (−g)₊ over the path rows of steps 1 … N (flat, P per step) and the
/// stage rows after them.
fn path_l1(p: usize, g: &[f64]) -> f64 {
    g.iter().skip(p).map(|v| positive_part(-v)).sum()
}

fn non_finite(what: &str) -> Status {
    Status::Diverged(format!("non-finite {what}"))
}

impl Method for Sqp {
    fn name(&self) -> &'static str {
        "sqp"
    }

    fn start(
        &mut self,
        ocp: &Ocp,
        guess: &Trajectory,
        multipliers: Option<&super::Multipliers>,
    ) -> Result<(), Status> {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        if guess.us.len() != n * nu || !guess.us.iter().all(|v| v.is_finite()) {
            return Err(Status::Stalled(format!(
                "initial guess has {} finite controls, expected {}",
                guess.us.len(),
                n * nu
            )));
        }
        self.traj.us.copy_from_slice(&guess.us);
        ocp.project_controls(&mut self.traj.us);
        if guess.xs.len() == (n + 1) * nx && guess.xs.iter().all(|v| v.is_finite()) {
            self.traj.xs.copy_from_slice(&guess.xs);
            self.traj.xs[..nx].copy_from_slice(&ocp.x0);
        } else {
            self.traj.rollout(ocp);
        }
        match multipliers {
            Some(m) => {
                self.lam.copy_from_slice(&m.costates);
                self.nu.copy_from_slice(&m.constraints);
                self.mu.fill(0.0);
                if m.path.len() == self.mu.len() {
                    self.mu.copy_from_slice(&m.path);
                }
            }
            None => {
                self.lam.fill(0.0);
                self.nu.fill(0.0);
                self.mu.fill(0.0);
            }
        }
        self.delta = 0.0;
        self.merit = Merit::new(self.settings.merit);
        self.soc_steps = 0;
        self.feedback_steps = 0;
        self.merit_history.clear();
        self.history_next = 0;
        active_set::initial_side(ocp, &self.traj.us, &mut self.side);
        self.linearize(ocp);
        // Each path row starts in the piece its multiplier and value put it
        // in (with μ = 0: where it is violated).
        for i in self.lq.path..self.mu.len() {
            let g = self.lq.path_val[i];
            self.lq.path_on[i] = self.mu[i] - self.settings.qp_penalty * g > 0.0;
        }
        let theta0: f64 = self
            .lq
            .d
            .iter()
            .chain(&self.lq.c_val)
            .map(|v| v.abs())
            .sum::<f64>()
            + path_l1(self.lq.path, &self.lq.path_val);
        self.theta_max = self.settings.violation_cap * theta0.max(1.0);
        if !(self.cost.is_finite() && self.violation.is_finite()) {
            return Err(non_finite("initial guess (cost or defects)"));
        }
        Ok(())
    }

    fn compute_direction(&mut self, ocp: &Ocp) -> Result<(), Status> {
        self.build_hessians(ocp);
        self.lq.nu_ref.copy_from_slice(&self.nu);
        self.lq.path_ref.copy_from_slice(&self.mu);
        // Over the slices: nalgebra's element iterator cost 3.5 % of a
        // chain5 solve here (callgrind).
        if !self.lq.h.iter().all(|h| all_finite(h.as_slice())) {
            return Err(non_finite("Hessian of the Lagrangian"));
        }
        self.alpha_max = active_set::solve(
            ocp,
            &self.settings,
            &self.traj.us,
            &mut self.side,
            &mut self.lq,
            &mut self.ric,
            &mut self.delta,
        )?;
        self.dx.copy_from_slice(&self.ric.dx);
        self.du.copy_from_slice(&self.ric.du);
        self.lam_qp.copy_from_slice(&self.ric.lam);
        self.nu_qp.copy_from_slice(&self.ric.nu);
        if ![&self.dx, &self.du, &self.lam_qp, &self.nu_qp]
            .iter()
            .all(|v| all_finite(v))
        {
            return Err(non_finite("QP step"));
        }
        self.path_after_qp();
        // A copy of the merit (plain data), so that `multipliers_along` may
        // borrow the rest of `self`.
        let mut merit = self.merit;
        self.dphi = merit.slope(
            &self.lq,
            &self.dx,
            &self.du,
            &self.multipliers_along(),
            self.delta,
        );
        self.merit = merit;
        Ok(())
    }

    fn try_step(&mut self, ocp: &Ocp) -> Result<f64, Status> {
        let s = self.settings;
        let y = self.multipliers_along();
        let r = [&self.lq.d[..], &self.lq.c_val, &self.lq.path_res];
        let phi0 = self.merit.value(self.cost, r, &y, 0.0);
        // Rounding of a sum of N terms; below it φ cannot tell steps apart.
        let rounding = 1e-12 * (1.0 + phi0.abs());
        let slack = rounding + self.nonmonotone_allowance(phi0);
        let mut alpha = self.alpha_max;
        let mut accepted = false;
        let mut first = true;
        while alpha >= s.min_step {
            self.set_trial(ocp, alpha);
            let phi = self.trial_merit(ocp, alpha, false);
            if phi.is_finite() && phi <= phi0 + s.armijo * alpha * self.dphi + slack {
                accepted = true;
                break;
            }
            if s.feedback_trial {
                self.set_trial_feedback(ocp, alpha);
                let phi = self.trial_merit(ocp, alpha, true);
                if phi.is_finite() && phi <= phi0 + s.armijo * alpha * self.dphi + slack {
                    accepted = true;
                    self.feedback_steps += 1;
                    break;
                }
            }
            if first && alpha == 1.0 && self.merit.kind == MeritKind::L1 && phi.is_finite() {
                // Second-order correction: the same QP with constraint values
                // c(z) + c(z + p) (so that it targets c(z + p + p̂) ≈ 0).
                for (d, e) in self.lq.d.iter_mut().zip(&self.trial_d) {
                    *d += e;
                }
                for (c, e) in self.lq.c_val.iter_mut().zip(&self.trial_c) {
                    *c += e;
                }
                if self.ric.solve(&self.lq, s.qp_penalty, self.delta).is_ok()
                    && active_set::inside_box(ocp, &self.traj.us, &self.side, &self.ric.du)
                {
                    std::mem::swap(&mut self.dx, &mut self.ric.dx);
                    std::mem::swap(&mut self.du, &mut self.ric.du);
                    self.set_trial(ocp, 1.0);
                    let phi = self.trial_merit(ocp, 1.0, false);
                    if phi.is_finite() && phi <= phi0 + s.armijo * self.dphi + rounding {
                        accepted = true;
                        self.soc_steps += 1;
                        break;
                    }
                    // Back to the plain step for backtracking.
                    std::mem::swap(&mut self.dx, &mut self.ric.dx);
                    std::mem::swap(&mut self.du, &mut self.ric.du);
                }
            }
            first = false;
            alpha *= s.backtrack;
        }
        if !accepted {
            return Err(Status::Stalled(format!(
                "line search on the merit function failed (slope {:.3e}, violation {:.3e})",
                self.dphi, self.violation
            )));
        }
        // Levenberg–Marquardt-like control of δ: a full step means the model
        // is trusted, one cut below ¼ that it is not; α = ½ or ¼ says too
        // little to move δ either way.
        if alpha == 1.0 {
            self.delta = if self.delta / s.reg_growth >= s.reg_min {
                self.delta / s.reg_growth
            } else {
                0.0
            };
        } else if alpha < 0.25 {
            self.delta = (self.delta * s.reg_growth).max(s.reg_min);
        }
        self.remember_merit(phi0);
        std::mem::swap(&mut self.traj, &mut self.trial);
        for (l, q) in self.lam.iter_mut().zip(&self.lam_qp) {
            *l += alpha * (q - *l);
        }
        for (l, q) in self.nu.iter_mut().zip(&self.nu_qp) {
            *l += alpha * (q - *l);
        }
        for (l, q) in self.mu.iter_mut().zip(&self.mu_qp) {
            *l += alpha * (q - *l);
        }
        self.linearize(ocp);
        Ok(alpha)
    }

    fn converged(&self, _: &Ocp) -> bool {
        self.violation <= self.settings.terminal_tolerance && self.kkt <= self.settings.tolerance
    }

    fn measures(&self) -> Measures {
        Measures {
            cost: self.cost,
            violation: self.violation,
            kkt: self.kkt,
            regularization: self.delta,
        }
    }

    fn trajectory(&self) -> &Trajectory {
        &self.traj
    }

    fn max_iterations(&self) -> usize {
        self.settings.max_iterations
    }
    fn kkt_measure(&self) -> (&'static str, f64) {
        ("lagrangian_gradient", self.settings.tolerance)
    }
    fn multipliers(&self, _: &Ocp) -> Option<super::Multipliers> {
        Some(super::Multipliers {
            costates: self.lam.clone(),
            constraints: self.nu.clone(),
            path: self.mu.clone(),
        })
    }
}

#[cfg(test)]
mod tests;
