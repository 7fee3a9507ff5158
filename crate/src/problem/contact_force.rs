//! Stage rows h_t(x_t, u_t) ≥ 0 at t = 0 … N − 1: the unilateral contact
//! and the friction cone of every point a character's schedule holds.
//!
//! The contact dynamics hold a point in place with whatever force λ =
//! (f_x, f_y) that takes ([`crate::model::tree::contact`]); the ground can
//! only push, and only within Coulomb's cone. Per contact point c, three
//! rows, in this order:
//!
//! ```text
//!     f_y ≥ 0,    μ f_y − f_x ≥ 0,    μ f_y + f_x ≥ 0      (c held during step t)
//! ```
//!
//! with λ the force at the step's start (after a touchdown's impact, under
//! u_t: [`Character::contact_forces`]). In the plane the cone |f_x| ≤ μ f_y
//! is these two half-planes exactly. A row whose point is not held reads 1
//! with zero derivatives, so every step keeps the same row count (as the
//! path rows do, [`super::path`]). An arm has none.
//!
//! The derivatives are dual numbers through the contact dynamics over
//! z = (x, u), by the engine of the step's own ([`crate::diff::tree`]).

use super::Ocp;
use crate::diff::tree::{first_order, second_order, StageFunction};
use crate::diff::Real;
use crate::model::tree::character::Character;
use crate::model::tree::{MAX_CONTACTS, MAX_ROWS};
use crate::model::Plant;
use crate::numeric::maxima::{max_nan, positive_part};
use nalgebra::DMatrix;

/// Rows per contact point.
pub const ROWS_PER_CONTACT: usize = 3;
/// Most stage rows of one step.
pub const MAX_STAGE_ROWS: usize = ROWS_PER_CONTACT * MAX_CONTACTS;

impl Ocp {
    /// Each step's ground force [f_x, f_y] on every contact point, zero
    /// where the point is not held, flat N · contacts · 2, along the states
    /// `xs` and controls `us`: the forces that the rigid contact dynamics of
    /// the step's phase eliminate (these rows' λ). Empty for an arm.
    pub fn ground_forces(&self, xs: &[f64], us: &[f64]) -> Vec<f64> {
        let Plant::Character(c) = &self.model else {
            return Vec::new();
        };
        let (nx, nu, width) = (self.nx(), self.nu(), 2 * c.tree.contacts.len());
        let mut out = vec![0.0; self.steps * width];
        let mut force = [0.0; MAX_ROWS];
        for (t, row) in out.chunks_exact_mut(width.max(1)).enumerate() {
            let (x, u) = (&xs[t * nx..(t + 1) * nx], &us[t * nu..(t + 1) * nu]);
            c.contact_forces(t, x, u, &mut force);
            for (a, &k) in c.schedule.active(t).iter().enumerate() {
                row[2 * k..2 * k + 2].copy_from_slice(&force[2 * a..2 * a + 2]);
            }
        }
        out
    }

    /// Stage rows per step: three per contact point of a character.
    pub fn stage_rows(&self) -> usize {
        match &self.model {
            Plant::Chain(_) => 0,
            Plant::Character(c) => ROWS_PER_CONTACT * c.tree.contacts.len(),
        }
    }

    /// h_t(x, u) into `out` (length [`stage_rows`](Self::stage_rows)).
    pub fn stage_eval(&self, t: usize, x: &[f64], u: &[f64], out: &mut [f64]) {
        if let Plant::Character(c) = &self.model {
            force_rows(c, self.friction, t, x, u, out);
        }
    }

    /// h_t(x, u) into `out` and ∂h_t/∂(x, u) into `jac`, row-major: row r
    /// is `jac[r·nz .. (r+1)·nz]`, nz = nx + nu.
    pub fn stage_jacobian(&self, t: usize, x: &[f64], u: &[f64], out: &mut [f64], jac: &mut [f64]) {
        let Plant::Character(c) = &self.model else {
            return;
        };
        let s = self.stage_rows();
        if !self.stage_live(t) {
            out[..s].fill(1.0);
            jac[..s * (self.nx() + self.nu())].fill(0.0);
            return;
        }
        let rows = ForceRows {
            character: c,
            mu: self.friction,
            t,
        };
        first_order(&rows, x, u, out, jac);
    }

