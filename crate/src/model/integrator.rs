//! Time discretisation x_{t+1} = F(x_t, u_t) of ẋ = f(x, u) = [q̇; q̈(q, q̇, u)],
//! with u held constant over the step.

use super::chain::{Chain, MAX_LINKS};
use super::dynamics::forward_dynamics;
use crate::error::ProblemError;
use crate::numeric::real::Real;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// Largest state dimension, 2 · [`MAX_LINKS`].
pub const MAX_STATE: usize = 2 * MAX_LINKS;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Explicit Euler, x' = x + dt f(x, u), exactly as the report's Appendix C.
    #[default]
    Euler,
    /// Semi-implicit (symplectic) Euler: q̇' = q̇ + dt q̈(q, q̇, u), q' = q + dt q̇'.
    SemiImplicit,
    /// Classical fourth-order Runge–Kutta.
    Rk4,
}

impl Integrator {
    pub const NAMES: &'static str = "euler, semi-implicit, rk4";

    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::SemiImplicit => "semi-implicit",
            Integrator::Rk4 => "rk4",
        }
    }

    /// One step of length `dt` from `x` (length 2n) under torque `u` (length n).
    pub fn step(self, chain: &Chain, dt: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        self.step_in::<f64, MAX_LINKS, MAX_STATE>(chain, dt, x, u, out)
    }

    /// [`step`](Self::step), generic over the scalar. `L` ≥ n and `S` ≥ 2n
    /// size the scratch arrays: callers with dual numbers pass n and 2n
    /// exactly, since zeroing `MAX_LINKS`-sized arrays of wide duals was a
    /// sixth of a DDP solve on seed (callgrind).
    pub fn step_in<T: Real, const L: usize, const S: usize>(
        self,
        chain: &Chain,
        dt: f64,
        x: &[T],
        u: &[T],
        out: &mut [T],
    ) {
        self.advance::<T, S>(dt, x, out, |x, k| derivative::<T, L>(chain, x, u, k));
    }

    /// One step of length `dt` of ẋ = f(x) = [q̇; q̈] from `x` (2n entries)
    /// into `out`: the scheme alone, for any model's `f` (the chain's, a
    /// tree's contact dynamics). The semi-implicit scheme uses the q̈ half
    /// of f. `S` ≥ 2n sizes the scratch.
    pub fn advance<T: Real, const S: usize>(
        self,
        dt: f64,
        x: &[T],
        out: &mut [T],
        f: impl Fn(&[T], &mut [T]),
    ) {
        let nx = x.len();
        let n = nx / 2;
        match self {
            Integrator::Euler => {
                let mut k = [T::zero(); S];
                f(x, &mut k[..nx]);
                for i in 0..nx {
                    out[i] = x[i] + k[i] * dt;
                }
            }
            Integrator::SemiImplicit => {
                let mut k = [T::zero(); S];
                f(x, &mut k[..nx]);
                for i in 0..n {
                    let v = x[n + i] + k[n + i] * dt;
                    out[n + i] = v;
                    out[i] = x[i] + v * dt;
                }
            }
            Integrator::Rk4 => {
                let mut k1 = [T::zero(); S];
                let mut k2 = [T::zero(); S];
                let mut k3 = [T::zero(); S];
                let mut k4 = [T::zero(); S];
                let mut tmp = [T::zero(); S];
                f(x, &mut k1[..nx]);
                for i in 0..nx {
                    tmp[i] = x[i] + k1[i] * (0.5 * dt);
                }
                f(&tmp[..nx], &mut k2[..nx]);
                for i in 0..nx {
                    tmp[i] = x[i] + k2[i] * (0.5 * dt);
                }
                f(&tmp[..nx], &mut k3[..nx]);
                for i in 0..nx {
                    tmp[i] = x[i] + k3[i] * dt;
                }
                f(&tmp[..nx], &mut k4[..nx]);
                for i in 0..nx {
                    out[i] = x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (dt / 6.0);
                }
            }
        }
    }
}

/// ẋ = f(x, u) = [q̇; M⁻¹ (u − C − G)].
pub fn derivative<T: Real, const L: usize>(chain: &Chain, x: &[T], u: &[T], out: &mut [T]) {
    let n = chain.n();
    out[..n].copy_from_slice(&x[n..2 * n]);
    forward_dynamics::<T, L>(chain, &x[..n], &x[n..2 * n], u, &mut out[n..2 * n]);
}

impl FromStr for Integrator {
    type Err = ProblemError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "euler" => Ok(Integrator::Euler),
            "semi-implicit" => Ok(Integrator::SemiImplicit),
            "rk4" => Ok(Integrator::Rk4),
            _ => Err(ProblemError::UnknownName {
                kind: "integrator",
                name: s.to_string(),
                expected: Self::NAMES.to_string(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::energy;

    fn energy_drift(integrator: Integrator, chain: &Chain, x0: &[f64], dt: f64, t: f64) -> f64 {
        let n = chain.n();
        let mut x = x0.to_vec();
        let mut next = x.clone();
        let u = vec![0.0; n];
        let e0 = energy(chain, &x[..n], &x[n..]);
        let steps = (t / dt).round() as usize;
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            integrator.step(chain, dt, &x, &u, &mut next);
            std::mem::swap(&mut x, &mut next);
            let e = energy(chain, &x[..n], &x[n..]);
            worst = worst.max((e - e0).abs());
        }
        // Relative to the energy scale of the motion: potential range plus initial kinetic.
        let scale = chain
            .links
            .iter()
            .map(|l| l.mass * chain.gravity * chain.reach())
            .sum::<f64>();
        worst / scale
    }

    #[test]
    fn rk4_conserves_energy_euler_does_not() {
        for n in [1, 2, 3, 5] {
            let chain = Chain::uniform(n, 1.0, 0.6);
            let mut x0 = vec![0.0; 2 * n];
            for i in 0..n {
                x0[i] = 0.4 + 0.3 * i as f64;
                x0[n + i] = 0.5 - 0.2 * i as f64;
            }
            let rk4 = energy_drift(Integrator::Rk4, &chain, &x0, 1e-3, 2.0);
            let euler = energy_drift(Integrator::Euler, &chain, &x0, 1e-3, 2.0);
            assert!(rk4 < 1e-6, "n = {n}: RK4 relative drift {rk4:e}");
            // Explicit Euler gains energy at O(dt) per unit time.
            assert!(
                euler > 1e-4,
                "n = {n}: Euler drift {euler:e} unexpectedly small"
            );
            assert!(euler > 100.0 * rk4);
        }
    }

    #[test]
    fn names_round_trip_and_unknown_is_typed_error() {
        for i in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            assert_eq!(i.name().parse::<Integrator>().unwrap(), i);
        }
        let e = "leapfrog".parse::<Integrator>().unwrap_err();
        assert!(e.to_string().contains("leapfrog"));
    }
}
