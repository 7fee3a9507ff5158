//! Stabilised (closed-loop) shooting: the optimisation variables are
//! feed-forward torques v_t, and the applied torque is
//!
//! ```text
//!     u_t = v_t + K_t (x_t − x̄_t)
//! ```
//!
//! about a centre trajectory x̄. Two choices of K_t:
//!
//! * LQR ([`Gains::riccati`], the default): the time-varying Riccati gains
//!   of the Gauss–Newton model of J_A linearised about the current
//!   trajectory, re-made whenever the solver re-centres;
//! * PD ([`Gains::linearise_pd`]): K_t = ∂u_PD/∂x at x̄_t, the linearisation
//!   of the computed-torque PD law (report §III.b) that produced the guess.
//!   Along x̄ the linearised closed loop is δq̈ = −K_p δq − K_v δq̇, which
//!   damps perturbations but knows nothing of the terminal constraint; it
//!   was not enough for swingup2 and chain5.
//!
//! Either way perturbations of v_s no longer grow like e^{+λ(t−s)} through
//! the unstable upright equilibrium (from the PD guess the open-loop
//! ∂x_N/∂u_0 on swingup2 is ~7e5 and on chain5 beyond 1e15). For every v
//! there is exactly one trajectory and one u, and back, so the problem is
//! unchanged: this is a change of variables (a nonlinear preconditioner), in
//! the spirit of the closed-loop forward pass of DDP (Mayne 1966) and of
//! stabilised multiple shooting. Under torque limits the fed-back
//! components are clamped in the rollout (see [`Gains::control`]), which
//! makes the map piecewise smooth; the solver only stops where no
//! fed-back torque is clamped, where it is a local bijection again.
//!
//! The costate sweep for x_{t+1} = F(x_t, v_t + K_t(x_t − x̄_t)) with running
//! cost uᵀRu picks up the feedback through ℓ̃_x = 2K_tᵀRu_t and
//! F̃_x = F_x + F_u K_t:
//!
//! ```text
//!     g_t = ∂J_A/∂v_t = 2R u_t + F_uᵀ λ_{t+1}            (the same H_u)
//!     λ_t = ℓ_x + F_xᵀ λ_{t+1} + K_tᵀ g_t + ∂P/∂x_t
//! ```
//!
//! so where g = 0 the closed-loop costate equals the open-loop one and the
//! KKT conditions in u and in v coincide.

use crate::model::dynamics::inverse_dynamics;
use crate::model::{MAX_LINKS, MAX_STATE};
use crate::numeric::dense::{cholesky, cholesky_solve, gemm_nn, gemm_tn};
use crate::numeric::dual::Dual;
use crate::problem::{Ocp, PdGains};
use crate::solver::kkt::ACTIVE_TOL;
use nalgebra::DMatrix;

/// Time-varying gains K_t (n × 2n, row-major per step) about x̄, and (after
/// [`Gains::riccati`]) the inverses of the Riccati pass's control Hessians
/// H_t, the block-diagonal preconditioner of the v-variables.
pub struct Gains {
    pub k: Vec<f64>,
    pub xref: Vec<f64>,
    /// H_t⁻¹ (n × n, per step), valid when `has_hinv`.
    pub hinv: Vec<f64>,
    pub has_hinv: bool,
    /// Per (t, i): u_t,i was at a torque limit when the gains were made, so
    /// its row of K_t is zero and u_t,i = v_t,i (the box is a box in v
    /// there). The other components are clamped in the rollout, see
    /// [`control`](Self::control).
    pub active: Vec<bool>,
    /// The torque limits (empty without).
    umax: Vec<f64>,
    ws: RiccatiWorkspace,
}

/// Riccati scratch, allocated once.
struct RiccatiWorkspace {
    p: DMatrix<f64>,
    pa: DMatrix<f64>,
    pb: DMatrix<f64>,
    h: DMatrix<f64>,
    g: DMatrix<f64>,
    kt: DMatrix<f64>,
    cjac: DMatrix<f64>,
    chol: DMatrix<f64>,
    hinv: DMatrix<f64>,
}

