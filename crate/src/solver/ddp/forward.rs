//! The forward pass: the predicted merit slope along the linearised
//! closed-loop step, the merit itself, and the backtracking line search.

use super::Ddp;
use crate::problem::Ocp;

impl Ddp {
    /// Σ_j [ν⁺_jᵀ c_j + ½ρ‖c_j‖²] over the constraints at step t, and (when
    /// `dx` is given) its two slope parts ν⁺ᵀ C δx and cᵀ C δx.
    fn constraint_terms(
        &mut self,
        ocp: &Ocp,
        t: usize,
        x: &[f64],
        dx: Option<&[f64]>,
    ) -> (f64, f64, f64) {
        let nx = self.nx;
        let plant = &ocp.model;
        let (mut value, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for (k, c) in ocp.constraints.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let (o, d) = (self.offset[k], c.dim());
            c.eval(plant, x, &mut self.cval[..d]);
            if let Some(dx) = dx {
                c.jacobian(plant, x, &mut self.cjac);
                for r in 0..d {
                    let mut cd = 0.0;
                    for i in 0..nx {
                        cd += self.cjac[(r, i)] * dx[i];
                    }
                    s1 += self.mult_plus[o + r] * cd;
                    s2 += self.cval[r] * cd;
                }
            }
            for r in 0..d {
                let cr = self.cval[r];
                value += self.mult_plus[o + r] * cr + 0.5 * self.rho * cr * cr;
            }
        }
        (value, s1, s2)
    }

    /// Dφ, the first-order change of the merit φ = J + ν⁺ᵀc + ½ρ‖c‖² along
    /// the linearised closed-loop full step (δx_0 = 0,
    /// δu_t = clamp(u_t + k_t + Kν_t δν + K_t δx_t) − u_t,
    /// δx_{t+1} = F_x δx_t + F_u δu_t). Raises ρ if needed so that
    /// Dφ ≤ ½ρ cᵀCδx < 0 whenever the step reduces the violation to first
    /// order (the usual SQP penalty rule, Nocedal & Wright §18.3).
    pub(super) fn predict(&mut self, ocp: &Ocp) {
        if !self.newton {
            self.dmult.fill(0.0);
            self.ff.copy_from_slice(&self.k);
        }
        self.sweep(ocp);
        if self.slope >= 0.0 && self.m > 0 && self.newton {
            // The multiplier step does not descend (torque limits truncate
            // it, or the model is poor): take the augmented-Lagrangian step
            // at fixed ν instead, whose feedforward k descends φ(·; ν).
            self.dmult.fill(0.0);
            self.ff.copy_from_slice(&self.k);
            self.sweep(ocp);
        }
    }

