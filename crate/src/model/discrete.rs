//! The discrete-time model x_{t+1} = F(x_t, u_t): a chain, an integrator and
//! a time step.

use super::chain::{Chain, MAX_LINKS};
use super::integrator::Integrator;
use super::pair_terms::acceleration;
use crate::numeric::lanes::{Lane, Sink};
use crate::numeric::real::Real;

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
    /// x_{t+1} = F(x_t, u_t), the model's one production step: every
    /// solver, guess and replay steps with it. For the Euler schemes q̈
    /// comes from the chain's pair terms in absolute angles
    /// ([`super::pair_terms`]), whose derivatives `diff` takes in closed
    /// form, so the F a solver linearises is the F it steps; for RK4 from
    /// the recursive dynamics ([`Self::step_in`]). [`Self::step_in`] is the
    /// second formulation for the Euler schemes, equal to this one to
    /// rounding (tested). The Euler schemes at fixed sizes for every link
    /// count (`crate::links!`).
    #[inline]
    pub fn step(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        match self.integrator {
            // RK4 is rare in a solve: one instance of the largest capacity.
            Integrator::Rk4 => self.step_in::<f64, MAX_LINKS, { 2 * MAX_LINKS }>(x, u, out),
            _ => crate::links!(self.n(), |N, _NX, _K, _NX2| {
                self.advance(x, &acceleration::<N>(&self.chain, x, u), out)
            }),
        }
    }

    /// An Euler scheme's F from q̈: explicit x' = x + dt [q̇; q̈],
    /// semi-implicit v = q̇ + dt q̈, q' = q + dt v, for one stage (`S` =
    /// `f64`) or two (`numeric::lanes`), n = `N` links.
    #[inline(always)]
    pub fn advance<S: Lane, O: Sink<S> + ?Sized, const N: usize>(
        &self,
        x: &[S],
        qdd: &[S; N],
        next: &mut O,
    ) {
        let (n, dt) = (crate::numeric::trip::<N>(self.n()), S::splat(self.dt));
        match self.integrator {
            Integrator::SemiImplicit => {
                for i in 0..n {
                    let v = x[n + i] + qdd[i] * dt;
                    next.put(n + i, v);
                    next.put(i, x[i] + v * dt);
                }
            }
            _ => {
                for i in 0..n {
                    next.put(i, x[i] + x[n + i] * dt);
                    next.put(n + i, x[n + i] + qdd[i] * dt);
                }
            }
        }
    }
    /// x_{t+1} = F(x_t, u_t) by the recursive dynamics (composite inertia
    /// and Newton–Euler), generic over the scalar, with scratch arrays of
    /// `L` ≥ n links and `S` ≥ 2n states (see [`Integrator::step`]): the
    /// dual-number derivatives and RK4 run through it, and for the Euler
    /// schemes it is the second formulation of [`Self::step`].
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

#[cfg(test)]
impl Discrete {
    /// A chain of n links with random lengths, masses, centres of mass and
    /// inertias, dt = 0.01: the models the derivative tests draw.
    pub(crate) fn random(rng: &mut rand::rngs::StdRng, n: usize, integrator: Integrator) -> Self {
        use super::chain::Link;
        use rand::Rng;
        let links = (0..n)
            .map(|_| {
                let length = rng.gen_range(0.3..1.2);
                let mass = rng.gen_range(0.5..2.0);
                Link {
                    mass,
                    length,
                    com: rng.gen_range(0.2..0.8) * length,
                    inertia: rng.gen_range(0.5..1.5) * mass * length * length / 12.0,
                }
            })
            .collect();
        Discrete {
            chain: Chain {
                links,
                gravity: 9.81,
            },
            integrator,
            dt: 0.01,
        }
    }
}
