//! The structured solve of the SQP's equality-constrained QP subproblem.
//!
//! The QP in the step (δx_1 … δx_N, δu_0 … δu_{N−1}), δx_0 = 0:
//!
//! ```text
//!   min  Σ_t ½ [δx_t; δu_t]ᵀ H_t [δx_t; δu_t] + g_tᵀ [δx_t; δu_t] + ½ δx_Nᵀ H_N δx_N + g_Nᵀ δx_N
//!   s.t. δx_{t+1} = A_t δx_t + B_t δu_t + d_t          (linearised dynamics, d_t = defect)
//!        C_j δx_{t_j} + h_j = 0                         (terminal and via-points, m rows)
//!        δu_{t,i} = ū_{t,i}  for (t, i) in the working set of the torque box
//! ```
//!
//! is solved by a Riccati recursion with m + 1 right-hand sides (the classical
//! treatment of an LQ problem with state constraints through the
//! sensitivities of its solution to the constraint multipliers; e.g.
//! Rao, Wright & Rawlings 1998 for the stage-wise structure, and the
//! "multiple right-hand side" device of condensing/Schur-complement methods).
//! For fixed multipliers ν the problem is an unconstrained LQ problem whose
//! linear terms are affine in ν (ν_jᵀ C_j δx_{t_j} is added to the cost), so
//! the cost-to-go is
//!
//! ```text
//!   V_t(δx) = ½ δxᵀ P_t δx + δxᵀ p_t [1; ν],      p_t ∈ R^{n_x × (1+m)},
//! ```
//!
//! the policy is δu_t = K_t δx_t + k_t [1; ν], and a forward pass of the m + 1
//! columns gives δx_{t_j} affine in ν. The m rows C_j δx_{t_j} + h_j = 0 then
//! form an m × m Schur-complement system S ν = r, solved by LU. A final
//! forward pass with the single column [1; ν] gives the step, and the dynamics
//! multipliers of the QP are the gradients of the cost-to-go,
//! λ_{t+1} = P_{t+1} δx_{t+1} + p_{t+1} [1; ν]. The cost is
//! O(N (n³ + n² m) + m³): linear in N.
//!
//! Without `exact_constraints` (the SQP's default) the m columns are not
//! carried at all: ν is fixed at the SQP's current multipliers ν_ref, the
//! constraint enters only through the augmented term
//! ν_refᵀ(C_j δx_{t_j} + h_j) + ½ ρ ‖C_j δx_{t_j} + h_j‖², and the QP's
//! multiplier is ν = ν_ref + ρ (C_j δx_{t_j} + h_j), the method of
//! multipliers with one inner solve per SQP iteration (Hestenes 1969,
//! Powell 1969; the DDP's treatment of the same constraints). The step then
//! misses the linearised constraint by (ν − ν_ref)/ρ, which vanishes as the
//! multipliers converge, so with ρ large against the constraints'
//! reachability the SQP keeps its fast local rate (with ρ = 1e6 chain5's
//! last iterations fall linearly at 0.66 per iteration, with 1e8 they are
//! quadratic). One column instead of
//! m + 1, and no forward pass of the sensitivities: chain5's iteration
//! −17 % in instructions.
//!
//! Two terms make the recursion robust without changing its answer or
//! documenting a different problem:
//! * `rho`: ½ ρ ‖C_j δx_{t_j} + h_j‖² is added to the cost. It vanishes, with
//!   its gradient, on the feasible set, so (δx, δu, λ, ν) is unchanged; but it
//!   gives the recursion the curvature ρ C_jᵀC_j at constraint steps, so the
//!   policy K_t steers towards the constraint and the forward sensitivities
//!   stay bounded. Without it (Q = 0, hard terminal) P_t ≈ 0, the forward pass
//!   is open loop, and on unstable chains (chain5 near upright) the columns of
//!   the sensitivity grow like e^{λ T}, so S is hopelessly ill-conditioned.
//! * `delta`: δI added to the x and u blocks of every H_t (and H_N): the
//!   convexification of the SQP, used only when a Cholesky factor of the
//!   reduced Q_uu fails (the reduced Hessian is then not positive definite).
//!
//! Both Euler steps fix the q rows of A_t and B_t (`Blocks`): with the
//! explicit one, A_t = [I dt·I; ∗] and B_t = [0; ∗], and the products skip
//! the known blocks in an order that leaves every sum as the full product
//! forms it, so the solve is the same to the last bit; with the
//! semi-implicit one the q rows are [I 0] + dt·(q̇ rows) and dt·(q̇ rows),
//! and the products fold them in, the same to rounding. Either way the
//! products with A_t and B_t cost half the multiply-adds.

use crate::model::{MAX_LINKS, MAX_STATE};
use crate::numeric::dense::{
    cholesky, cholesky_sized, cholesky_solve, cholesky_solve_columns, euler_tn, is_euler,
    is_semi_implicit, nn, semi_tn, semi_tn_dyn, tn,
};
use nalgebra::DMatrix;

/// What the integrator guarantees about the top n rows of A_t = F_x and
/// B_t = F_u (the q rows; the bottom ones are the q̇ rows), so that the
/// products with them can skip or fold those rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Blocks {
    /// Nothing assumed (RK4, or sizes known only at run time).
    Full,
    /// Explicit Euler: A_q = [I dt·I] and B_q = 0 exactly. The products
    /// skip them and keep the bits of the full products.
    Euler(f64),
    /// Semi-implicit Euler (q' = q + dt q̇'): A_q = [I 0] + dt·A_v and
    /// B_q = dt·B_v, as diff::step computes them. The products fold them,
    /// A_tᵀX = [X_q; 0] + A_vᵀ(X_v + dt X_q), agreeing with the full
    /// products to rounding.
    SemiImplicit(f64),
}

/// Rows of one state constraint in the stacked multiplier vector ν.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConRows {
    pub step: usize,
    pub offset: usize,
    pub dim: usize,
}

/// The data of the QP subproblem, all preallocated.
#[derive(Clone, Debug)]
pub struct LqProblem {
    pub steps: usize,
    pub nx: usize,
    pub nu: usize,
    /// m, total constraint rows.
    pub m: usize,
    /// A_t = F_x (n_x × n_x), t = 0 … N−1.
    pub a: Vec<DMatrix<f64>>,
    /// B_t = F_u (n_x × n_u).
    pub b: Vec<DMatrix<f64>>,
    /// d_t = F(x_t, u_t) − x_{t+1}, flat N · n_x.
    pub d: Vec<f64>,
    /// H_t, (n_x + n_u)², ordered (x, u).
    pub h: Vec<DMatrix<f64>>,
    /// g_t, flat N · (n_x + n_u), ordered (x, u).
    pub g: Vec<f64>,
    pub h_n: DMatrix<f64>,
    pub g_n: Vec<f64>,
    pub cons: Vec<ConRows>,
    /// C_j (dim × n_x).
    pub c_jac: Vec<DMatrix<f64>>,
    /// h_j stacked, length m.
    pub c_val: Vec<f64>,
    /// Working set: δu_{t,i} is fixed to `fixed_val` where true (N · n_u).
    pub fixed: Vec<bool>,
    pub fixed_val: Vec<f64>,
    /// The structure every A_t, B_t has (the Jacobians of both Euler steps
    /// have theirs by construction, tested in diff::step; see
    /// [`LqProblem::has_blocks`]).
    pub blocks: Blocks,
    /// Meet the state constraints exactly, through the m multiplier columns
    /// and their Schur complement (true, the default here), or only through
    /// the augmented term at the multipliers `nu_ref` (false; see the module
    /// doc).
    pub exact_constraints: bool,
    /// ν of the augmented term when `exact_constraints` is false: the SQP's
    /// current multipliers.
    pub nu_ref: Vec<f64>,
    /// Path rows per step, P: inequalities g(x_t) ≥ 0 at t = 1 … N, each
    /// entering through its augmented term (see [`Self::set_path_rows`]).
    pub path: usize,
    /// g_t, flat (N + 1) · P (step 0's rows unused).
    pub path_val: Vec<f64>,
    /// ∂g/∂x_t, flat (N + 1) · P · n_x, each row contiguous.
    pub path_jac: Vec<f64>,
    /// μ of the augmented term: the SQP's current path multipliers (≥ 0).
    pub path_ref: Vec<f64>,
    /// Whether a row's augmented term is in its quadratic piece.
    pub path_on: Vec<bool>,
    /// s − g per row, the merit's residual with the slack s (merit.rs).
    pub path_res: Vec<f64>,
    /// Stage rows per step, S: inequalities h(x_t, u_t) ≥ 0 at t = 0 … N − 1
    /// (a character's contact forces), entering as the path rows do but
    /// into the stage's Q. Their values, references, pieces and residuals
    /// follow the path rows' in `path_val`, `path_ref`, `path_on` and
    /// `path_res`, from index (N + 1) · P: row (N + 1)P + tS + r.
    pub stage: usize,
    /// ∂h/∂(x_t, u_t), flat N · S · (n_x + n_u), each row contiguous.
    pub stage_jac: Vec<f64>,
}