    fn sweep(&mut self, ocp: &Ocp) {
        let (nx, nu, n_steps) = (self.nx, self.nu, self.steps);
        for i in 0..self.m {
            self.mult_plus[i] = self.mult[i] + self.dmult[i];
        }
        self.dx.fill(0.0);
        let (mut dj, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for t in 0..=n_steps {
            let xt = &self.traj.xs[t * nx..(t + 1) * nx];
            let mut xbuf = [0.0; crate::model::MAX_STATE];
            xbuf[..nx].copy_from_slice(xt);
            if ocp.constraints.iter().any(|c| c.step == t) {
                let mut dxbuf = [0.0; crate::model::MAX_STATE];
                dxbuf[..nx].copy_from_slice(&self.dx);
                let (_, a, b) = self.constraint_terms(ocp, t, &xbuf[..nx], Some(&dxbuf[..nx]));
                s1 += a;
                s2 += b;
            }
            if self.p > 0 {
                let mut dxt = [0.0; crate::model::MAX_STATE];
                dxt[..nx].copy_from_slice(&self.dx);
                s1 += self.path_merit(ocp, t, &xbuf[..nx], Some(&dxt[..nx])).1;
            }
            if t == n_steps {
                if let Some(w) = ocp.terminal_weight {
                    for i in 0..nx {
                        dj += 2.0 * w * (xbuf[i] - ocp.goal[i]) * self.dx[i];
                    }
                }
                break;
            }
            let u = &self.traj.us[t * nu..(t + 1) * nu];
            let (gain, nz) = (self.gain[t].as_slice(), self.nz);
            for i in 0..nu {
                let kx = &gain[i * nz..i * nz + nx];
                let s =
                    self.ff[t * nu + i] + kx.iter().zip(&self.dx).map(|(g, d)| g * d).sum::<f64>();
                let mut target = u[i] + s;
                ocp_clamp(ocp, i, &mut target);
                self.du[i] = target - u[i];
                dj += 2.0 * ocp.r[i] * u[i] * self.du[i];
            }
            if self.s > 0 {
                let (mut dxt, mut dut) = (
                    [0.0; crate::model::MAX_STATE],
                    [0.0; crate::model::MAX_STATE],
                );
                dxt[..nx].copy_from_slice(&self.dx);
                dut[..nu].copy_from_slice(&self.du);
                s1 += self.stage_slope(ocp, t, &dxt[..nx], &dut[..nu]);
            }
            for i in 0..nx {
                dj += 2.0 * ocp.q[i] * (xbuf[i] - ocp.goal[i]) * self.dx[i];
            }
            // δx' = F_x δx + F_u δu by contiguous columns (same summation
            // order per entry as row by row).
            let (fx, fu) = (self.fx[t].as_slice(), self.fu[t].as_slice());
            let next = &mut self.dx_next;
            next.fill(0.0);
            for (col, d) in fx.chunks_exact(nx).zip(&self.dx) {
                for (n, f) in next.iter_mut().zip(col) {
                    *n += f * d;
                }
            }
            for (col, d) in fu.chunks_exact(nx).zip(&self.du) {
                for (n, f) in next.iter_mut().zip(col) {
                    *n += f * d;
                }
            }
            std::mem::swap(&mut self.dx, &mut self.dx_next);
        }
        let base = dj + s1;
        if s2 < 0.0 && base + self.rho * s2 > 0.5 * self.rho * s2 {
            self.rho = (2.0 * base / -s2).min(self.settings.max_penalty);
        }
        self.slope = base + self.rho * s2;
    }

    /// φ(trial) − φ(current), summed term by term so that it is exact to
    /// the rounding of the differences themselves, not of φ ≈ 1e4: ℓ̂ − ℓ =
    /// (û − u)ᵀR(û + u) + (x̂ − x)ᵀQ(x̂ + x − 2x_g), and likewise for the
    /// terminal and constraint terms. Without this, the last iLQR steps
    /// (changes of 1e−10 in J) drown in the rounding of J itself.
    pub(super) fn merit_change(&mut self, ocp: &Ocp) -> f64 {
        let (nx, nu) = (self.nx, self.nu);
        let (a, b) = (&self.trial, &self.traj);
        let mut d = 0.0;
        for t in 0..self.steps {
            for i in 0..nu {
                let (p, q) = (a.us[t * nu + i], b.us[t * nu + i]);
                d += ocp.r[i] * (p - q) * (p + q);
            }
            if ocp.has_state_cost() {
                for i in 0..nx {
                    let (p, q) = (a.xs[t * nx + i], b.xs[t * nx + i]);
                    d += ocp.q[i] * (p - q) * (p + q - 2.0 * ocp.goal[i]);
                }
            }
        }
        let n = self.steps;
        if let Some(w) = ocp.terminal_weight {
            for i in 0..nx {
                let (p, q) = (a.xs[n * nx + i], b.xs[n * nx + i]);
                d += w * (p - q) * (p + q - 2.0 * ocp.goal[i]);
            }
        }
        let plant = &ocp.model;
        let mut cb = [0.0; crate::model::MAX_STATE];
        for (k, c) in ocp.constraints.iter().enumerate() {
            let (o, m, t) = (self.offset[k], c.dim(), c.step);
            c.eval(plant, &a.xs[t * nx..(t + 1) * nx], &mut self.cval[..m]);
            match &c.kind {
                // Linear: ĉ − c = x̂ − x exactly, without the offset.
                crate::problem::ConstraintKind::State { index, .. } => {
                    for (r, &i) in index.iter().enumerate() {
                        cb[r] = a.xs[t * nx + i] - b.xs[t * nx + i];
                    }
                }
                _ => {
                    let mut cc = [0.0; crate::model::MAX_STATE];
                    c.eval(plant, &b.xs[t * nx..(t + 1) * nx], &mut cc[..m]);
                    for r in 0..m {
                        cb[r] = self.cval[r] - cc[r];
                    }
                }
            }
            for r in 0..m {
                // ĉ² − c² = (ĉ − c)(ĉ + c) = (ĉ − c)(2ĉ − (ĉ − c)).
                let dc = cb[r];
                let ch = self.cval[r];
                d += self.mult_plus[o + r] * dc + 0.5 * self.rho * dc * (2.0 * ch - dc);
            }
        }
        if self.p > 0 {
            let mut x = [0.0; crate::model::MAX_STATE];
            for t in 1..=n {
                x[..nx].copy_from_slice(&self.trial.xs[t * nx..(t + 1) * nx]);
                d += self.path_merit(ocp, t, &x[..nx], None).0;
                x[..nx].copy_from_slice(&self.traj.xs[t * nx..(t + 1) * nx]);
                d -= self.path_merit(ocp, t, &x[..nx], None).0;
            }
        }
        d + self.stage_merit_change(ocp)
    }

    /// Closed-loop rollout into `trial` with step α; false if it went
    /// non-finite.
    pub(super) fn rollout(&mut self, ocp: &Ocp, alpha: f64) -> bool {
        let (nx, nu) = (self.nx, self.nu);
        self.passes[2] += 1;
        self.trial.xs[..nx].copy_from_slice(&ocp.x0);
        for t in 0..self.steps {
            let (gain, nz) = (self.gain[t].as_slice(), self.nz);
            let x = &self.traj.xs[t * nx..(t + 1) * nx];
            let u = &self.traj.us[t * nu..(t + 1) * nu];
            let (done, rest) = self.trial.xs.split_at_mut((t + 1) * nx);
            let xh = &done[t * nx..];
            let uh = &mut self.trial.us[t * nu..(t + 1) * nu];
            for i in 0..nu {
                let kx = &gain[i * nz..i * nz + nx];
                let mut s = u[i] + alpha * self.ff[t * nu + i];
                for j in 0..nx {
                    s += kx[j] * (xh[j] - x[j]);
                }
                ocp_clamp(ocp, i, &mut s);
                uh[i] = s;
            }
            let next = &mut rest[..nx];
            ocp.model.step(t, xh, uh, next);
            if !next.iter().all(|v| v.is_finite()) {
                return false;
            }
        }
        true
    }

    /// Backtracking over α ∈ {1, β, β², …} ≥ `min_step`; returns the accepted
    /// α (its trajectory left in `trial`) or 0. Accepts when
    /// φ(α) − φ(0) ≤ c₁ α Dφ + ε, with ε = 1e−15 (1 + J) absorbing what
    /// rounding remains in the term-wise difference.
    pub(super) fn line_search(&mut self, ocp: &Ocp) -> f64 {
        let eps = 1e-15 * (1.0 + self.cost.abs());
        if self.slope > eps {
            return 0.0;
        }
        let mut alpha = 1.0;
        while alpha >= self.settings.min_step {
            if self.rollout(ocp, alpha) {
                let dphi = self.merit_change(ocp);
                if dphi.is_finite() && dphi <= self.settings.armijo * alpha * self.slope + eps {
                    self.accepted_change = dphi;
                    return alpha;
                }
            }
            alpha *= self.settings.backtrack;
        }
        0.0
    }
}

fn ocp_clamp(ocp: &Ocp, i: usize, v: &mut f64) {
    if let Some(lim) = &ocp.umax {
        *v = v.clamp(-lim[i], lim[i]);
    }
}
