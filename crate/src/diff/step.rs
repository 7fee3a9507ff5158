//! First and second derivatives of the discrete step F(x, u) by forward-mode
//! automatic differentiation through [`Discrete::step`].
//!
//! With z = (x, u) ∈ R^K, K = 3n:
//! * [`jacobian`] seeds all K directions at once in a `Dual<f64, K>` and reads
//!   F_x = ∂F/∂x (2n × 2n) and F_u = ∂F/∂u (2n × n) off one evaluation;
//! * [`weighted_hessian`] returns Σ_i w_i ∇²_zz F_i, the contraction of the
//!   second-derivative tensor with a weight vector (in DDP, w = V'_x), from K
//!   evaluations in `Dual<Dual<f64, 1>, K>`: pass j seeds z_j in the inner
//!   dual, so the outer-ε_k, inner-ε part of F_i is ∂²F_i/∂z_k∂z_j.
//!
//! K is a compile-time constant so the duals live on the stack; [`dispatch`]
//! picks it from the run-time link count.

use super::dual::Dual;
use crate::model::discrete::Discrete;
use crate::model::{MAX_LINKS, MAX_STATE};
use nalgebra::DMatrix;

macro_rules! dispatch {
    ($n:expr, $f:ident ( $($arg:expr),* )) => {
        match $n {
            1 => $f::<3>($($arg),*),
            2 => $f::<6>($($arg),*),
            3 => $f::<9>($($arg),*),
            4 => $f::<12>($($arg),*),
            5 => $f::<15>($($arg),*),
            6 => $f::<18>($($arg),*),
            7 => $f::<21>($($arg),*),
            8 => $f::<24>($($arg),*),
            n => unreachable!("link count {n} passed validation"),
        }
    };
}

/// F(x, u), F_x and F_u at (x, u). `fx` must be 2n × 2n and `fu` 2n × n.
pub fn jacobian(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    dispatch!(d.n(), jacobian_k(d, x, u, next, fx, fu))
}

fn jacobian_k<const K: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    let (nx, nu) = (d.nx(), d.nu());
    debug_assert_eq!(nx + nu, K);
    let mut zx = [Dual::<f64, K>::constant(0.0); MAX_STATE];
    let mut zu = [Dual::<f64, K>::constant(0.0); MAX_LINKS];
    for i in 0..nx {
        zx[i] = Dual::var(x[i], i);
    }
    for j in 0..nu {
        zu[j] = Dual::var(u[j], nx + j);
    }
    let mut out = [Dual::<f64, K>::constant(0.0); MAX_STATE];
    d.step(&zx[..nx], &zu[..nu], &mut out[..nx]);
    for i in 0..nx {
        next[i] = out[i].re;
        for k in 0..nx {
            fx[(i, k)] = out[i].eps[k];
        }
        for k in 0..nu {
            fu[(i, k)] = out[i].eps[nx + k];
        }
    }
}

/// H = Σ_i w_i ∇²F_i(x, u), a (3n × 3n) symmetric matrix ordered (x, u):
/// its blocks are F_xx·w, F_xu·w and F_uu·w.
pub fn weighted_hessian(d: &Discrete, x: &[f64], u: &[f64], w: &[f64], h: &mut DMatrix<f64>) {
    dispatch!(d.n(), weighted_hessian_k(d, x, u, w, h))
}

