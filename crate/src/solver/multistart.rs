//! Multi-start: the problem has many local optima (on `seed`, J from about
//! 8.6e3 to above 1e5 depending on the start), so we solve from K perturbed
//! initial guesses and keep the best converged answer.
//!
//! Start 0 is the PD guess itself. Start k ≥ 1 runs the same PD law towards
//! a random intermediate pose for the first half of the horizon and then
//! towards the goal: q_mid = (q₀ + q_g)/2 + amplitude · π · r, with r
//! uniform in [−1, 1] per joint. Such starts swing the arm through different
//! homotopy classes (elbow up or down, round one side or the other), which is
//! what separates the local optima; adding noise to the torques instead
//! mostly produces starts far from any of them. The generator is a fixed
//! SplitMix64 seeded by k, so start k is the same natively (where starts run
//! in parallel with rayon) and in wasm (where they run one after another).

use super::method::{Silent, SolveResult, Summary, Trajectory};
use super::pd::{pd_guess, pd_tracking};
use super::registry::{solve, Settings, SolverKind};
use crate::error::ProblemError;
use crate::problem::Ocp;

/// Amplitude of the intermediate pose's offset, in units of π. Default 1.
pub const DEFAULT_AMPLITUDE: f64 = 1.0;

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
    if k == 0 {
        return pd_guess(ocp, ocp.pd);
    }
    let mut rng = SplitMix64(k as u64);
    let (n, nx) = (ocp.model.n(), ocp.nx());
    let mut mid = vec![0.0; nx];
    for i in 0..n {
        mid[i] = 0.5 * (ocp.x0[i] + ocp.goal[i])
            + amplitude * std::f64::consts::PI * (2.0 * rng.next() - 1.0);
    }
    let half = ocp.steps / 2;
    pd_tracking(ocp, ocp.pd, |t| if t < half { &mid } else { &ocp.goal })
}

/// Every start's result, and the index of the best converged one.
pub struct MultiStart {
    pub results: Vec<SolveResult>,
    pub best: Option<usize>,
}

/// One start's outcome as it crosses to JS: its summary, states and controls.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct StartOutcome {
    // An intersection rather than `extends` (see `Summary::status`).
    #[serde(flatten)]
    #[cfg_attr(target_arch = "wasm32", tsify(type = "Summary"))]
    pub summary: Summary,
    pub xs: Vec<f64>,
    pub us: Vec<f64>,
}

/// Every start's outcome and the index of the best converged one.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct MultiStartReport {
    pub best: Option<usize>,
    pub starts: Vec<StartOutcome>,
}

impl MultiStart {
    /// The outcomes without the iteration histories.
    pub fn report(&self) -> MultiStartReport {
        MultiStartReport {
            best: self.best,
            starts: self
                .results
                .iter()
                .map(|r| StartOutcome {
                    summary: r.summary.clone(),
                    xs: r.trajectory.xs.clone(),
                    us: r.trajectory.us.clone(),
                })
                .collect(),
        }
    }
}

/// Most starts one multi-start solve takes: each is a whole solve (chain5
/// SQP ~0.2 s), so 64 is already a minute on two cores; a count beyond it is
/// an input error rather than an hours-long run.
pub const MAX_STARTS: usize = 64;

/// Solves from starts 0..k and picks the lowest J among converged results;
/// k outside 1..=[`MAX_STARTS`] is an error.
pub fn multistart(
    ocp: &Ocp,
    kind: SolverKind,
    settings: &Settings,
    k: usize,
) -> Result<MultiStart, ProblemError> {
    if k == 0 || k > MAX_STARTS {
        return Err(ProblemError::Starts {
            got: k,
            max: MAX_STARTS,
        });
    }
    let one = |i: usize| {
        let g = start_guess(ocp, i, DEFAULT_AMPLITUDE);
        solve(kind, ocp, &g, settings, &mut Silent)
    };
    #[cfg(not(target_arch = "wasm32"))]
    let results: Vec<SolveResult> = {
        use rayon::prelude::*;
        (0..k).into_par_iter().map(one).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let results: Vec<SolveResult> = (0..k).map(one).collect();
    let best = results
        .iter()
        .enumerate()
        .filter(|(_, r)| r.status.is_converged())
        .min_by(|a, b| a.1.cost.total_cmp(&b.1.cost))
        .map(|(i, _)| i);
    Ok(MultiStart { results, best })
}