    /// Σ_r w_r ∇²h_t,r(x, u), written into the top-left nz × nz of `h`,
    /// ordered (x, u).
    pub fn stage_weighted_hessian(
        &self,
        t: usize,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        h: &mut DMatrix<f64>,
    ) {
        let nz = self.nx() + self.nu();
        match &self.model {
            Plant::Character(c) if self.stage_live(t) => {
                let rows = ForceRows {
                    character: c,
                    mu: self.friction,
                    t,
                };
                second_order(&rows, x, u, w, h);
            }
            _ => {
                for a in 0..nz {
                    for b in 0..nz {
                        h[(a, b)] = 0.0;
                    }
                }
            }
        }
    }

    /// Whether step t holds any point (otherwise its stage rows are constant).
    pub fn stage_live(&self, t: usize) -> bool {
        match &self.model {
            Plant::Chain(_) => false,
            Plant::Character(c) => !c.schedule.active(t).is_empty(),
        }
    }

    /// max over t = 0 … N − 1 and every stage row of (−h)₊: how far the
    /// ground pulls or slips. NaN if any state or control is.
    pub fn stage_violation(&self, xs: &[f64], us: &[f64]) -> f64 {
        let (nx, nu, s) = (self.nx(), self.nu(), self.stage_rows());
        let mut worst: f64 = 0.0;
        if s == 0 {
            return worst;
        }
        let mut h = [0.0; MAX_STAGE_ROWS];
        for t in 0..self.steps {
            self.stage_eval(
                t,
                &xs[t * nx..(t + 1) * nx],
                &us[t * nu..(t + 1) * nu],
                &mut h,
            );
            for &v in &h[..s] {
                worst = max_nan(worst, positive_part(-v));
            }
        }
        worst
    }
}

/// Step t's rows of a character as a function of (x, u).
struct ForceRows<'a> {
    character: &'a Character,
    mu: f64,
    t: usize,
}

impl StageFunction for ForceRows<'_> {
    fn dims(&self) -> (usize, usize, usize) {
        let c = self.character;
        (c.nx(), c.nu(), ROWS_PER_CONTACT * c.tree.contacts.len())
    }
    fn eval<T: Real>(&self, x: &[T], u: &[T], out: &mut [T]) {
        force_rows(self.character, self.mu, self.t, x, u, out)
    }
}