impl LqProblem {
    pub fn new(steps: usize, nx: usize, nu: usize, cons: Vec<ConRows>) -> Self {
        let m = cons.iter().map(|c| c.dim).sum();
        let k = nx + nu;
        LqProblem {
            steps,
            nx,
            nu,
            m,
            a: vec![DMatrix::zeros(nx, nx); steps],
            b: vec![DMatrix::zeros(nx, nu); steps],
            d: vec![0.0; steps * nx],
            h: vec![DMatrix::zeros(k, k); steps],
            g: vec![0.0; steps * k],
            h_n: DMatrix::zeros(nx, nx),
            g_n: vec![0.0; nx],
            c_jac: cons.iter().map(|c| DMatrix::zeros(c.dim, nx)).collect(),
            cons,
            c_val: vec![0.0; m],
            fixed: vec![false; steps * nu],
            fixed_val: vec![0.0; steps * nu],
            blocks: Blocks::Full,
            exact_constraints: true,
            nu_ref: vec![0.0; m],
            path: 0,
            path_val: Vec::new(),
            path_jac: Vec::new(),
            path_ref: Vec::new(),
            path_on: Vec::new(),
            path_res: Vec::new(),
            stage: 0,
            stage_jac: Vec::new(),
        }
    }

    /// P inequality rows g(x_t) ≥ 0 per step t = 1 … N. A row enters the
    /// QP through the augmented term of Rockafellar's (1973) inequality
    /// form at its reference multiplier μ ≥ 0, with c = g + G δx:
    ///
    /// ```text
    ///     (1/2ρ) [ max(0, μ − ρc)² − μ² ]
    /// ```
    ///
    /// which is −μc + ½ρc² where μ − ρc > 0 (`path_on`) and constant
    /// elsewhere; its multiplier at the step is max(0, μ − ρc). The SQP's
    /// active-set loop settles which piece each row is in.
    /// With S stage rows h(x_t, u_t) ≥ 0 per step t = 0 … N − 1 after them.
    pub fn set_path_rows(&mut self, p: usize, stage: usize) {
        let rows = (self.steps + 1) * p + self.steps * stage;
        self.path = p;
        self.stage = stage;
        self.path_val = vec![0.0; rows];
        self.path_jac = vec![0.0; (self.steps + 1) * p * self.nx];
        self.stage_jac = vec![0.0; self.steps * stage * (self.nx + self.nu)];
        self.path_ref = vec![0.0; rows];
        self.path_on = vec![false; rows];
        self.path_res = vec![0.0; rows];
    }

    /// The index of the first stage row.
    pub fn stage_base(&self) -> usize {
        (self.steps + 1) * self.path
    }

    /// c = g + G δx_t of path row `i` (at step i / P), or, for a stage row,
    /// c = h + H_x δx_t + H_u δu_t.
    pub fn path_step(&self, i: usize, dx: &[f64], du: &[f64]) -> f64 {
        let (nx, nu, base) = (self.nx, self.nu, self.stage_base());
        let mut c = self.path_val[i];
        if i < base {
            let t = i / self.path;
            let g = &self.path_jac[i * nx..(i + 1) * nx];
            let d = &dx[t * nx..(t + 1) * nx];
            for a in 0..nx {
                c += g[a] * d[a];
            }
        } else {
            let (r, nz) = (i - base, nx + nu);
            let t = r / self.stage;
            let g = &self.stage_jac[r * nz..(r + 1) * nz];
            for a in 0..nx {
                c += g[a] * dx[t * nx + a];
            }
            for a in 0..nu {
                c += g[nx + a] * du[t * nu + a];
            }
        }
        c
    }

    /// Right-hand sides the sweep carries: the affine one, plus the m
    /// multiplier columns when the constraints are met exactly.
    pub fn columns(&self) -> usize {
        if self.exact_constraints {
            1 + self.m
        } else {
            1
        }
    }

    /// Whether every A_t, B_t has the blocks `blocks` asserts, entry by
    /// entry.
    pub fn has_blocks(&self, blocks: Blocks) -> bool {
        let each = |f: &dyn Fn(&[f64], &[f64]) -> bool| {
            self.nx.is_multiple_of(2)
                && self
                    .a
                    .iter()
                    .zip(&self.b)
                    .all(|(a, b)| f(a.as_slice(), b.as_slice()))
        };
        match blocks {
            Blocks::Full => true,
            Blocks::Euler(dt) => each(&|a, b| is_euler(dt, a, b, self.nx)),
            Blocks::SemiImplicit(dt) => each(&|a, b| is_semi_implicit(dt, a, b, self.nx)),
        }
    }
}

/// Why the structured solve failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LqError {
    /// Q_uu (restricted to the free components) is not positive definite at
    /// this stage: the reduced Hessian is indefinite, regularise.
    NotConvex(usize),
    /// The Schur complement S is singular: the constraint rows are linearly
    /// dependent after linearisation (LICQ fails) or not reachable.
    Singular,
}

/// Workspace and solution of the Riccati solve.
#[derive(Clone, Debug)]
pub struct Riccati {
    p_mat: Vec<DMatrix<f64>>,
    p_vec: Vec<DMatrix<f64>>,
    k_mat: Vec<DMatrix<f64>>,
    k_vec: Vec<DMatrix<f64>>,
    pa: DMatrix<f64>,
    pb: DMatrix<f64>,
    qxx: DMatrix<f64>,
    qux: DMatrix<f64>,
    quu: DMatrix<f64>,
    qu: DMatrix<f64>,
    pt: DMatrix<f64>,
    chol: DMatrix<f64>,
    xs: DMatrix<f64>,
    xs_next: DMatrix<f64>,
    us: DMatrix<f64>,
    schur: DMatrix<f64>,
    rhs: Vec<f64>,
    w: Vec<f64>,
    /// δx_0 … δx_N, flat (N+1) · n_x (δx_0 = 0).
    pub dx: Vec<f64>,
    /// δu_0 … δu_{N−1}, flat N · n_u.
    pub du: Vec<f64>,
    /// λ_1 … λ_N (entry t holds λ_{t+1}), flat N · n_x.
    pub lam: Vec<f64>,
    /// ν, length m.
    pub nu: Vec<f64>,
    /// ∂ℒ_QP/∂δu_t without the bound multipliers: H_uu δu + H_ux δx + g_u + B_tᵀ λ_{t+1}
    /// (+ δ δu); at a fixed component its sign says whether the bound holds
    /// the step back (≤ 0 at an upper bound, ≥ 0 at a lower one).
    pub gu: Vec<f64>,
}

