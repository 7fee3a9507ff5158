//! Multi-start: the problem has many local optima (on `seed`, J from about
//! 8.6e3 to above 1e5 depending on the start), so we solve from K perturbed
//! initial guesses and keep the best converged answer.
//!
//! Start 0 is the PD guess itself. Start k ≥ 1 adds to the PD torques a
//! smooth random perturbation Σ_{j=1..3} a_ij sin(jπ t/T + φ_ij) per joint,
//! with amplitudes up to `amplitude` times the PD guess's largest torque, and
//! re-simulates the states. The generator is a fixed SplitMix64 seeded by k,
//! so start k is the same natively (where starts run in parallel with rayon)
//! and in wasm (where they run one after another).

use super::pd::pd_guess;
use super::{solve, Settings, Silent, SolveResult, SolverKind, Status, Trajectory};
use crate::problem::Ocp;

/// Relative amplitude of the perturbation. Default 0.5.
pub const DEFAULT_AMPLITUDE: f64 = 0.5;

struct SplitMix64(u64);
impl SplitMix64 {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The k-th initial guess (k = 0: the PD guess).
pub fn start_guess(ocp: &Ocp, k: usize, amplitude: f64) -> Trajectory {
    let mut g = pd_guess(ocp, ocp.pd);
    if k == 0 {
        return g;
    }
    let mut rng = SplitMix64(k as u64);
    let scale = amplitude * g.max_torque().max(1.0);
    let nu = ocp.nu();
    let coef: Vec<(f64, f64)> = (0..nu * 3)
        .map(|_| {
            (
                scale * (2.0 * rng.next() - 1.0),
                2.0 * std::f64::consts::PI * rng.next(),
            )
        })
        .collect();
    let n_steps = ocp.steps as f64;
    for t in 0..ocp.steps {
        let s = (t as f64 + 0.5) / n_steps;
        for i in 0..nu {
            let mut p = 0.0;
            for j in 0..3 {
                let (a, ph) = coef[i * 3 + j];
                p += a * ((j + 1) as f64 * std::f64::consts::PI * s + ph).sin() / (j + 1) as f64;
            }
            g.us[t * nu + i] += p;
        }
    }
    ocp.project_controls(&mut g.us);
    g.rollout(ocp);
    g
}

/// Every start's result, and the index of the best converged one.
pub struct MultiStart {
    pub results: Vec<SolveResult>,
    pub best: Option<usize>,
}

/// Solves from starts 0..k and picks the lowest J among converged results.
pub fn multistart(ocp: &Ocp, kind: SolverKind, settings: &Settings, k: usize) -> MultiStart {
    let one = |i: usize| {
        let g = start_guess(ocp, i, DEFAULT_AMPLITUDE);
        solve(kind, ocp, &g, settings, &mut Silent)
    };
    #[cfg(not(target_arch = "wasm32"))]
    let results: Vec<SolveResult> = {
        use rayon::prelude::*;
        (0..k.max(1)).into_par_iter().map(one).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let results: Vec<SolveResult> = (0..k.max(1)).map(one).collect();
    let best = results
        .iter()
        .enumerate()
        .filter(|(_, r)| r.status == Status::Converged)
        .min_by(|a, b| a.1.cost.total_cmp(&b.1.cost))
        .map(|(i, _)| i);
    MultiStart { results, best }
}