impl Gains {
    pub fn new(ocp: &Ocp) -> Self {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        Gains {
            k: vec![0.0; n * nu * nx],
            xref: vec![0.0; (n + 1) * nx],
            hinv: vec![0.0; n * nu * nu],
            has_hinv: false,
            active: vec![false; n * nu],
            umax: ocp.umax.clone().unwrap_or_default(),
            ws: RiccatiWorkspace {
                p: DMatrix::zeros(nx, nx),
                pa: DMatrix::zeros(nx, nx),
                pb: DMatrix::zeros(nx, nu),
                h: DMatrix::zeros(nu, nu),
                g: DMatrix::zeros(nu, nx),
                kt: DMatrix::zeros(nu, nx),
                cjac: DMatrix::zeros(nx, nx),
                chol: DMatrix::zeros(nu, nu),
                hinv: DMatrix::zeros(nu, nu),
            },
        }
    }

    /// Adds the Gauss–Newton Hessian of the stage-`t` terms of J_A to `p`:
    /// 2Q, ρ CᵀC of every constraint at step t, and 2wI for a soft terminal.
    /// (The constraints' own curvature Σ(ν + ρc)_r∇²c_r is left out: it can
    /// be indefinite, and L-BFGS picks it up.)
    fn add_stage_hessian(&mut self, ocp: &Ocp, rho: f64, q_reg: f64, t: usize, x: &[f64]) {
        let nx = ocp.nx();
        let ws = &mut self.ws;
        for i in 0..nx {
            ws.p[(i, i)] += 2.0 * ocp.q[i] + q_reg;
        }
        if t == ocp.steps {
            if let Some(w) = ocp.terminal_weight {
                for i in 0..nx {
                    ws.p[(i, i)] += 2.0 * w;
                }
            }
        }
        for c in ocp.constraints.iter().filter(|c| c.step == t) {
            let m = c.dim();
            c.jacobian(&ocp.model, x, &mut ws.cjac);
            for a in 0..nx {
                for b in 0..nx {
                    let mut s = 0.0;
                    for r in 0..m {
                        s += ws.cjac[(r, a)] * ws.cjac[(r, b)];
                    }
                    ws.p[(a, b)] += rho * s;
                }
            }
        }
    }