impl Riccati {
    pub fn new(lq: &LqProblem) -> Self {
        let (n, nx, nu, m) = (lq.steps, lq.nx, lq.nu, lq.m);
        let w = 1 + m;
        Riccati {
            p_mat: vec![DMatrix::zeros(nx, nx); n + 1],
            p_vec: vec![DMatrix::zeros(nx, w); n + 1],
            k_mat: vec![DMatrix::zeros(nu, nx); n],
            k_vec: vec![DMatrix::zeros(nu, w); n],
            pa: DMatrix::zeros(nx, nx),
            pb: DMatrix::zeros(nx, nu),
            qxx: DMatrix::zeros(nx, nx),
            qux: DMatrix::zeros(nu, nx),
            quu: DMatrix::zeros(nu, nu),
            qu: DMatrix::zeros(nu, w),
            pt: DMatrix::zeros(nx, w),
            chol: DMatrix::zeros(nu, nu),
            xs: DMatrix::zeros(nx, w),
            xs_next: DMatrix::zeros(nx, w),
            us: DMatrix::zeros(nu, w),
            schur: DMatrix::zeros(m, m),
            rhs: vec![0.0; m],
            w: vec![0.0; w],
            dx: vec![0.0; (n + 1) * nx],
            du: vec![0.0; n * nu],
            lam: vec![0.0; n * nx],
            nu: vec![0.0; m],
            gu: vec![0.0; n * nu],
        }
    }

    /// The feedback gain K_t of the last solve (zero rows where fixed).
    pub fn gain(&self, t: usize) -> &DMatrix<f64> {
        &self.k_mat[t]
    }

