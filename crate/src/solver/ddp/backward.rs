//! The backward pass: Q-function expansion, gains by Cholesky or box QP,
//! the value update, and at t = 0 the multiplier step δν. The maths is in
//! the module documentation of [`super`].

use super::linalg::{cholesky, cholesky_solve, mul_into};
use super::Ddp;
use crate::diff::step::weighted_hessian;
use crate::problem::Ocp;

impl Ddp {
    /// Adds the step-`t` constraint terms of the augmented Lagrangian
    /// νᵀc + ½ρ‖c‖², at the current iterate, into (qz, qzz), with
    /// w = ν + ρc: Q_x += Cᵀw, Q_xx += ρCᵀC + Σ_r w_r ∇²c_r, Q_xν = Cᵀ,
    /// Q_ν = c.
    fn add_constraints(&mut self, ocp: &Ocp, t: usize) {
        let nx = self.nx;
        let chain = &ocp.model.chain;
        let x = &self.traj.xs[t * nx..(t + 1) * nx];
        let mut w = [0.0; crate::model::MAX_STATE];
        for (k, c) in ocp.constraints.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let (o, d) = (self.offset[k], c.dim());
            c.eval(chain, x, &mut self.cval[..d]);
            c.jacobian(chain, x, &mut self.cjac);
            for r in 0..d {
                w[r] = self.mult[o + r] + self.rho * self.cval[r];
            }
            c.weighted_hessian(chain, x, &w[..d], &mut self.chess);
            for i in 0..nx {
                let mut g = 0.0;
                for r in 0..d {
                    g += self.cjac[(r, i)] * w[r];
                    self.qzz[(i, nx + o + r)] += self.cjac[(r, i)];
                    self.qzz[(nx + o + r, i)] += self.cjac[(r, i)];
                }
                self.qz[i] += g;
                for j in 0..nx {
                    let mut h = 0.0;
                    for r in 0..d {
                        h += self.cjac[(r, i)] * self.cjac[(r, j)];
                    }
                    self.qzz[(i, j)] += self.chess[(i, j)] + self.rho * h;
                }
            }
            for r in 0..d {
                self.qz[nx + o + r] += self.cval[r];
            }
        }
    }

    /// Q_z, Q_u, Q_zz, Q_uz, Q_uu at step t from V' = (vz, vzz).
    fn expand(&mut self, ocp: &Ocp, t: usize) {
        let (nx, nu, nz) = (self.nx, self.nu, self.nz);
        let fx = &self.fx[t];
        let fu = &self.fu[t];
        let x = &self.traj.xs[t * nx..(t + 1) * nx];
        let u = &self.traj.us[t * nu..(t + 1) * nu];
        let vzx = self.vzz.columns(0, nx);
        mul_into(&mut self.vf_x, &vzx, fx);
        mul_into(&mut self.vf_u, &vzx, fu);
        self.qzz.fill(0.0);
        self.qzz
            .view_mut((0, 0), (nx, nx))
            .gemm_tr(1.0, fx, &self.vf_x.rows(0, nx), 0.0);
        for a in nx..nz {
            for j in 0..nx {
                let v = self.vf_x[(a, j)];
                self.qzz[(a, j)] = v;
                self.qzz[(j, a)] = v;
            }
            for b in nx..nz {
                self.qzz[(a, b)] = self.vzz[(a, b)];
            }
        }
        self.quu.gemm_tr(1.0, fu, &self.vf_u.rows(0, nx), 0.0);
        self.quz
            .view_mut((0, 0), (nu, nx))
            .gemm_tr(1.0, fu, &self.vf_x.rows(0, nx), 0.0);
        for i in 0..nu {
            for a in nx..nz {
                self.quz[(i, a)] = self.vf_u[(a, i)];
            }
        }
        let vx = self.vz.rows(0, nx);
        self.qz.rows_mut(0, nx).gemv_tr(1.0, fx, &vx, 0.0);
        for a in nx..nz {
            self.qz[a] = self.vz[a];
        }
        self.qu.gemv_tr(1.0, fu, &vx, 0.0);
        // ℓ = uᵀRu + (x − x_g)ᵀQ(x − x_g): diagonal, no cross term.
        for i in 0..nx {
            self.qz[i] += 2.0 * ocp.q[i] * (x[i] - ocp.goal[i]);
            self.qzz[(i, i)] += 2.0 * ocp.q[i];
        }
        for i in 0..nu {
            self.qu[i] += 2.0 * ocp.r[i] * u[i];
            self.quu[(i, i)] += 2.0 * ocp.r[i];
        }
        if self.tensor {
            weighted_hessian(&ocp.model, x, u, &self.vz.as_slice()[..nx], &mut self.hess);
            for i in 0..nx {
                for j in 0..nx {
                    self.qzz[(i, j)] += self.hess[(i, j)];
                }
            }
            for i in 0..nu {
                for j in 0..nx {
                    self.quz[(i, j)] += self.hess[(nx + i, j)];
                }
                for j in 0..nu {
                    self.quu[(i, j)] += self.hess[(nx + i, nx + j)];
                }
            }
        }
    }

    /// k_t and K_z,t from Q̃_uu = Q_uu + μF_uᵀF_u and Q̃_ux = Q_ux + μF_uᵀF_x
    /// (state regularisation): the box QP (unbounded without torque limits,
    /// where it is a single Cholesky solve), then K_f = −Q̃_ff⁻¹ Q̃_uz,f on the
    /// free rows, 0 on clamped ones.
    fn gains(&mut self, ocp: &Ocp, t: usize) -> Result<(), &'static str> {
        let (nx, nu, nz) = (self.nx, self.nu, self.nz);
        self.quu_reg.copy_from(&self.quu);
        self.quz_reg.copy_from(&self.quz);
        if self.mu > 0.0 {
            let (fx, fu) = (&self.fx[t], &self.fu[t]);
            self.quu_reg.gemm_tr(self.mu, fu, fu, 1.0);
            self.quz_reg
                .view_mut((0, 0), (nu, nx))
                .gemm_tr(self.mu, fu, fx, 1.0);
        }
        let kt = &mut self.k[t * nu..(t + 1) * nu];
        match &ocp.umax {
            Some(lim) => {
                let u = &self.traj.us[t * nu..(t + 1) * nu];
                for i in 0..nu {
                    self.lo[i] = -lim[i] - u[i];
                    self.hi[i] = lim[i] - u[i];
                }
            }
            None => {
                // Warm starts only matter for the active set; a cold start
                // makes the unbounded solve exactly −Q̃_uu⁻¹ Q_u.
                for v in kt.iter_mut() {
                    *v = 0.0;
                }
            }
        }
        self.qp
            .solve(
                &self.quu_reg,
                self.qu.as_slice(),
                &self.lo,
                &self.hi,
                kt,
                self.settings.box_qp_iterations,
            )
            .map_err(|_| "Q_uu + μF_uᵀF_u is not positive definite")?;
        kt.copy_from_slice(&self.qp.x);
        let gain = &mut self.gain[t];
        gain.fill(0.0);
        let nf = self.qp.nfree;
        for c in 0..nz {
            for a in 0..nf {
                self.col[a] = self.quz_reg[(self.qp.idx[a], c)];
            }
            cholesky_solve(&self.qp.chol, nf, &mut self.col[..nf]);
            for a in 0..nf {
                gain[(self.qp.idx[a], c)] = -self.col[a];
            }
        }
        Ok(())
    }

    /// V_z, V_zz at step t from the Q terms and the (possibly regularised)
    /// gains, in the forms that stay exact for suboptimal gains
    /// (Tassa et al. 2012, eq. 11).
    fn value_update(&mut self, t: usize) {
        let nu = self.nu;
        let kt = &self.k[t * nu..(t + 1) * nu];
        let gain = &self.gain[t];
        // w = Q_uu k + Q_u, then V_z = Q_z + K_zᵀ w + Q_uzᵀ k.
        for i in 0..nu {
            let mut s = self.qu[i];
            for j in 0..nu {
                s += self.quu[(i, j)] * kt[j];
            }
            self.col[i] = s;
        }
        for a in 0..self.nz {
            let mut s = self.qz[a];
            for i in 0..nu {
                s += gain[(i, a)] * self.col[i] + self.quz[(i, a)] * kt[i];
            }
            self.vz[a] = s;
        }
        mul_into(&mut self.quu_k, &self.quu, gain);
        self.vzz.copy_from(&self.qzz);
        self.vzz.gemm_tr(1.0, gain, &self.quu_k, 1.0);
        self.vzz.gemm_tr(2.0, gain, &self.quz, 1.0);
        // Q_zz and K_zᵀQ_uuK_z are symmetric; symmetrising 2K_zᵀQ_uz gives
        // K_zᵀQ_uz + Q_uzᵀK_z, and removes rounding asymmetry.
        for a in 0..self.nz {
            for b in 0..a {
                let s = 0.5 * (self.vzz[(a, b)] + self.vzz[(b, a)]);
                self.vzz[(a, b)] = s;
                self.vzz[(b, a)] = s;
            }
        }
    }

    /// One backward pass at the current iterate, μ and ν. On success the
    /// gains, δν and the forward-pass feedforward k_t + Kν_t δν are set.
    /// Keeps V_x,t and V_xν,t for the multiplier estimates.
    fn store_value(&mut self, t: usize) {
        let (nx, m) = (self.nx, self.m);
        self.vx_all[t * nx..(t + 1) * nx].copy_from_slice(&self.vz.as_slice()[..nx]);
        for i in 0..nx {
            for a in 0..m {
                self.vxv_all[t][(i, a)] = self.vzz[(i, nx + a)];
            }
        }
    }

    pub(super) fn backward(&mut self, ocp: &Ocp) -> Result<(), &'static str> {
        let (nx, nu, m, n_steps) = (self.nx, self.nu, self.m, self.steps);
        self.passes[0] += 1;
        self.passes[1] += self.tensor as usize;
        // Terminal value: soft terminal cost plus the step-N constraints.
        self.qz.fill(0.0);
        self.qzz.fill(0.0);
        if let Some(w) = ocp.terminal_weight {
            let xn = &self.traj.xs[n_steps * nx..];
            for i in 0..nx {
                self.qz[i] = 2.0 * w * (xn[i] - ocp.goal[i]);
                self.qzz[(i, i)] = 2.0 * w;
            }
        }
        self.add_constraints(ocp, n_steps);
        self.vz.copy_from(&self.qz);
        self.vzz.copy_from(&self.qzz);
        self.store_value(n_steps);
        for t in (0..n_steps).rev() {
            self.expand(ocp, t);
            self.add_constraints(ocp, t);
            self.gains(ocp, t)?;
            self.qu_all[t * nu..(t + 1) * nu].copy_from_slice(self.qu.as_slice());
            for i in 0..nu {
                for a in 0..m {
                    self.quv_all[t][(i, a)] = self.quz[(i, nx + a)];
                }
            }
            self.value_update(t);
            self.store_value(t);
            if !(self.vz.iter().all(|v| v.is_finite()) && self.vzz.iter().all(|v| v.is_finite())) {
                return Err("non-finite value function");
            }
        }
        // δν = (−V_νν)⁻¹ V_ν at t = 0, where δx_0 = 0.
        if m > 0 {
            let mut ok = false;
            for ridge in [0.0, 1e-12] {
                let mut diag: f64 = 0.0;
                for a in 0..m {
                    diag = diag.max(-self.vzz[(nx + a, nx + a)]);
                }
                for a in 0..m {
                    for b in 0..m {
                        self.nvv[(a, b)] = -self.vzz[(nx + a, nx + b)];
                    }
                    self.nvv[(a, a)] += ridge * diag;
                }
                if cholesky(&mut self.nvv, m) {
                    ok = true;
                    break;
                }
            }
            if !ok {
                return Err("−V_νν is not positive definite (constraints not controllable)");
            }
            self.dmult.copy_from_slice(&self.vz.as_slice()[nx..]);
            cholesky_solve(&self.nvv, m, &mut self.dmult);
        }
        for t in 0..n_steps {
            let gain = &self.gain[t];
            for i in 0..nu {
                let mut s = self.k[t * nu + i];
                for a in 0..m {
                    s += gain[(i, nx + a)] * self.dmult[a];
                }
                self.ff[t * nu + i] = s;
            }
        }
        Ok(())
    }
}
