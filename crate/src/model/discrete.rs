//! The discrete-time model x_{t+1} = F(x_t, u_t): a chain, an integrator and
//! a time step.

use super::chain::{Chain, MAX_LINKS};
use super::integrator::Integrator;
use super::integrator::MAX_STATE;
use crate::diff::Real;

#[derive(Clone, Debug, PartialEq)]
pub struct Discrete {
    pub chain: Chain,
    pub integrator: Integrator,
    pub dt: f64,
}

impl Discrete {
    pub fn n(&self) -> usize {
        self.chain.n()
    }
    /// State dimension 2n: x = [q; q̇].
    pub fn nx(&self) -> usize {
        2 * self.chain.n()
    }
    /// Control dimension n: one torque per joint.
    pub fn nu(&self) -> usize {
        self.chain.n()
    }
    /// x_{t+1} = F(x_t, u_t).
    ///
    /// The scratch capacity is binned by n (2, 5, 8 links): with the
    /// `MAX_LINKS` capacity for every chain, zeroing the 8 × 8 mass matrix
    /// and the per-link arrays cost more than the 2-link dynamics itself
    /// (callgrind, DDP on seed). Three instances, not eight, to keep the
    /// page's wasm small.
    #[inline]
    pub fn step(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        match self.n() {
            0..=2 => self.step_in::<f64, 2, 4>(x, u, out),
            3..=5 => self.step_in::<f64, 5, 10>(x, u, out),
            _ => self.step_in::<f64, MAX_LINKS, MAX_STATE>(x, u, out),
        }
    }
    /// x_{t+1} = F(x_t, u_t), generic over the scalar, with scratch arrays
    /// of `L` ≥ n links and `S` ≥ 2n states (see [`Integrator::step`]).
    #[inline]
    pub fn step_in<T: Real, const L: usize, const S: usize>(
        &self,
        x: &[T],
        u: &[T],
        out: &mut [T],
    ) {
        self.integrator
            .step_in::<T, L, S>(&self.chain, self.dt, x, u, out)
    }
    /// x_0, x_1, …, x_N under controls u_0 … u_{N−1} (flat, row per step).
    pub fn rollout(&self, x0: &[f64], us: &[f64], xs: &mut [f64]) {
        let (nx, nu) = (self.nx(), self.nu());
        xs[..nx].copy_from_slice(x0);
        for (t, u) in us.chunks_exact(nu).enumerate() {
            let (done, rest) = xs.split_at_mut((t + 1) * nx);
            self.step(&done[t * nx..], u, &mut rest[..nx]);
        }
    }
}