    /// Adds ρ C_jᵀC_j to `p` and ρ C_jᵀh_j, C_jᵀ (ν columns) to `pv` for the
    /// constraints at step `t`.
    fn add_constraints(
        lq: &LqProblem,
        t: usize,
        rho: f64,
        p: &mut DMatrix<f64>,
        pv: &mut DMatrix<f64>,
    ) {
        let nx = lq.nx;
        for (j, c) in lq.cons.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let cj = &lq.c_jac[j];
            for r in 0..c.dim {
                let hr = lq.c_val[c.offset + r];
                for a in 0..nx {
                    if lq.exact_constraints {
                        pv[(a, 0)] += rho * cj[(r, a)] * hr;
                        pv[(a, 1 + c.offset + r)] += cj[(r, a)];
                    } else {
                        pv[(a, 0)] += cj[(r, a)] * (rho * hr + lq.nu_ref[c.offset + r]);
                    }
                    if rho != 0.0 {
                        for b in 0..nx {
                            p[(a, b)] += rho * cj[(r, a)] * cj[(r, b)];
                        }
                    }
                }
            }
        }
        if lq.path == 0 || t == 0 {
            return;
        }
        // The path rows in their quadratic piece: −μc + ½ρc², c = g + Gδx.
        for i in t * lq.path..(t + 1) * lq.path {
            if !lq.path_on[i] {
                continue;
            }
            let g = &lq.path_jac[i * nx..(i + 1) * nx];
            let w = rho * lq.path_val[i] - lq.path_ref[i];
            for a in 0..nx {
                pv[(a, 0)] += g[a] * w;
                for b in 0..nx {
                    p[(a, b)] += rho * g[a] * g[b];
                }
            }
        }
    }

    /// The stage rows of step t in their quadratic piece, −μc + ½ρc² with
    /// c = h + H_x δx + H_u δu: ρ HᵀH into the Q blocks and Hᵀ(ρh − μ) into
    /// the affine column of (q_x, q_u).
    fn add_stage_rows(
        lq: &LqProblem,
        t: usize,
        rho: f64,
        (qxx, qux, quu): (&mut [f64], &mut [f64], &mut [f64]),
        (qx, qu): (&mut [f64], &mut [f64]),
    ) {
        let (nx, nu) = (lq.nx, lq.nu);
        let nz = nx + nu;
        let first = lq.stage_base() + t * lq.stage;
        for i in first..first + lq.stage {
            if !lq.path_on[i] {
                continue;
            }
            let r = i - lq.stage_base();
            let g = &lq.stage_jac[r * nz..(r + 1) * nz];
            let w = rho * lq.path_val[i] - lq.path_ref[i];
            let (gx, gu) = g.split_at(nx);
            for b in 0..nx {
                qx[b] += gx[b] * w;
                for a in 0..nx {
                    qxx[b * nx + a] += rho * gx[a] * gx[b];
                }
                for a in 0..nu {
                    qux[b * nu + a] += rho * gu[a] * gx[b];
                }
            }
            for b in 0..nu {
                qu[b] += gu[b] * w;
                for a in 0..nu {
                    quu[b * nu + a] += rho * gu[a] * gu[b];
                }
            }
        }
    }

    /// Solves the QP of `lq` with the AL term `rho` and the regularisation
    /// `delta` (see the module doc).
    pub fn solve(&mut self, lq: &LqProblem, rho: f64, delta: f64) -> Result<(), LqError> {
        let (n, nx, nu) = (lq.steps, lq.nx, lq.nu);
        // Terminal cost-to-go.
        {
            let pn = &mut self.p_mat[n];
            pn.copy_from(&lq.h_n);
            for i in 0..nx {
                pn[(i, i)] += delta;
            }
            let pv = &mut self.p_vec[n];
            pv.fill(0.0);
            for i in 0..nx {
                pv[(i, 0)] = lq.g_n[i];
            }
            Self::add_constraints(lq, n, rho, pn, pv);
        }
        // Fixed sizes for every link count (`crate::links!`) in the default
        // multiplier mode (one column) natively; the exact mode's
        // (1 + m)-column sweep, and in wasm every sweep, are generic: eight
        // fixed-size instances do not fit the page's 400 KB (gzipped). The
        // fixed sizes are an arm's (n_x = 2 n_u); a character's are generic.
        if lq.columns() != 1 || cfg!(target_arch = "wasm32") || !crate::numeric::arm_sizes(nx, nu) {
            return self.solve_sized::<0, 0, 0>(lq, rho, delta);
        }
        crate::links!(nu, |N, NX, _K, _NX2| self
            .solve_sized::<NX, N, 1>(lq, rho, delta))
    }

    /// [`Self::solve`] after the terminal cost-to-go, with (NX, NU, W) =
    /// (n_x, n_u, 1 + m) fixed at compile time or (0, 0, 0): the backward
    /// sweep, the sensitivities and ν from their Schur system (with state
    /// constraints), then the step.
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    fn solve_sized<const NX: usize, const NU: usize, const W: usize>(
        &mut self,
        lq: &LqProblem,
        rho: f64,
        delta: f64,
    ) -> Result<(), LqError> {
        self.sweep_back::<NX, NU, W>(lq, rho, delta)?;
        if lq.m > 0 && lq.exact_constraints {
            self.sensitivities::<NX, NU, W>(lq);
            if !lu_solve(&mut self.schur, &mut self.rhs) {
                return Err(LqError::Singular);
            }
            self.nu.copy_from_slice(&self.rhs);
        }
        // Without the exact columns the recovery reads only w[0].
        self.w[0] = 1.0;
        self.w[1..].copy_from_slice(&self.nu);
        self.recover::<NX, NU, W>(lq, rho, delta);
        if !lq.exact_constraints {
            // ν = ν_ref + ρ (C δx + h): the multiplier the augmented term
            // stands for at the step (its gradient is Cᵀν).
            for (j, c) in lq.cons.iter().enumerate() {
                let cj = &lq.c_jac[j];
                for r in 0..c.dim {
                    let row = c.offset + r;
                    let mut s = lq.c_val[row];
                    for a in 0..lq.nx {
                        s += cj[(r, a)] * self.dx[c.step * lq.nx + a];
                    }
                    self.nu[row] = lq.nu_ref[row] + rho * s;
                }
            }
        }
        Ok(())
    }

    /// With ν known: the step δu_t = K_t δx_t + k_t [1; ν],
    /// δx_{t+1} = A_t δx_t + B_t δu_t + d_t, the costates
    /// λ_{t+1} = P_{t+1} δx_{t+1} + p_{t+1} [1; ν], and the u-gradients
    /// g_u + δ·δu + H_ux δx + H_uu δu + B_tᵀ λ_{t+1}; the same compile-time
    /// sizes as the sweeps.
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    fn recover<const NX: usize, const NU: usize, const W: usize>(
        &mut self,
        lq: &LqProblem,
        rho: f64,
        delta: f64,
    ) {
        let (nx, nu, w) = dims::<NX, NU, W>(lq);
        let (n, k) = (lq.steps, nx + nu);
        let wv = &self.w[..w];
        self.dx[..nx].fill(0.0);
        for t in 0..n {
            let (km, kv) = (self.k_mat[t].as_slice(), self.k_vec[t].as_slice());
            let (done, next) = self.dx.split_at_mut((t + 1) * nx);
            let (dx, dx_next) = (&done[t * nx..], &mut next[..nx]);
            let du = &mut self.du[t * nu..(t + 1) * nu];
            nn::<NX, NU, NX>((nu, w, 1), 0.0, kv, nu, wv, w, du, nu);
            nn::<NX, NU, NX>((nu, nx, 1), 1.0, km, nu, dx, nx, du, nu);
            for (i, v) in du.iter_mut().enumerate() {
                if lq.fixed[t * nu + i] {
                    *v = lq.fixed_val[t * nu + i];
                }
            }
            dx_next.copy_from_slice(&lq.d[t * nx..(t + 1) * nx]);
            let (a, b) = (lq.a[t].as_slice(), lq.b[t].as_slice());
            ax_bu::<NX, NU>(lq.blocks, (nx, nu, 1), 1.0, a, b, dx, du, dx_next);
        }
        for t in 0..n {
            let (pm, pv) = (self.p_mat[t + 1].as_slice(), self.p_vec[t + 1].as_slice());
            let lam = &mut self.lam[t * nx..(t + 1) * nx];
            nn::<NX, NU, NX>((nx, w, 1), 0.0, pv, nx, wv, w, lam, nx);
            let dx_next = &self.dx[(t + 1) * nx..(t + 2) * nx];
            nn::<NX, NU, NX>((nx, nx, 1), 1.0, pm, nx, dx_next, nx, lam, nx);
        }
        // The AL term's gradient ρ Cᵀ(C δx + h) is in P, p; it is zero at the
        // solution up to rounding, so λ is the multiplier of the plain QP.
        for t in 0..n {
            let (b, h) = (lq.b[t].as_slice(), lq.h[t].as_slice());
            let (dx, du) = (
                &self.dx[t * nx..(t + 1) * nx],
                &self.du[t * nu..(t + 1) * nu],
            );
            let lam = &self.lam[t * nx..(t + 1) * nx];
            let gu = &mut self.gu[t * nu..(t + 1) * nu];
            for i in 0..nu {
                gu[i] = lq.g[t * k + nx + i] + delta * du[i];
            }
            // H is k × k, column-major, ordered (x, u): H_ux starts at row nx,
            // H_uu at column nx, both with leading dimension k.
            nn::<NX, NU, NX>((nu, nx, 1), 1.0, &h[nx..], k, dx, nx, gu, nu);
            nn::<NX, NU, NX>((nu, nu, 1), 1.0, &h[nx * k + nx..], k, du, nu, gu, nu);
            bt_x::<NX, NU>(lq.blocks, (nx, nu, 1), b, lam, 1.0, gu, nu);
        }
        // The stage rows' term: −Σ H_uᵀ max(0, μ − ρc) over the rows in
        // their quadratic piece.
        let base = lq.stage_base();
        for i in base..lq.path_on.len() {
            if !lq.path_on[i] {
                continue;
            }
            let t = (i - base) / lq.stage;
            let c = lq.path_step(i, &self.dx, &self.du);
            let w = rho * c - lq.path_ref[i];
            let g = &lq.stage_jac[(i - base) * k + nx..(i - base + 1) * k];
            for (gu, gi) in self.gu[t * nu..(t + 1) * nu].iter_mut().zip(g) {
                *gu += gi * w;
            }
        }
    }

    /// Sensitivities of the constrained states to ν: the m + 1 columns
    /// rolled forward under the policy; S ν = r collects C_j δx_{t_j} + h_j = 0.
    fn sensitivities<const NX: usize, const NU: usize, const W: usize>(&mut self, lq: &LqProblem) {
        let (nx, nu, w) = dims::<NX, NU, W>(lq);
        let (n, m) = (lq.steps, lq.m);
        self.xs.fill(0.0);
        for t in 0..n {
            self.us.copy_from(&self.k_vec[t]);
            let (xs, us) = (self.xs.as_slice(), self.us.as_mut_slice());
            nn::<NX, NU, NX>(
                (nu, nx, w),
                1.0,
                self.k_mat[t].as_slice(),
                nu,
                xs,
                nx,
                us,
                nu,
            );
            let (us, next) = (self.us.as_slice(), self.xs_next.as_mut_slice());
            let (a, b) = (lq.a[t].as_slice(), lq.b[t].as_slice());
            ax_bu::<NX, NU>(lq.blocks, (nx, nu, w), 0.0, a, b, xs, us, next);
            for i in 0..nx {
                self.xs_next[(i, 0)] += lq.d[t * nx + i];
            }
            std::mem::swap(&mut self.xs, &mut self.xs_next);
            for (j, c) in lq.cons.iter().enumerate() {
                if c.step != t + 1 {
                    continue;
                }
                let cj = &lq.c_jac[j];
                for r in 0..c.dim {
                    let row = c.offset + r;
                    let mut s = lq.c_val[row];
                    for a in 0..nx {
                        s += cj[(r, a)] * self.xs[(a, 0)];
                    }
                    self.rhs[row] = -s;
                    for col in 0..m {
                        let mut v = 0.0;
                        for a in 0..nx {
                            v += cj[(r, a)] * self.xs[(a, 1 + col)];
                        }
                        self.schur[(row, col)] = v;
                    }
                }
            }
        }
    }

    /// The backward Riccati sweep t = N−1 … 0: P_t, p_t and the policy
    /// (K_t, k_t). (NX, NU, W) = (n_x, n_u, 1 + m) as compile-time constants,
    /// or (0, 0, 0) for sizes known at run time only.
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    fn sweep_back<const NX: usize, const NU: usize, const W: usize>(
        &mut self,
        lq: &LqProblem,
        rho: f64,
        delta: f64,
    ) -> Result<(), LqError> {
        let (nx, nu, w) = dims::<NX, NU, W>(lq);
        let (n, k) = (lq.steps, nx + nu);
        let mut free = [0usize; MAX_LINKS];
        for t in (0..n).rev() {
            let (a_s, b_s, h) = (lq.a[t].as_slice(), lq.b[t].as_slice(), lq.h[t].as_slice());
            // p̃ = p_{t+1} + P_{t+1} d_t in the affine column.
            self.pt.copy_from(&self.p_vec[t + 1]);
            let pn = self.p_mat[t + 1].as_slice();
            let d = &lq.d[t * nx..(t + 1) * nx];
            nn::<NX, NU, NX>((nx, nx, 1), 1.0, pn, nx, d, nx, self.pt.as_mut_slice(), nx);
            let (pa, pb) = (self.pa.as_mut_slice(), self.pb.as_mut_slice());
            p_ab::<NX, NU>(lq.blocks, (nx, nu), pn, a_s, b_s, pa, pb);
            // H_t's blocks (column-major, ordered (x, u)), plus δI.
            let (qxx, qux) = (self.qxx.as_mut_slice(), self.qux.as_mut_slice());
            let quu = self.quu.as_mut_slice();
            for j in 0..nx {
                qxx[j * nx..(j + 1) * nx].copy_from_slice(&h[j * k..j * k + nx]);
                qux[j * nu..(j + 1) * nu].copy_from_slice(&h[j * k + nx..(j + 1) * k]);
                qxx[j * nx + j] += delta;
            }
            for j in 0..nu {
                quu[j * nu..(j + 1) * nu].copy_from_slice(&h[(nx + j) * k + nx..(nx + j + 1) * k]);
                quu[j * nu + j] += delta;
            }
            let (pa, pb, pt) = (self.pa.as_slice(), self.pb.as_slice(), self.pt.as_slice());
            // q_x is built in place in p_t, which it becomes.
            let (qx, qu) = (self.p_vec[t].as_mut_slice(), self.qu.as_mut_slice());
            let blocks = lq.blocks;
            at_x::<NX, NU>(blocks, nx, a_s, pa, nx, 1.0, qxx);
            bt_x::<NX, NU>(blocks, (nx, nu, nx), b_s, pa, 1.0, qux, nu);
            bt_x::<NX, NU>(blocks, (nx, nu, nu), b_s, pb, 1.0, quu, nu);
            at_x::<NX, NU>(blocks, nx, a_s, pt, w, 0.0, qx);
            bt_x::<NX, NU>(blocks, (nx, nu, w), b_s, pt, 0.0, qu, nu);
            for i in 0..nx {
                qx[i] += lq.g[t * k + i];
            }
            for i in 0..nu {
                qu[i] += lq.g[t * k + nx + i];
            }
            if lq.stage > 0 {
                Self::add_stage_rows(lq, t, rho, (qxx, qux, quu), (qx, qu));
            }
            // Policy: fixed components take their value, free ones minimise.
            let km = &mut self.k_mat[t];
            let kv = &mut self.k_vec[t];
            let mut nf = 0;
            for i in 0..nu {
                if !lq.fixed[t * nu + i] {
                    free[nf] = i;
                    nf += 1;
                }
            }
            if nf == nu {
                // All free (always without torque limits): K = −Q_uu⁻¹ Q_ux and
                // k = −Q_uu⁻¹ q_u column by column, in place and contiguous.
                let (quu, chol) = (self.quu.as_slice(), self.chol.as_mut_slice());
                // The lower triangle (i ≥ j) only: the factor and the solves
                // read no other entry.
                for j in 0..nu {
                    for i in j..nu {
                        chol[j * nu + i] = 0.5 * (quu[j * nu + i] + quu[i * nu + j]);
                    }
                }
                if !cholesky_sized::<NU>(chol, nu, nu) {
                    return Err(LqError::NotConvex(t));
                }
                let chol = self.chol.as_slice();
                for (dst, src) in [(&mut *km, &self.qux), (&mut *kv, &self.qu)] {
                    let cols = src.ncols();
                    let dst = dst.as_mut_slice();
                    for (x, q) in dst.iter_mut().zip(src.as_slice()) {
                        *x = -q;
                    }
                    cholesky_solve_columns::<NU>(chol, nu, nu, dst, cols);
                }
            } else {
                km.fill(0.0);
                kv.fill(0.0);
                for i in 0..nu {
                    if lq.fixed[t * nu + i] {
                        kv[(i, 0)] = lq.fixed_val[t * nu + i];
                    }
                }
                if nf > 0 {
                    self.constrained_policy(lq, t, &free[..nf], w)?;
                }
            }
            // V_t: P = Q_xx + Q_uxᵀ K, p = q_x + Q_uxᵀ k (the cross terms
            // Kᵀ(Q_uu K + Q_ux) vanish: rows of K are zero where fixed and the
            // bracket is zero where free).
            let (km, kv) = (self.k_mat[t].as_slice(), self.k_vec[t].as_slice());
            let qux = self.qux.as_slice();
            let qxx = self.qxx.as_mut_slice();
            tn::<NX, NU, NX>((nu, nx, nx), 1.0, qux, nu, km, nu, 1.0, qxx, nx);
            let qx = self.p_vec[t].as_mut_slice();
            tn::<NX, NU, NX>((nu, nx, w), 1.0, qux, nu, kv, nu, 1.0, qx, nx);
            // P = ½ (Q_xx + Q_xxᵀ), one triangle computed and mirrored
            // (a + b = b + a exactly, so the same bits as both halves).
            let pm = self.p_mat[t].as_mut_slice();
            let qxx = self.qxx.as_slice();
            for j in 0..nx {
                for i in j..nx {
                    let v = 0.5 * (qxx[j * nx + i] + qxx[i * nx + j]);
                    pm[j * nx + i] = v;
                    pm[i * nx + j] = v;
                }
            }
            Self::add_constraints(lq, t, rho, &mut self.p_mat[t], &mut self.p_vec[t]);
        }
        Ok(())
    }

    /// The policy on the free components `free` of step t when some are
    /// fixed by the working set: K_f = −Q_ff⁻¹ Q_fx and
    /// k_f = −Q_ff⁻¹ (q_f + Q_f,fixed ū) (K, k zero elsewhere but the fixed
    /// values, already set).
    fn constrained_policy(
        &mut self,
        lq: &LqProblem,
        t: usize,
        free: &[usize],
        w: usize,
    ) -> Result<(), LqError> {
        let (nx, nu, nf) = (lq.nx, lq.nu, free.len());
        let (km, kv) = (&mut self.k_mat[t], &mut self.k_vec[t]);
        for (r, &i) in free.iter().enumerate() {
            for (c, &j) in free.iter().enumerate() {
                self.chol[(r, c)] = 0.5 * (self.quu[(i, j)] + self.quu[(j, i)]);
            }
        }
        if !cholesky(&mut self.chol, nf) {
            return Err(LqError::NotConvex(t));
        }
        let mut rhs = [0.0; MAX_STATE];
        for c in 0..nx {
            for (r, &i) in free.iter().enumerate() {
                rhs[r] = self.qux[(i, c)];
            }
            cholesky_solve(&self.chol, nf, &mut rhs[..nf]);
            for (r, &i) in free.iter().enumerate() {
                km[(i, c)] = -rhs[r];
            }
        }
        for c in 0..w {
            for (r, &i) in free.iter().enumerate() {
                let mut s = self.qu[(i, c)];
                if c == 0 {
                    for j in 0..nu {
                        if lq.fixed[t * nu + j] {
                            s += self.quu[(i, j)] * lq.fixed_val[t * nu + j];
                        }
                    }
                }
                rhs[r] = s;
            }
            cholesky_solve(&self.chol, nf, &mut rhs[..nf]);
            for (r, &i) in free.iter().enumerate() {
                kv[(i, c)] = -rhs[r];
            }
        }
        Ok(())
    }
}