    /// Time-varying LQR gains on the linearisation about the trajectory
    /// (`xs`, with open-loop Jacobians A_t = F_x, B_t = F_u in `fx`, `fu`):
    /// the Gauss–Newton quadratic model of J_A (stage Hessians 2R on u; 2Q,
    /// ρCᵀC at constrained steps and `q_reg`·I on x) solved by the discrete
    /// Riccati recursion (Kalman 1960; the backward pass of iLQR, Li &
    /// Todorov 2004):
    ///
    /// ```text
    ///     P_N = ρ C_NᵀC_N (+ 2wI) + q_reg I
    ///     H_t = 2R + B_tᵀP_{t+1}B_t,   K_t = −H_t⁻¹ B_tᵀP_{t+1}A_t
    ///     P_t = Q̃_t + A_tᵀP_{t+1}A_t + (B_tᵀP_{t+1}A_t)ᵀ K_t
    /// ```
    ///
    /// Why these gains: under u = v + K δx the quadratic model becomes
    /// Σ_t (δv_t − k_t)ᵀ H_t (δv_t − k_t)/2 + const (the value-function
    /// decomposition of DDP, Jacobson & Mayne 1970): its Hessian in v is
    /// block diagonal, diag(H_t), so H₀ = diag(H_t)⁻¹ in L-BFGS is the
    /// Gauss–Newton step at the centre, and what is left for the quasi-Newton
    /// pairs is the dynamics' own curvature and the drift away from the centre.
    /// Returns false (gains unchanged) if some H_t is not positive definite
    /// or a value is not finite.
    #[allow(clippy::too_many_arguments)]
    pub fn riccati(
        &mut self,
        ocp: &Ocp,
        rho: f64,
        q_reg: f64,
        mu: f64,
        xs: &[f64],
        us: &[f64],
        fx: &[DMatrix<f64>],
        fu: &[DMatrix<f64>],
    ) -> bool {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        for (k, a) in self.active.iter_mut().enumerate() {
            *a = !self.umax.is_empty() && {
                let lim = self.umax[k % nu];
                us[k].abs() >= lim - ACTIVE_TOL * lim.max(1.0)
            };
        }
        self.ws.p.fill(0.0);
        self.add_stage_hessian(ocp, rho, q_reg, n, &xs[n * nx..]);
        for t in (0..n).rev() {
            let ws = &mut self.ws;
            let (a, b) = (fx[t].as_slice(), fu[t].as_slice());
            // The crate's kernels, not nalgebra's products: nalgebra hands
            // those with every dimension above 5 to matrixmultiply, whose x86
            // kernels sum in their own order and fuse multiply-adds where the
            // CPU has FMA, so chain5's gains, and then its adjoint solve,
            // would differ between the native build and the page's wasm.
            let p = ws.p.as_slice();
            gemm_nn((nx, nx, nx), 0.0, p, nx, a, nx, ws.pa.as_mut_slice(), nx);
            gemm_nn((nx, nx, nu), 0.0, p, nx, b, nx, ws.pb.as_mut_slice(), nx);
            let (pa, pb) = (ws.pa.as_slice(), ws.pb.as_slice());
            let (h, g) = (ws.h.as_mut_slice(), ws.g.as_mut_slice());
            gemm_tn((nx, nu, nu), 1.0, b, nx, pb, nx, 0.0, h, nu);
            gemm_tn((nx, nu, nx), 1.0, b, nx, pa, nx, 0.0, g, nu);
            for i in 0..nu {
                ws.h[(i, i)] += 2.0 * ocp.r[i] * (1.0 + mu);
            }
            // A control held at its limit is not fed back: with its row of
            // G and its coupling in H removed, K's row is zero and the rest
            // is the LQR of the free controls (P then sees only those).
            for i in 0..nu {
                if self.active[t * nu + i] {
                    for j in 0..nx {
                        ws.g[(i, j)] = 0.0;
                    }
                    for j in 0..nu {
                        if j != i {
                            ws.h[(i, j)] = 0.0;
                            ws.h[(j, i)] = 0.0;
                        }
                    }
                }
            }
            // Symmetrise against rounding, then invert (n ≤ 8).
            symmetrise(&mut ws.h);
            ws.chol.copy_from(&ws.h);
            if !cholesky(&mut ws.chol, nu) {
                return false;
            }
            // H⁻¹ by columns, symmetrised (it is L-BFGS's H₀ block).
            ws.hinv.fill(0.0);
            for j in 0..nu {
                let col = &mut ws.hinv.as_mut_slice()[j * nu..(j + 1) * nu];
                col[j] = 1.0;
                cholesky_solve(&ws.chol, nu, col);
            }
            symmetrise(&mut ws.hinv);
            let (hinv, g) = (ws.hinv.as_slice(), ws.g.as_slice());
            gemm_nn((nu, nu, nx), 0.0, hinv, nu, g, nu, ws.kt.as_mut_slice(), nu);
            ws.kt.neg_mut();
            let kt = &mut self.k[t * nu * nx..(t + 1) * nu * nx];
            for i in 0..nu {
                for j in 0..nx {
                    kt[i * nx + j] = ws.kt[(i, j)];
                }
            }
            let hi = &mut self.hinv[t * nu * nu..(t + 1) * nu * nu];
            for i in 0..nu {
                for j in 0..nu {
                    hi[i * nu + j] = ws.hinv[(i, j)];
                }
            }
            // P_t = Q̃_t + AᵀPA + GᵀK, symmetrised (AᵀPA into P, then GᵀK
            // added on: P no longer feeds this step's products).
            let (pa, g, kt) = (ws.pa.as_slice(), ws.g.as_slice(), ws.kt.as_slice());
            let p = ws.p.as_mut_slice();
            gemm_tn((nx, nx, nx), 1.0, a, nx, pa, nx, 0.0, p, nx);
            gemm_tn((nu, nx, nx), 1.0, g, nu, kt, nu, 1.0, p, nx);
            symmetrise(&mut ws.p);
            if t > 0 {
                self.add_stage_hessian(ocp, rho, q_reg, t, &xs[t * nx..(t + 1) * nx]);
            }
        }
        if !(self.k.iter().all(|v| v.is_finite()) && self.hinv.iter().all(|v| v.is_finite())) {
            return false;
        }
        self.xref.copy_from_slice(xs);
        self.has_hinv = true;
        true
    }

    /// d = H₀ g with H₀ = diag(H_t⁻¹) (see [`riccati`](Self::riccati)).
    pub fn precondition(&self, nu: usize, g: &[f64], d: &mut [f64]) {
        for (t, (gt, dt)) in g.chunks_exact(nu).zip(d.chunks_exact_mut(nu)).enumerate() {
            let hi = &self.hinv[t * nu * nu..(t + 1) * nu * nu];
            for i in 0..nu {
                let mut s = 0.0;
                for j in 0..nu {
                    s += hi[i * nu + j] * gt[j];
                }
                dt[i] = s;
            }
        }
    }