fn weighted_hessian_k<const K: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
) {
    type D1 = Dual<f64, 1>;
    let (nx, nu) = (d.nx(), d.nu());
    let z = |k: usize| if k < nx { x[k] } else { u[k - nx] };
    for j in 0..K {
        let seed = |k: usize| {
            if k == j {
                D1::var(z(k), 0)
            } else {
                D1::constant(z(k))
            }
        };
        let mut zx = [Dual::<D1, K>::constant(D1::constant(0.0)); MAX_STATE];
        let mut zu = [Dual::<D1, K>::constant(D1::constant(0.0)); MAX_LINKS];
        for i in 0..nx {
            zx[i] = Dual::var(seed(i), i);
        }
        for i in 0..nu {
            zu[i] = Dual::var(seed(nx + i), nx + i);
        }
        let mut out = [Dual::<D1, K>::constant(D1::constant(0.0)); MAX_STATE];
        d.step(&zx[..nx], &zu[..nu], &mut out[..nx]);
        for k in 0..K {
            let mut s = 0.0;
            for i in 0..nx {
                s += w[i] * out[i].eps[k].eps[0];
            }
            h[(k, j)] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Chain, Integrator, Link};
    use rand::{rngs::StdRng, Rng, SeedableRng};

    fn random_model(rng: &mut StdRng, n: usize, integrator: Integrator) -> Discrete {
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

    fn step_z(d: &Discrete, z: &[f64]) -> Vec<f64> {
        let nx = d.nx();
        let mut out = vec![0.0; nx];
        d.step(&z[..nx], &z[nx..], &mut out);
        out
    }

    /// Relative error with a floor, so entries that are exactly zero compare absolutely.
    fn rel(a: f64, b: f64, scale: f64) -> f64 {
        (a - b).abs() / (a.abs().max(b.abs()).max(scale))
    }

    /// Fourth-order central difference of a vector function along coordinate
    /// `c`: [−f(z+2h) + 8f(z+h) − 8f(z−h) + f(z−2h)] / 12h, with h = 1e−3
    /// (≈ ε^{1/5}, where truncation h⁴ and rounding ε/h balance).
    fn central(f: &dyn Fn(&[f64]) -> Vec<f64>, z: &[f64], c: usize) -> Vec<f64> {
        let h = 1e-3;
        let at = |s: f64| {
            let mut zz = z.to_vec();
            zz[c] += s * h;
            f(&zz)
        };
        let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
        (0..p1.len())
            .map(|i| (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h))
            .collect()
    }

    fn jacobian_z(d: &Discrete, z: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let (nx, nu) = (d.nx(), d.nu());
        let mut next = vec![0.0; nx];
        let mut fx = DMatrix::zeros(nx, nx);
        let mut fu = DMatrix::zeros(nx, nu);
        jacobian(d, &z[..nx], &z[nx..], &mut next, &mut fx, &mut fu);
        (fx, fu)
    }

    #[test]
    fn first_and_second_derivatives_match_central_differences() {
        let mut rng = StdRng::seed_from_u64(10);
        for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            for n in [1, 2, 3, 5, 8] {
                for _ in 0..5 {
                    let d = random_model(&mut rng, n, integrator);
                    let (nx, nu) = (d.nx(), d.nu());
                    let k = nx + nu;
                    let z: Vec<f64> = (0..k)
                        .map(|i| {
                            if i < n {
                                rng.gen_range(-3.0..3.0)
                            } else if i < nx {
                                rng.gen_range(-2.0..2.0)
                            } else {
                                rng.gen_range(-10.0..10.0)
                            }
                        })
                        .collect();
                    let mut next = vec![0.0; nx];
                    let mut fx = DMatrix::zeros(nx, nx);
                    let mut fu = DMatrix::zeros(nx, nu);
                    jacobian(&d, &z[..nx], &z[nx..], &mut next, &mut fx, &mut fu);
                    // Same arithmetic as plain evaluation, up to a few roundings.
                    for (a, b) in next.iter().zip(step_z(&d, &z)) {
                        assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()));
                    }
                    // Entry-wise relative error, with a floor of 1e-3 of the largest
                    // entry of the whole derivative object: entries that are exactly
                    // zero are then held to 1e-9 of that scale, which is above the
                    // differences' own rounding, ≈ cond(M)·ε·|J|/h.
                    let jscale = fx.amax().max(fu.amax());
                    for c in 0..k {
                        let fd = central(&|zz| step_z(&d, zz), &z, c);
                        for i in 0..nx {
                            let ad = if c < nx { fx[(i, c)] } else { fu[(i, c - nx)] };
                            let e = rel(ad, fd[i], 1e-3 * jscale);
                            assert!(
                                e <= 1e-6,
                                "{integrator:?} n={n} dF{i}/dz{c}: ad {ad} fd {}",
                                fd[i]
                            );
                        }
                    }
                    // Second derivatives: the Hessian of each output F_i against
                    // central differences of row i of the AD Jacobian.
                    let hs: Vec<DMatrix<f64>> = (0..nx)
                        .map(|i| {
                            let mut w = vec![0.0; nx];
                            w[i] = 1.0;
                            let mut hz = DMatrix::zeros(k, k);
                            weighted_hessian(&d, &z[..nx], &z[nx..], &w, &mut hz);
                            hz
                        })
                        .collect();
                    let tscale = hs.iter().map(|h| h.amax()).fold(0.0, f64::max);
                    for (i, hz) in hs.iter().enumerate() {
                        let row = |zz: &[f64]| {
                            let (a, b) = jacobian_z(&d, zz);
                            (0..k)
                                .map(|r| if r < nx { a[(i, r)] } else { b[(i, r - nx)] })
                                .collect::<Vec<_>>()
                        };
                        for c in 0..k {
                            let fd = central(&row, &z, c);
                            for r in 0..k {
                                let e = rel(hz[(r, c)], fd[r], 1e-3 * tscale);
                                assert!(
                                    e <= 1e-6,
                                    "{integrator:?} n={n} d2F{i}/dz{r}dz{c}: ad {} fd {}",
                                    hz[(r, c)],
                                    fd[r]
                                );
                                assert!((hz[(r, c)] - hz[(c, r)]).abs() <= 1e-12 * tscale);
                            }
                        }
                    }
                }
            }
        }
    }
}