/// C = β C + B_tᵀ X (B n_x × n_u, X n_x × q, both with leading dimension
/// n_x; C n_u × q, `ldc`). With the explicit-Euler blocks (B = [0; ∗])
/// the product runs over the q̇ rows only: the sum the
/// full product forms, less its exact zeros; with the semi-implicit ones
/// it is B_vᵀ(X_v + dt X_q). `(nx, nu, q)` come from the caller's
/// compile-time sizes, so the kernels' dimensions fold.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn bt_x<const NX: usize, const NU: usize>(
    blocks: Blocks,
    (nx, nu, q): (usize, usize, usize),
    b: &[f64],
    x: &[f64],
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    match blocks {
        Blocks::Euler(_) => {
            let n = nx / 2;
            tn::<NX, NU, NX>((n, nu, q), 1.0, &b[n..], nx, &x[n..], nx, beta, c, ldc);
        }
        Blocks::SemiImplicit(dt) if NX > 0 => {
            semi_tn::<NX, NU>(dt, b, false, x, nx, q, beta, c, ldc);
        }
        Blocks::SemiImplicit(dt) => {
            semi_tn_dyn((nx, nu), dt, b, false, x, nx, q, beta, c, ldc);
        }
        _ => tn::<NX, NU, NX>((nx, nu, q), 1.0, b, nx, x, nx, beta, c, ldc),
    }
}

/// C = β C + A_tᵀ X (X and C n_x × q, leading dimension n_x): [`euler_tn`]
/// or [`semi_tn`] with the integrator's blocks (the full product, the same
/// bits as `euler_tn`, for explicit Euler at run-time sizes), else the full
/// product; `nx` from the caller's compile-time sizes, as in [`bt_x`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn at_x<const NX: usize, const NU: usize>(
    blocks: Blocks,
    nx: usize,
    a: &[f64],
    x: &[f64],
    q: usize,
    beta: f64,
    c: &mut [f64],
) {
    match blocks {
        Blocks::Euler(dt) if NX > 0 => euler_tn::<NX>(dt, a, x, nx, q, beta, c, nx),
        Blocks::SemiImplicit(dt) if NX > 0 => {
            semi_tn::<NX, NX>(dt, a, true, x, nx, q, beta, c, nx);
        }
        Blocks::SemiImplicit(dt) => {
            semi_tn_dyn((nx, nx), dt, a, true, x, nx, q, beta, c, nx);
        }
        _ => tn::<NX, NU, NX>((nx, nx, q), 1.0, a, nx, x, nx, beta, c, nx),
    }
}

