//! The backward pass: Q-function expansion, gains by Cholesky or box QP,
//! the value update, and at t = 0 the multiplier step δν. The maths is in
//! the module documentation of [`super`].

use super::Ddp;
use crate::diff::plant::weighted_hessian;
use crate::numeric::dense::{cholesky, cholesky_solve, nn, tn};
use crate::problem::Ocp;

impl Ddp {
    /// Adds the step-`t` constraint terms of the augmented Lagrangian
    /// νᵀc + ½ρ‖c‖², at the current iterate, into (qz, qzz), with
    /// w = ν + ρc: Q_x += Cᵀw, Q_xx += ρCᵀC + Σ_r w_r ∇²c_r, Q_xν = Cᵀ,
    /// Q_ν = c.
    fn add_constraints(&mut self, ocp: &Ocp, t: usize) {
        let nx = self.nx;
        let plant = &ocp.model;
        let x = &self.traj.xs[t * nx..(t + 1) * nx];
        let mut w = [0.0; crate::model::MAX_STATE];
        for (k, c) in ocp.constraints.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let (o, d) = (self.offset[k], c.dim());
            c.eval(plant, x, &mut self.cval[..d]);
            c.jacobian(plant, x, &mut self.cjac);
            for r in 0..d {
                w[r] = self.mult[o + r] + self.rho * self.cval[r];
            }
            c.weighted_hessian(plant, x, &w[..d], &mut self.chess);
            let (nz, coupled) = (self.nz, self.nz > nx);
            let qzz = self.qzz.as_mut_slice();
            for i in 0..nx {
                let mut g = 0.0;
                for r in 0..d {
                    g += self.cjac[(r, i)] * w[r];
                    if coupled {
                        qzz[(nx + o + r) * nz + i] += self.cjac[(r, i)];
                        qzz[i * nz + nx + o + r] += self.cjac[(r, i)];
                    }
                }
                self.qz[i] += g;
                for j in 0..nx {
                    let mut h = 0.0;
                    for r in 0..d {
                        h += self.cjac[(r, i)] * self.cjac[(r, j)];
                    }
                    qzz[j * nz + i] += self.chess[(i, j)] + self.rho * h;
                }
            }
            if coupled {
                for r in 0..d {
                    self.qz[nx + o + r] += self.cval[r];
                }
            }
        }
        self.add_path(ocp, t);
    }

    /// Q_z, Q_u, Q_zz, Q_zu, Q_uu at step t from V' = (vz, vzz). Only the
    /// x rows and columns change: Q_νν = V'_νν, Q_νx = (V'_νx F_x),
    /// Q_νu = V'_νx F_u and Q_ν = V'_ν, since ν_{t+1} = ν_t.
    ///
    /// Q_zu (nz × nu) is kept rather than Q_uz, and the gains as K_zᵀ, so
    /// that every product below runs along contiguous columns of length nz
    /// or nx; with nu = 2 the other orientation is dot products of length 2,
    /// whose overhead is a large part of a DDP solve on seed.
    fn expand<const NX: usize, const NU: usize, const NZ: usize>(&mut self, ocp: &Ocp, t: usize) {
        let (nx, nu, nz) = self.dims::<NX, NU, NZ>();
        let fx = self.fx[t].as_slice();
        let fu = self.fu[t].as_slice();
        let x = &self.traj.xs[t * nx..(t + 1) * nx];
        let u = &self.traj.us[t * nu..(t + 1) * nu];
        let vzz = self.vzz.as_slice();
        let vz = self.vz.as_slice();
        // V'_{z,x} F_x and V'_{z,x} F_u (the x columns of V'_zz are its
        // leading nz·nx entries).
        let vf_x = self.vf_x.as_mut_slice();
        let vf_u = self.vf_u.as_mut_slice();
        nn::<NX, NU, NZ>((nz, nx, nx), 0.0, vzz, nz, fx, nx, vf_x, nz);
        nn::<NX, NU, NZ>((nz, nx, nu), 0.0, vzz, nz, fu, nx, vf_u, nz);
        let qzz = self.qzz.as_mut_slice();
        tn::<NX, NU, NZ>((nx, nx, nx), 1.0, fx, nx, vf_x, nz, 0.0, qzz, nz);
        for a in nx..nz {
            for j in 0..nx {
                let v = vf_x[j * nz + a];
                qzz[j * nz + a] = v;
                qzz[a * nz + j] = v;
            }
            qzz[a * nz + nx..(a + 1) * nz].copy_from_slice(&vzz[a * nz + nx..(a + 1) * nz]);
        }
        let quu = self.quu.as_mut_slice();
        tn::<NX, NU, NZ>((nx, nu, nu), 1.0, fu, nx, vf_u, nz, 0.0, quu, nu);
        // Q_xu = F_xᵀ (V'_xx F_u), Q_νu = V'_νx F_u.
        let qzu = self.qzu.as_mut_slice();
        tn::<NX, NU, NZ>((nx, nx, nu), 1.0, fx, nx, vf_u, nz, 0.0, qzu, nz);
        for i in 0..nu {
            qzu[i * nz + nx..(i + 1) * nz].copy_from_slice(&vf_u[i * nz + nx..(i + 1) * nz]);
        }
        let qz = self.qz.as_mut_slice();
        tn::<NX, NU, NZ>((nx, nx, 1), 1.0, fx, nx, vz, nz, 0.0, qz, nz);
        qz[nx..nz].copy_from_slice(&vz[nx..nz]);
        let qu = self.qu.as_mut_slice();
        tn::<NX, NU, NZ>((nx, nu, 1), 1.0, fu, nx, vz, nz, 0.0, qu, nu);
        // ℓ = uᵀRu + (x − x_g)ᵀQ(x − x_g): diagonal, no cross term.
        for i in 0..nx {
            qz[i] += 2.0 * ocp.q[i] * (x[i] - ocp.goal[i]);
            qzz[i * nz + i] += 2.0 * ocp.q[i];
        }
        for i in 0..nu {
            qu[i] += 2.0 * ocp.r[i] * u[i];
            quu[i * nu + i] += 2.0 * ocp.r[i];
        }
        if self.tensor {
            weighted_hessian(&ocp.model, t, x, u, &vz[..nx], &mut self.hess);
            let h = self.hess.as_slice();
            let nh = nx + nu;
            for j in 0..nx {
                for i in 0..nx {
                    qzz[j * nz + i] += h[j * nh + i];
                }
            }
            for j in 0..nu {
                for i in 0..nx {
                    qzu[j * nz + i] += h[(nx + j) * nh + i];
                }
                for i in 0..nu {
                    quu[j * nu + i] += h[(nx + j) * nh + nx + i];
                }
            }
        }
    }

    /// k_t and K_z,t from Q̃_uu = Q_uu + μF_uᵀF_u and Q̃_xu = Q_xu + μF_xᵀF_u
    /// (state regularisation): the box QP (unbounded without torque limits,
    /// where it is a single Cholesky solve), then K_f = −Q̃_ff⁻¹ Q̃_uz,f on the
    /// free rows, 0 on clamped ones, stored as K_zᵀ = −Q̃_zf Q̃_ff⁻¹.
    fn gains<const NX: usize, const NU: usize, const NZ: usize>(
        &mut self,
        ocp: &Ocp,
        t: usize,
    ) -> Result<(), &'static str> {
        let (nx, nu, nz) = self.dims::<NX, NU, NZ>();
        self.quu_reg.copy_from(&self.quu);
        self.qzu_reg.copy_from(&self.qzu);
        if self.mu > 0.0 {
            let (fx, fu) = (self.fx[t].as_slice(), self.fu[t].as_slice());
            let mu = self.mu;
            tn::<NX, NU, NZ>(
                (nx, nu, nu),
                mu,
                fu,
                nx,
                fu,
                nx,
                1.0,
                self.quu_reg.as_mut_slice(),
                nu,
            );
            tn::<NX, NU, NZ>(
                (nx, nx, nu),
                mu,
                fx,
                nx,
                fu,
                nx,
                1.0,
                self.qzu_reg.as_mut_slice(),
                nz,
            );
        }
        let kt = &mut self.k[t * nu..(t + 1) * nu];
        let solved = match &ocp.umax {
            Some(lim) => {
                let u = &self.traj.us[t * nu..(t + 1) * nu];
                for i in 0..nu {
                    self.lo[i] = -lim[i] - u[i];
                    self.hi[i] = lim[i] - u[i];
                }
                self.qp.solve(
                    &self.quu_reg,
                    self.qu.as_slice(),
                    &self.lo,
                    &self.hi,
                    kt,
                    self.settings.box_qp_iterations,
                )
            }
            None => self.qp.solve_unbounded(&self.quu_reg, self.qu.as_slice()),
        };
        solved.map_err(|_| "Q_uu + μF_uᵀF_u is not positive definite")?;
        kt.copy_from_slice(&self.qp.x);
        let gain = self.gain[t].as_mut_slice();
        gain.fill(0.0);
        let nf = self.qp.nfree;
        // X = −Q̃_zf H_ff⁻¹, i.e. X L Lᵀ = −Q̃_zf with H_ff = L Lᵀ: solve
        // Y Lᵀ = −Q̃_zf then X L = Y, column by column (each nz long).
        let qzu = self.qzu_reg.as_slice();
        let l = self.qp.chol.as_slice();
        let ld = self.qp.chol.nrows();
        for a in 0..nf {
            let src = self.qp.idx[a];
            for (g, q) in gain[a * nz..(a + 1) * nz]
                .iter_mut()
                .zip(&qzu[src * nz..(src + 1) * nz])
            {
                *g = -q;
            }
        }
        for a in 0..nf {
            // Column a of Y: (−Q̃_z,a − Σ_{b<a} Y_b L_ab) / L_aa.
            let (done, rest) = gain.split_at_mut(a * nz);
            let ya = &mut rest[..nz];
            for b in 0..a {
                let lab = l[b * ld + a];
                for (y, yb) in ya.iter_mut().zip(&done[b * nz..(b + 1) * nz]) {
                    *y -= lab * yb;
                }
            }
            let inv = 1.0 / l[a * ld + a];
            ya.iter_mut().for_each(|y| *y *= inv);
        }
        for a in (0..nf).rev() {
            // Column a of X: (Y_a − Σ_{b>a} X_b L_ba) / L_aa.
            let (head, tail) = gain.split_at_mut((a + 1) * nz);
            let xa = &mut head[a * nz..];
            for b in a + 1..nf {
                let lba = l[a * ld + b];
                for (x, xb) in xa.iter_mut().zip(&tail[(b - a - 1) * nz..(b - a) * nz]) {
                    *x -= lba * xb;
                }
            }
            let inv = 1.0 / l[a * ld + a];
            xa.iter_mut().for_each(|x| *x *= inv);
        }
        // Scatter the free columns to their components (idx is increasing,
        // so moving from the back never overwrites a column still needed).
        if nf < nu {
            for a in (0..nf).rev() {
                let dst = self.qp.idx[a];
                if dst != a {
                    gain.copy_within(a * nz..(a + 1) * nz, dst * nz);
                    gain[a * nz..(a + 1) * nz].fill(0.0);
                }
            }
        }
        Ok(())
    }

    /// V_z, V_zz at step t from the Q terms and the (possibly regularised)
    /// gains, in the forms that stay exact for suboptimal gains
    /// (Tassa et al. 2012, eq. 11).
    fn value_update<const NX: usize, const NU: usize, const NZ: usize>(&mut self, t: usize) {
        let (_, nu, nz) = self.dims::<NX, NU, NZ>();
        let kt = &self.k[t * nu..(t + 1) * nu];
        let gain = self.gain[t].as_slice(); // K_zᵀ, nz × nu
        let (quu, qzu) = (self.quu.as_slice(), self.qzu.as_slice());
        // w = Q_uu k + Q_u, then V_z = Q_z + K_zᵀ w + Q_zu k.
        let w = &mut self.col[..nu];
        nn::<NX, NU, NZ>((nu, nu, 1), 0.0, quu, nu, kt, nu, w, nu);
        for (wi, qi) in w.iter_mut().zip(self.qu.iter()) {
            *wi += qi;
        }
        let vz = self.vz.as_mut_slice();
        vz.copy_from_slice(self.qz.as_slice());
        for i in 0..nu {
            let (wi, ki) = (w[i], kt[i]);
            let (g, q) = (&gain[i * nz..(i + 1) * nz], &qzu[i * nz..(i + 1) * nz]);
            for ((v, g), q) in vz.iter_mut().zip(g).zip(q) {
                *v += g * wi + q * ki;
            }
        }
        // V_zz = Q_zz + K_zᵀ Wᵀ with Wᵀ = K_zᵀ Q_uu + 2 Q_zu (nz × nu), a
        // rank-nu update, then symmetrised: Q_zz and K_zᵀQ_uuK_z are
        // symmetric, and the symmetric part of 2K_zᵀQ_uz is
        // K_zᵀQ_uz + Q_uzᵀK_z (this also removes rounding asymmetry).
        let wt = self.wt.as_mut_slice();
        nn::<NX, NU, NZ>((nz, nu, nu), 0.0, gain, nz, quu, nu, wt, nz);
        for (a, b) in wt.iter_mut().zip(qzu) {
            *a += 2.0 * b;
        }
        let vzz = self.vzz.as_mut_slice();
        vzz.copy_from_slice(self.qzz.as_slice());
        for i in 0..nu {
            let gi = &gain[i * nz..(i + 1) * nz];
            let wi = &wt[i * nz..(i + 1) * nz];
            for (col, &wji) in vzz.chunks_exact_mut(nz).zip(wi) {
                for (v, g) in col.iter_mut().zip(gi) {
                    *v += g * wji;
                }
            }
        }
        for a in 0..nz {
            for b in 0..a {
                let s = 0.5 * (vzz[b * nz + a] + vzz[a * nz + b]);
                vzz[b * nz + a] = s;
                vzz[a * nz + b] = s;
            }
        }
    }

    /// Keeps V_x,t and V_xν,t for the multiplier estimates (V_xν only
    /// when ν is part of the state; in the fixed-ν phase δν = 0 and it is
    /// not used).
    fn store_value<const NX: usize, const NU: usize, const NZ: usize>(&mut self, t: usize) {
        let (nx, _, nz) = self.dims::<NX, NU, NZ>();
        self.vx_all[t * nx..(t + 1) * nx].copy_from_slice(&self.vz.as_slice()[..nx]);
        if nz == nx {
            return;
        }
        let vzz = self.vzz.as_slice();
        // Column a of V_xν is rows 0..nx of column nx + a of V_zz.
        for (a, col) in self.vxv_all[t]
            .as_mut_slice()
            .chunks_exact_mut(nx)
            .enumerate()
        {
            col.copy_from_slice(&vzz[(nx + a) * nz..(nx + a) * nz + nx]);
        }
    }

    /// (nx, nu, nz), compile-time constants where the const parameters are
    /// non-zero (the fixed-size sweeps of every link count, see
    /// [`Ddp::backward`], with nz at run time), else the run-time sizes: with run-time bounds,
    /// loop and bounds-check overhead in these short loops is most of the
    /// pass.
    #[inline(always)]
    fn dims<const NX: usize, const NU: usize, const NZ: usize>(&self) -> (usize, usize, usize) {
        if NX == 0 {
            (self.nx, self.nu, self.nz)
        } else {
            debug_assert_eq!((NX, NU), (self.nx, self.nu));
            (NX, NU, if NZ == 0 { self.nz } else { NZ })
        }
    }

    /// The Riccati sweep t = N−1 … 0 of [`Ddp::backward`].
    fn sweep_back<const NX: usize, const NU: usize, const NZ: usize>(
        &mut self,
        ocp: &Ocp,
    ) -> Result<(), &'static str> {
        let (nx, nu, nz) = self.dims::<NX, NU, NZ>();
        let m = nz - nx;
        for t in (0..self.steps).rev() {
            self.expand::<NX, NU, NZ>(ocp, t);
            self.add_constraints(ocp, t);
            self.add_stage(ocp, t);
            self.gains::<NX, NU, NZ>(ocp, t)?;
            self.qu_all[t * nu..(t + 1) * nu].copy_from_slice(self.qu.as_slice());
            let qzu = self.qzu.as_slice();
            let quv = self.quv_all[t].as_mut_slice();
            for i in 0..nu {
                for a in 0..m {
                    quv[a * nu + i] = qzu[i * nz + nx + a];
                }
            }
            self.value_update::<NX, NU, NZ>(t);
            self.store_value::<NX, NU, NZ>(t);
            // One sum, not a test per entry: a NaN or ±∞ anywhere makes it
            // non-finite (and so does overflow, which is as fatal).
            let sum: f64 = self.vz.as_slice()[..nz].iter().sum::<f64>()
                + self.vzz.as_slice()[..nz * nz].iter().sum::<f64>();
            if !sum.is_finite() {
                return Err("non-finite value function");
            }
        }
        Ok(())
    }

    /// One backward pass at the current iterate, μ and ν. On success the
    /// gains, δν and the forward-pass feedforward k_t + Kν_t δν are set.
    ///
    /// In the fixed-ν phase (`newton` false) δν = 0, so the ν rows and
    /// columns of z would be computed only to be multiplied by zero: the
    /// pass then runs on z = x alone (nz = nx, all blocks packed with that
    /// leading dimension). The x parts are the same numbers either way;
    /// on seed, 13 of 20 backward passes are in that phase, and this took a
    /// tenth off the solve (callgrind).
    pub(super) fn backward(&mut self, ocp: &Ocp) -> Result<(), &'static str> {
        let (nx, nu, n_steps) = (self.nx, self.nu, self.steps);
        let m = if self.newton { self.m } else { 0 };
        self.nz = nx + m;
        self.passes[0] += 1;
        self.passes[1] += self.tensor as usize;
        // Terminal value: soft terminal cost plus the step-N constraints.
        self.qz.fill(0.0);
        self.qzz.fill(0.0);
        if let Some(w) = ocp.terminal_weight {
            let xn = &self.traj.xs[n_steps * nx..];
            let nz = self.nz;
            for i in 0..nx {
                self.qz[i] = 2.0 * w * (xn[i] - ocp.goal[i]);
                self.qzz.as_mut_slice()[i * nz + i] = 2.0 * w;
            }
        }
        self.add_constraints(ocp, n_steps);
        self.vz.copy_from(&self.qz);
        self.vzz.copy_from(&self.qzz);
        self.store_value::<0, 0, 0>(n_steps);
        // Natively fixed state and control sizes for every link count
        // (`crate::links!`); the augmented size nz = nx + m, which depends on
        // the constraints, stays a run-time bound. In wasm the sweep is
        // generic: eight fixed-size instances do not fit the page's 400 KB
        // (gzipped). The fixed sizes are an arm's (n_x = 2 n_u); a
        // character's are generic.
        if cfg!(target_arch = "wasm32") || !crate::numeric::arm_sizes(nx, nu) {
            self.sweep_back::<0, 0, 0>(ocp)?;
        } else {
            crate::links!(nu, |N, NX, _K, _NX2| self.sweep_back::<NX, N, 0>(ocp)?);
        }
        // δν = (−V_νν)⁻¹ V_ν at t = 0, where δx_0 = 0.
        if m > 0 {
            let mut ok = false;
            let (nz, vzz) = (self.nz, self.vzz.as_slice());
            for ridge in [0.0, 1e-12] {
                let mut diag: f64 = 0.0;
                for a in 0..m {
                    diag = diag.max(-vzz[(nx + a) * nz + nx + a]);
                }
                for a in 0..m {
                    for b in 0..m {
                        self.nvv[(a, b)] = -vzz[(nx + b) * nz + nx + a];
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
            // k_t + Kν_t δν; Kν_t is the ν columns of K_z,t.
            let nz = self.nz;
            let gain = self.gain[t].as_slice();
            for i in 0..nu {
                let kv = &gain[i * nz + nx..(i + 1) * nz];
                let s: f64 = kv.iter().zip(&self.dmult).map(|(g, d)| g * d).sum();
                self.ff[t * nu + i] = self.k[t * nu + i] + s;
            }
        }
        Ok(())
    }
}