/// A character's stage rows at step t (module doc).
fn force_rows<T: Real>(c: &Character, mu: f64, t: usize, x: &[T], u: &[T], out: &mut [T]) {
    let active = c.schedule.active(t);
    let mut force = [T::zero(); MAX_ROWS];
    if !active.is_empty() {
        c.contact_forces(t, x, u, &mut force);
    }
    for (k, rows) in out.chunks_exact_mut(ROWS_PER_CONTACT).enumerate() {
        match active.iter().position(|&a| a == k) {
            Some(a) => {
                let (fx, fy) = (force[2 * a], force[2 * a + 1]);
                rows[0] = fy;
                rows[1] = fy * mu - fx;
                rows[2] = fy * mu + fx;
            }
            None => rows.fill(T::cst(1.0)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// The hop's problem at a state near its crouch with random rates and
    /// torques.
    fn hop(rng: &mut StdRng) -> (Ocp, Vec<f64>, Vec<f64>) {
        let ocp = crate::presets::preset("luxo_hop")
            .unwrap()
            .discretise()
            .unwrap();
        let mut x = ocp.x0.clone();
        let nq = ocp.nq();
        for v in &mut x[nq..] {
            *v = rng.gen_range(-0.5..0.5);
        }
        let u = (0..ocp.nu()).map(|_| rng.gen_range(-2.0..2.0)).collect();
        (ocp, x, u)
    }

    /// The Jacobian and the weighted Hessian against central differences,
    /// at a stance step and at the landing's touchdown (through the impact);
    /// the rows of a flight step are constant.
    #[test]
    fn derivatives_match_central_differences() {
        let mut rng = StdRng::seed_from_u64(3);
        let (ocp, x, u) = hop(&mut rng);
        let (nx, nu, s) = (ocp.nx(), ocp.nu(), ocp.stage_rows());
        let nz = nx + nu;
        assert_eq!(s, 6);
        let w: Vec<f64> = (0..s).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let split = |z: &[f64]| (z[..nx].to_vec(), z[nx..].to_vec());
        let z0 = [x.clone(), u.clone()].concat();
        for t in [10, 80] {
            let (mut h, mut jac) = (vec![0.0; s], vec![0.0; s * nz]);
            ocp.stage_jacobian(t, &x, &u, &mut h, &mut jac);
            let mut hess = DMatrix::zeros(nz, nz);
            ocp.stage_weighted_hessian(t, &x, &u, &w, &mut hess);
            let (mut worst_j, mut worst_h, mut scale_j, mut scale_h) =
                (0.0f64, 0.0f64, 1.0f64, 1.0f64);
            let step = 1e-6;
            for k in 0..nz {
                let (mut zp, mut zm) = (z0.clone(), z0.clone());
                zp[k] += step;
                zm[k] -= step;
                let ((xp, up), (xm, um)) = (split(&zp), split(&zm));
                let (mut hp, mut hm) = (vec![0.0; s], vec![0.0; s]);
                let (mut jp, mut jm) = (vec![0.0; s * nz], vec![0.0; s * nz]);
                ocp.stage_jacobian(t, &xp, &up, &mut hp, &mut jp);
                ocp.stage_jacobian(t, &xm, &um, &mut hm, &mut jm);
                for r in 0..s {
                    let fd = (hp[r] - hm[r]) / (2.0 * step);
                    worst_j = worst_j.max((fd - jac[r * nz + k]).abs());
                    scale_j = scale_j.max(fd.abs());
                }
                for a in 0..nz {
                    let fd: f64 = (0..s)
                        .map(|r| w[r] * (jp[r * nz + a] - jm[r * nz + a]) / (2.0 * step))
                        .sum();
                    worst_h = worst_h.max((fd - hess[(a, k)]).abs());
                    scale_h = scale_h.max(fd.abs());
                }
            }
            assert!(
                worst_j <= 1e-6 * scale_j,
                "step {t}: Jacobian off by {worst_j:e} (scale {scale_j:e})"
            );
            assert!(
                worst_h <= 1e-5 * scale_h,
                "step {t}: Hessian off by {worst_h:e} (scale {scale_h:e})"
            );
        }
        // Flight: every row reads 1, with no derivative.
        let (mut h, mut jac) = (vec![0.0; s], vec![0.0; s * nz]);
        ocp.stage_jacobian(50, &x, &u, &mut h, &mut jac);
        assert!(h.iter().all(|&v| v == 1.0) && jac.iter().all(|&v| v == 0.0));
    }

    /// The rows are the forces: f_y and μf_y ∓ f_x of the held points; at
    /// rest the ground carries the weight, and a force that pulls is
    /// violation.
    #[test]
    fn rows_are_the_contact_forces() {
        let mut rng = StdRng::seed_from_u64(4);
        let (ocp, x, u) = hop(&mut rng);
        let Plant::Character(c) = &ocp.model else {
            unreachable!()
        };
        let mut force = [0.0; 4];
        c.contact_forces(5, &x, &u, &mut force);
        let mut h = vec![0.0; 6];
        ocp.stage_eval(5, &x, &u, &mut h);
        let mu = ocp.friction;
        for a in 0..2 {
            let (fx, fy) = (force[2 * a], force[2 * a + 1]);
            assert_eq!(h[3 * a..3 * a + 3], [fy, mu * fy - fx, mu * fy + fx]);
        }
        // Standing still under the torques that hold the crouch, the ground
        // carries the weight: Σ f_y = m g.
        let guess = crate::solver::pd::pd_guess(&ocp, ocp.pd);
        let rest = [ocp.x0[..ocp.nq()].to_vec(), vec![0.0; ocp.nq()]].concat();
        c.contact_forces(0, &rest, guess.u(0), &mut force);
        let weight: f64 = c.tree.bodies.iter().map(|b| b.mass).sum::<f64>() * c.tree.gravity;
        assert!(
            (force[1] + force[3] - weight).abs() <= 1e-9 * weight,
            "{force:?} against {weight}"
        );
        // Hinges driven hard enough lift the foot's heel or toe: one point's
        // ground pulls, and the violation is that force.
        let mut xs = vec![0.0; (ocp.steps + 1) * ocp.nx()];
        let mut us = vec![0.0; ocp.steps * ocp.nu()];
        for t in 0..ocp.steps {
            xs[t * ocp.nx()..(t + 1) * ocp.nx()].copy_from_slice(&rest);
            us[t * ocp.nu()] = 40.0;
        }
        c.contact_forces(0, &rest, &us[..ocp.nu()], &mut force);
        let pull = force[1].min(force[3]);
        assert!(pull < 0.0, "{force:?}");
        assert!(ocp.stage_violation(&xs, &us) >= -pull);
    }
}