/// PA = P A_t and PB = P B_t (P n_x × n_x, all column-major with leading
/// dimension n_x), P_q and P_v being P's first and last n columns.
/// * Explicit Euler: PA = [P_q  dt·P_q] + P_v A_v and PB = P_v B_v. The
///   fixed-size loop of `gemm_nn` adds Σ_l P[:, l] A[l, j] in the order
///   l = 0, 1, … onto its start value, and the top block's terms are exact
///   zeros and one exact P[:, j] (or dt·P[:, j − n]); starting from that
///   value and adding the bottom terms is the same sum, bit for bit.
/// * Semi-implicit: PA = [P_q  0] + W A_v and PB = W B_v with
///   W = P_v + dt P_q (to rounding).
///
/// Either way half the multiply-adds of the full products.
#[inline(always)]
fn p_ab<const NX: usize, const NU: usize>(
    blocks: Blocks,
    (nx, nu): (usize, usize),
    p: &[f64],
    a: &[f64],
    b: &[f64],
    pa: &mut [f64],
    pb: &mut [f64],
) {
    let n = nx / 2;
    match blocks {
        Blocks::Euler(dt) => {
            let (left, right) = pa.split_at_mut(n * nx);
            left.copy_from_slice(&p[..n * nx]);
            for (o, &v) in right.iter_mut().zip(&p[..n * nx]) {
                *o = dt * v;
            }
            nn::<NX, NU, NX>((nx, n, nx), 1.0, &p[n * nx..], nx, &a[n..], nx, pa, nx);
            nn::<NX, NU, NX>((nx, n, nu), 0.0, &p[n * nx..], nx, &b[n..], nx, pb, nx);
        }
        Blocks::SemiImplicit(dt) => {
            let mut w = [0.0; MAX_STATE * MAX_LINKS];
            for (i, wi) in w[..n * nx].iter_mut().enumerate() {
                *wi = p[n * nx + i] + dt * p[i];
            }
            let (left, right) = pa.split_at_mut(n * nx);
            left.copy_from_slice(&p[..n * nx]);
            right.fill(0.0);
            nn::<NX, NU, NX>((nx, n, nx), 1.0, &w[..n * nx], nx, &a[n..], nx, pa, nx);
            nn::<NX, NU, NX>((nx, n, nu), 0.0, &w[..n * nx], nx, &b[n..], nx, pb, nx);
        }
        _ => {
            nn::<NX, NU, NX>((nx, nx, nx), 0.0, p, nx, a, nx, pa, nx);
            nn::<NX, NU, NX>((nx, nx, nu), 0.0, p, nx, b, nx, pb, nx);
        }
    }
}

/// Y = β Y + A X + B U (A n_x × n_x, B n_x × n_u, X n_x × q, U n_u × q, all
/// with leading dimension their row count). With the explicit-Euler blocks
/// the q rows are β Y_q + X_q + dt X_q̇, the very sum
/// the full products form (their other terms are exact zeros, which the
/// fixed-size axpy loop of `gemm_nn` adds without changing a value), and
/// only the q̇ rows are full products. With the semi-implicit ones the q̇
/// rows gain Z = A_v X + B_v U and the q rows X_q + dt Z.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn ax_bu<const NX: usize, const NU: usize>(
    blocks: Blocks,
    (nx, nu, q): (usize, usize, usize),
    beta: f64,
    a: &[f64],
    b: &[f64],
    x: &[f64],
    u: &[f64],
    y: &mut [f64],
) {
    let n = nx / 2;
    match blocks {
        Blocks::Euler(dt) => {
            for j in 0..q {
                let (xj, yj) = (&x[j * nx..(j + 1) * nx], &mut y[j * nx..(j + 1) * nx]);
                for i in 0..n {
                    let s = if beta == 0.0 { 0.0 } else { beta * yj[i] };
                    yj[i] = s + xj[i] + xj[n + i] * dt;
                }
            }
            nn::<NX, NU, NX>((n, nx, q), beta, &a[n..], nx, x, nx, &mut y[n..], nx);
            nn::<NX, NU, NX>((n, nu, q), 1.0, &b[n..], nx, u, nu, &mut y[n..], nx);
        }
        Blocks::SemiImplicit(dt) => {
            for j in 0..q {
                let (xj, uj) = (&x[j * nx..(j + 1) * nx], &u[j * nu..(j + 1) * nu]);
                let mut z = [0.0; MAX_LINKS];
                for (k, &xk) in xj.iter().enumerate() {
                    for (zi, &aik) in z[..n].iter_mut().zip(&a[k * nx + n..(k + 1) * nx]) {
                        *zi += aik * xk;
                    }
                }
                for (k, &uk) in uj.iter().enumerate() {
                    for (zi, &bik) in z[..n].iter_mut().zip(&b[k * nx + n..(k + 1) * nx]) {
                        *zi += bik * uk;
                    }
                }
                let yj = &mut y[j * nx..(j + 1) * nx];
                for i in 0..n {
                    let (top, bottom) = if beta == 0.0 {
                        (0.0, 0.0)
                    } else {
                        (beta * yj[i], beta * yj[n + i])
                    };
                    yj[i] = top + xj[i] + dt * z[i];
                    yj[n + i] = bottom + z[i];
                }
            }
        }
        _ => {
            nn::<NX, NU, NX>((nx, nx, q), beta, a, nx, x, nx, y, nx);
            nn::<NX, NU, NX>((nx, nu, q), 1.0, b, nx, u, nu, y, nx);
        }
    }
}

/// (n_x, n_u, 1 + m) of `lq`: the const parameters where they are non-zero
/// (so that the kernels' dimensions fold), else the run-time sizes.
#[inline(always)]
fn dims<const NX: usize, const NU: usize, const W: usize>(lq: &LqProblem) -> (usize, usize, usize) {
    if NX == 0 {
        (lq.nx, lq.nu, lq.columns())
    } else {
        debug_assert_eq!((NX, NU, W), (lq.nx, lq.nu, lq.columns()));
        (NX, NU, W)
    }
}