    /// K_t = ∂/∂x [ID(q, q̇, K_p(q_g − q) + K_v(q̇_g − q̇))] at every x̄_t, by
    /// forward-mode AD through the inverse dynamics.
    pub fn linearise_pd(&mut self, ocp: &Ocp, gains: PdGains, xref: &[f64]) {
        type D = Dual<f64, MAX_STATE>;
        let (nx, nu) = (ocp.nx(), ocp.nu());
        self.xref.copy_from_slice(xref);
        self.has_hinv = false;
        // The PD law drives every coordinate; a character's root is not
        // actuated, so it has none and runs open loop.
        let Some(d) = ocp.model.chain() else {
            self.k.fill(0.0);
            return;
        };
        let (n, chain) = (d.n(), &d.chain);
        for t in 0..ocp.steps {
            let x = &xref[t * nx..(t + 1) * nx];
            let mut q = [D::constant(0.0); MAX_LINKS];
            let mut qd = [D::constant(0.0); MAX_LINKS];
            let mut qdd = [D::constant(0.0); MAX_LINKS];
            let mut u = [D::constant(0.0); MAX_LINKS];
            for i in 0..n {
                q[i] = D::var(x[i], i);
                qd[i] = D::var(x[n + i], n + i);
            }
            for i in 0..n {
                qdd[i] = (D::constant(ocp.goal[i]) - q[i]) * gains.kp
                    + (D::constant(ocp.goal[n + i]) - qd[i]) * gains.kv;
            }
            inverse_dynamics::<_, { crate::model::MAX_LINKS }>(
                chain,
                &q[..n],
                &qd[..n],
                &qdd[..n],
                chain.gravity,
                &mut u[..n],
            );
            let kt = &mut self.k[t * nu * nx..(t + 1) * nu * nx];
            for i in 0..nu {
                for j in 0..nx {
                    kt[i * nx + j] = u[i].eps[j];
                }
            }
        }
    }

    /// u_t = v_t + K_t (x_t − x̄_t), clamped into the torque box on the
    /// components that are not `active` (the active ones are u = v, kept in
    /// the box by the projection of v).
    #[inline]
    pub fn control(&self, t: usize, nx: usize, x: &[f64], v: &[f64], u: &mut [f64]) {
        let nu = v.len();
        let kt = &self.k[t * nu * nx..(t + 1) * nu * nx];
        let xr = &self.xref[t * nx..(t + 1) * nx];
        for i in 0..nu {
            let mut s = v[i];
            for j in 0..nx {
                s += kt[i * nx + j] * (x[j] - xr[j]);
            }
            if !self.umax.is_empty() && !self.active[t * nu + i] {
                s = s.clamp(-self.umax[i], self.umax[i]);
            }
            u[i] = s;
        }
    }

    /// Whether u_t,i is fed back but clamped: then ∂u_t,i/∂(v, x) = 0.
    #[inline]
    pub fn saturated(&self, k: usize, u: f64) -> bool {
        !self.umax.is_empty() && !self.active[k] && u.abs() >= self.umax[k % self.umax.len()]
    }

    /// Number of saturated components of `us` (see [`saturated`](Self::saturated)).
    pub fn count_saturated(&self, us: &[f64]) -> usize {
        us.iter()
            .enumerate()
            .filter(|&(k, &u)| self.saturated(k, u))
            .count()
    }

    /// Projects the active components of `v` into the box (the others are
    /// clamped in the rollout instead).
    pub fn project(&self, v: &mut [f64]) {
        if self.umax.is_empty() {
            return;
        }
        let nu = self.umax.len();
        for (k, x) in v.iter_mut().enumerate() {
            if self.active[k] {
                let l = self.umax[k % nu];
                *x = x.clamp(-l, l);
            }
        }
    }

    /// λ += K_tᵀ g_t.
    #[inline]
    pub fn add_transpose(&self, t: usize, nx: usize, g: &[f64], lam: &mut [f64]) {
        let nu = g.len();
        let kt = &self.k[t * nu * nx..(t + 1) * nu * nx];
        for i in 0..nu {
            for j in 0..nx {
                lam[j] += kt[i * nx + j] * g[i];
            }
        }
    }
}

/// M ← ½ (M + Mᵀ) for a square M: removes the rounding asymmetry of a
/// product that is symmetric in exact arithmetic.
fn symmetrise(m: &mut DMatrix<f64>) {
    for i in 0..m.nrows() {
        for j in 0..i {
            let s = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = s;
            m[(j, i)] = s;
        }
    }
}