/// Solves A y = b in place by LU with partial pivoting (A is destroyed);
/// false if A is numerically singular.
fn lu_solve(a: &mut DMatrix<f64>, b: &mut [f64]) -> bool {
    let n = b.len();
    let scale = a.amax();
    if !(scale > 0.0 && scale.is_finite()) {
        return n == 0;
    }
    for j in 0..n {
        let mut p = j;
        for i in j + 1..n {
            if a[(i, j)].abs() > a[(p, j)].abs() {
                p = i;
            }
        }
        if a[(p, j)].is_nan() || a[(p, j)].abs() <= 1e-14 * scale {
            return false;
        }
        if p != j {
            a.swap_rows(p, j);
            b.swap(p, j);
        }
        let piv = a[(j, j)];
        for i in j + 1..n {
            let f = a[(i, j)] / piv;
            if f != 0.0 {
                for c in j..n {
                    a[(i, c)] -= f * a[(j, c)];
                }
                b[i] -= f * b[j];
            }
        }
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for c in i + 1..n {
            s -= a[(i, c)] * b[c];
        }
        b[i] = s / a[(i, i)];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    fn random_lq(rng: &mut StdRng, steps: usize, nx: usize, nu: usize) -> LqProblem {
        // A via-point of 2 rows at step 4 and the full terminal state at N.
        let cons = vec![
            ConRows {
                step: 4,
                offset: 0,
                dim: 2,
            },
            ConRows {
                step: steps,
                offset: 2,
                dim: nx,
            },
        ];
        let mut lq = LqProblem::new(steps, nx, nu, cons);
        let k = nx + nu;
        for t in 0..steps {
            for v in lq.a[t].iter_mut() {
                *v = rng.gen_range(-0.5..0.5);
            }
            for i in 0..nx {
                lq.a[t][(i, i)] += 1.0;
            }
            for v in lq.b[t].iter_mut() {
                *v = rng.gen_range(-1.0..1.0);
            }
            // Positive definite with coupled x and u blocks.
            let r = DMatrix::from_fn(k, k, |_, _| rng.gen_range(-1.0..1.0));
            lq.h[t] = r.transpose() * &r / k as f64;
            for i in 0..nu {
                lq.h[t][(nx + i, nx + i)] += 1.0;
            }
        }
        for v in
            lq.d.iter_mut()
                .chain(lq.g.iter_mut())
                .chain(lq.g_n.iter_mut())
        {
            *v = rng.gen_range(-1.0..1.0);
        }
        lq.h_n = DMatrix::identity(nx, nx) * 0.5;
        for c in lq.c_jac.iter_mut() {
            for v in c.iter_mut() {
                *v = rng.gen_range(-1.0..1.0);
            }
        }
        for v in lq.c_val.iter_mut() {
            *v = rng.gen_range(-1.0..1.0);
        }
        lq
    }

    /// The same QP as one dense KKT system over z = (u_0, x_1, u_1, …, x_N),
    /// solved by LU: returns (z, multipliers of dynamics rows, of constraints).
    fn dense(lq: &LqProblem, delta: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (n, nx, nu, m) = (lq.steps, lq.nx, lq.nu, lq.m);
        let k = nx + nu;
        let nz = n * k;
        // Offsets: u_t at t·k (t = 0 has no x), x_t at t·k − nx for t ≥ 1.
        let ui = |t: usize| t * k;
        let xi = |t: usize| t * k - nx;
        let fixed: Vec<usize> = (0..n * nu).filter(|&r| lq.fixed[r]).collect();
        let ne = n * nx + m + fixed.len();
        let mut kkt = DMatrix::<f64>::zeros(nz + ne, nz + ne);
        let mut rhs = nalgebra::DVector::<f64>::zeros(nz + ne);
        for t in 0..n {
            for r in 0..k {
                for c in 0..k {
                    let (ri, ci) = (r < nx, c < nx);
                    if t == 0 && (ri || ci) {
                        continue;
                    }
                    let row = if ri { xi(t) + r } else { ui(t) + r - nx };
                    let col = if ci { xi(t) + c } else { ui(t) + c - nx };
                    kkt[(row, col)] += lq.h[t][(r, c)] + if r == c { delta } else { 0.0 };
                }
                if t == 0 && r < nx {
                    continue;
                }
                let row = if r < nx { xi(t) + r } else { ui(t) + r - nx };
                rhs[row] -= lq.g[t * k + r];
            }
        }
        for r in 0..nx {
            for c in 0..nx {
                kkt[(xi(n) + r, xi(n) + c)] += lq.h_n[(r, c)] + if r == c { delta } else { 0.0 };
            }
            rhs[xi(n) + r] -= lq.g_n[r];
        }
        let put = |kkt: &mut DMatrix<f64>, row: usize, col: usize, v: f64| {
            kkt[(nz + row, col)] += v;
            kkt[(col, nz + row)] += v;
        };
        for t in 0..n {
            for i in 0..nx {
                let row = t * nx + i;
                if t > 0 {
                    for c in 0..nx {
                        put(&mut kkt, row, xi(t) + c, lq.a[t][(i, c)]);
                    }
                }
                for c in 0..nu {
                    put(&mut kkt, row, ui(t) + c, lq.b[t][(i, c)]);
                }
                put(&mut kkt, row, xi(t + 1) + i, -1.0);
                rhs[nz + row] = -lq.d[t * nx + i];
            }
        }
        for (j, c) in lq.cons.iter().enumerate() {
            for r in 0..c.dim {
                let row = n * nx + c.offset + r;
                for a in 0..nx {
                    put(&mut kkt, row, xi(c.step) + a, lq.c_jac[j][(r, a)]);
                }
                rhs[nz + row] = -lq.c_val[c.offset + r];
            }
        }
        for (q, &f) in fixed.iter().enumerate() {
            let row = n * nx + m + q;
            put(&mut kkt, row, ui(f / nu) + f % nu, 1.0);
            rhs[nz + row] = lq.fixed_val[f];
        }
        let sol = kkt.lu().solve(&rhs).expect("dense KKT is regular");
        let z = sol.rows(0, nz).iter().copied().collect();
        let lam = sol.rows(nz, n * nx).iter().copied().collect();
        let nu_v = sol.rows(nz + n * nx, m).iter().copied().collect();
        (z, lam, nu_v)
    }

    /// Only the terminal constraint, in the default multiplier mode (so
    /// that (n_x, n_u, 1) is one of the fixed-size instances).
    fn terminal_only(rng: &mut StdRng, lq: &mut LqProblem) {
        let (steps, nx) = (lq.steps, lq.nx);
        lq.cons = vec![ConRows {
            step: steps,
            offset: 0,
            dim: nx,
        }];
        lq.m = nx;
        lq.c_jac = vec![DMatrix::identity(nx, nx)];
        lq.c_val = (0..nx).map(|_| rng.gen_range(-1.0..1.0)).collect();
        lq.exact_constraints = false;
        lq.nu_ref = (0..nx).map(|_| rng.gen_range(-1.0..1.0)).collect();
    }

    /// Three torque components of the working set fixed at random values.
    fn fix_some_torques(rng: &mut StdRng, lq: &mut LqProblem) {
        for r in [1, 6, 7] {
            lq.fixed[r] = true;
            lq.fixed_val[r] = rng.gen_range(-1.0..1.0);
        }
    }

    /// Random LQ problems with the terminal constraint only, in the default
    /// multiplier mode (so that (n_x, n_u, 1) is one of the fixed-size
    /// instances, where `blocks` are used), their q rows
    /// written by `shape(lq, t)`, each with and without fixed torque
    /// components and regularisation: `check(label, lq, fast, full)` gets
    /// the solve with `blocks` and the one with the full products.
    fn structured_cases(
        seed: u64,
        blocks: Blocks,
        shape: impl Fn(&mut LqProblem, usize),
        mut check: impl FnMut(&str, &mut LqProblem, &Riccati, &Riccati),
    ) {
        let mut rng = StdRng::seed_from_u64(seed);
        for (nx, nu) in [(4, 2), (10, 5)] {
            let steps = 12;
            for case in 0..4 {
                let mut lq = random_lq(&mut rng, steps, nx, nu);
                terminal_only(&mut rng, &mut lq);
                for t in 0..steps {
                    shape(&mut lq, t);
                }
                if case % 2 == 1 {
                    fix_some_torques(&mut rng, &mut lq);
                }
                let delta = if case >= 2 { 0.7 } else { 0.0 };
                lq.blocks = blocks;
                let mut fast = Riccati::new(&lq);
                fast.solve(&lq, 1e6, delta).unwrap();
                let mut full_lq = lq.clone();
                full_lq.blocks = Blocks::Full;
                let mut full = Riccati::new(&full_lq);
                full.solve(&full_lq, 1e6, delta).unwrap();
                check(&format!("nx {nx} case {case}"), &mut lq, &fast, &full);
            }
        }
    }

    /// The solutions a check compares: (name, fast, full).
    fn solutions<'a>(
        fast: &'a Riccati,
        full: &'a Riccati,
    ) -> [(&'static str, &'a [f64], &'a [f64]); 5] {
        [
            ("dx", &fast.dx, &full.dx),
            ("du", &fast.du, &full.du),
            ("lam", &fast.lam, &full.lam),
            ("nu", &fast.nu, &full.nu),
            ("gu", &fast.gu, &full.gu),
        ]
    }

    /// With explicit-Euler blocks in A_t and B_t, the solve that skips them
    /// (`Blocks::Euler`) returns the numbers of the full products (compared
    /// with ==, so only the sign of an exact zero could differ), at both
    /// fixed-size instances, with and without fixed torque components and
    /// regularisation; and `has_blocks` sees the blocks, or their absence.
    #[test]
    fn euler_blocks_give_the_bits_of_the_full_products() {
        let dt = 0.01;
        let shape = |lq: &mut LqProblem, t: usize| {
            let (nx, nu) = (lq.nx, lq.nu);
            let n = nx / 2;
            for j in 0..nx {
                for i in 0..n {
                    lq.a[t][(i, j)] = if i == j {
                        1.0
                    } else if j == n + i {
                        dt
                    } else {
                        0.0
                    };
                }
            }
            for j in 0..nu {
                for i in 0..n {
                    lq.b[t][(i, j)] = 0.0;
                }
            }
        };
        structured_cases(8, Blocks::Euler(dt), shape, |label, lq, fast, full| {
            assert!(lq.has_blocks(Blocks::Euler(dt)), "{label}");
            for (name, x, y) in solutions(fast, full) {
                assert!(x == y, "{label}: {name} differs");
            }
            lq.a[3][(0, 1)] = 1e-17;
            assert!(!lq.has_blocks(Blocks::Euler(dt)), "{label}");
        });
    }

    /// With semi-implicit blocks (q rows = [I 0] + dt·(q̇ rows) and
    /// dt·(q̇ rows), formed in floating point as diff::step forms them), the
    /// folded products give the solution of the full ones to rounding, at
    /// both fixed-size instances, with and without fixed torque components
    /// and regularisation; `has_blocks` tells the two structures apart.
    #[test]
    fn semi_implicit_blocks_give_the_full_products_to_rounding() {
        let dt = 0.01;
        let blocks = Blocks::SemiImplicit(dt);
        let shape = |lq: &mut LqProblem, t: usize| {
            let (nx, nu) = (lq.nx, lq.nu);
            let n = nx / 2;
            for j in 0..nx {
                for i in 0..n {
                    let e = if i == j { 1.0 } else { 0.0 };
                    lq.a[t][(i, j)] = dt * lq.a[t][(n + i, j)] + e;
                }
            }
            for j in 0..nu {
                for i in 0..n {
                    lq.b[t][(i, j)] = dt * lq.b[t][(n + i, j)];
                }
            }
        };
        structured_cases(9, blocks, shape, |label, lq, fast, full| {
            assert!(lq.has_blocks(blocks), "{label}");
            assert!(!lq.has_blocks(Blocks::Euler(dt)), "{label}");
            for (name, x, y) in solutions(fast, full) {
                // g_u is ≈ 0 at free components, a cancellation of
                // terms as large as Bᵀλ: its rounding is relative to λ.
                let of: &[f64] = if name == "gu" { &full.lam } else { y };
                let scale = of.iter().fold(1.0f64, |a, b| a.max(b.abs()));
                let err = x
                    .iter()
                    .zip(y)
                    .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
                println!("{label} {name}: {err:.1e} of {scale:.1e}");
                assert!(
                    err <= 1e-9 * scale,
                    "{label}: {name} off by {err:e} (scale {scale:e})"
                );
                assert!(
                    x != y || name == "gu",
                    "{label} {name}: expected rounding differences"
                );
            }
            lq.b[3][(0, 1)] += 1e-15;
            assert!(!lq.has_blocks(blocks), "{label}");
        });
    }

    /// Without `exact_constraints` the solve is that of the QP whose
    /// constraint rows are replaced by the augmented term at ν_ref: checked
    /// against the dense KKT system of that penalised QP (its Hessian and
    /// gradient written out, no constraint rows), with the multiplier
    /// ν_ref + ρ (C δx + h). A ρ small enough that the step visibly misses
    /// the constraints makes sure the two modes are told apart.
    #[test]
    fn penalty_solve_matches_the_dense_penalised_qp() {
        let mut rng = StdRng::seed_from_u64(8);
        let (steps, nx, nu, rho) = (10, 4, 2, 30.0);
        for delta in [0.0, 0.3] {
            let mut lq = random_lq(&mut rng, steps, nx, nu);
            lq.exact_constraints = false;
            lq.nu_ref = (0..lq.m).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let mut ric = Riccati::new(&lq);
            ric.solve(&lq, rho, delta).unwrap();
            // The penalised QP written out.
            let mut pen = lq.clone();
            pen.cons.clear();
            pen.c_jac.clear();
            pen.c_val.clear();
            pen.m = 0;
            let k = nx + nu;
            for (j, c) in lq.cons.iter().enumerate() {
                let cj = &lq.c_jac[j];
                for r in 0..c.dim {
                    let w = lq.nu_ref[c.offset + r] + rho * lq.c_val[c.offset + r];
                    for a in 0..nx {
                        let g = cj[(r, a)] * w;
                        if c.step == steps {
                            pen.g_n[a] += g;
                        } else {
                            pen.g[c.step * k + a] += g;
                        }
                        for b in 0..nx {
                            let h = rho * cj[(r, a)] * cj[(r, b)];
                            if c.step == steps {
                                pen.h_n[(a, b)] += h;
                            } else {
                                pen.h[c.step][(a, b)] += h;
                            }
                        }
                    }
                }
            }
            let (z, lam_d, _) = dense(&pen, delta);
            let ui = |t: usize| t * k;
            let xi = |t: usize| t * k - nx;
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
            for t in 0..steps {
                for i in 0..nu {
                    assert!(close(ric.du[t * nu + i], z[ui(t) + i]), "du t={t}");
                }
                for i in 0..nx {
                    assert!(
                        close(ric.dx[(t + 1) * nx + i], z[xi(t + 1) + i]),
                        "dx t={t}"
                    );
                    // The dense system's dynamics rows are A δx + B δu − δx' = −d.
                    assert!(close(ric.lam[t * nx + i], lam_d[t * nx + i]), "λ t={t}");
                }
            }
            let mut missed: f64 = 0.0;
            for (j, c) in lq.cons.iter().enumerate() {
                for r in 0..c.dim {
                    let mut res = lq.c_val[c.offset + r];
                    for a in 0..nx {
                        res += lq.c_jac[j][(r, a)] * ric.dx[c.step * nx + a];
                    }
                    let want = lq.nu_ref[c.offset + r] + rho * res;
                    assert!(close(ric.nu[c.offset + r], want), "ν row {r}");
                    missed = missed.max(res.abs());
                }
            }
            assert!(
                missed > 1e-6,
                "the penalised step met the constraints: {missed}"
            );
        }
    }

    #[test]
    fn structured_solve_matches_dense_kkt() {
        let mut rng = StdRng::seed_from_u64(3);
        let (steps, nx, nu) = (10, 4, 2);
        let k = nx + nu;
        for case in 0..6 {
            let mut lq = random_lq(&mut rng, steps, nx, nu);
            if case >= 3 {
                // Some torque components fixed by the working set.
                for r in [1, 6, 7, 13] {
                    lq.fixed[r] = true;
                    lq.fixed_val[r] = rng.gen_range(-1.0..1.0);
                }
            }
            let delta = if case % 3 == 2 { 0.7 } else { 0.0 };
            let (z, lam, nu_d) = dense(&lq, delta);
            for rho in [0.0, 10.0, 1e4, 1e6] {
                let mut ric = Riccati::new(&lq);
                ric.solve(&lq, rho, delta).unwrap();
                let mut err: f64 = 0.0;
                for t in 0..steps {
                    for i in 0..nu {
                        err = err.max((ric.du[t * nu + i] - z[t * k + i]).abs());
                    }
                    for i in 0..nx {
                        err = err.max((ric.dx[(t + 1) * nx + i] - z[(t + 1) * k - nx + i]).abs());
                        err = err.max((ric.lam[t * nx + i] - lam[t * nx + i]).abs());
                    }
                }
                for (a, b) in ric.nu.iter().zip(&nu_d) {
                    err = err.max((a - b).abs());
                }
                let scale = z
                    .iter()
                    .chain(&lam)
                    .chain(&nu_d)
                    .fold(1.0f64, |a, b| a.max(b.abs()));
                assert!(
                    err <= 1e-9 * scale,
                    "case {case} rho {rho}: error {err} (scale {scale})"
                );
                // The fixed components' gradients are the bound multipliers
                // of the dense system with the opposite sign convention.
                for r in 0..steps * nu {
                    if !lq.fixed[r] {
                        assert!(
                            ric.gu[r].abs() <= 1e-9 * scale,
                            "free gradient {}",
                            ric.gu[r]
                        );
                    }
                }
            }
        }
    }
}
