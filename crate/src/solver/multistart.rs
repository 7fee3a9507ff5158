//! Multi-start: the problem has many local optima (on `seed`, J from about
//! 8.6e3 to above 1e5 depending on the start), so we solve from K initial
//! guesses and keep the best converged answer.
//!
//! Start 0 is the PD guess itself. Start k ≥ 1 belongs to family
//! (k − 1) mod 4, each a different kind of motion, since what separates the
//! local optima is the way the arm goes (elbow up or down, round one side or
//! the other):
//!
//! 0. **one intermediate pose**: the PD law tracks a random pose
//!    q_mid = (q₀ + q_g)/2 + A·π·r (r uniform in [−1, 1] per joint) until a
//!    random switch step in [N/4, 3N/4], then the goal;
//! 1. **two intermediate poses**, each drawn so, with two random switch steps;
//! 2. **the mirrored swing**: the pose of the family-0 start k − 2 reflected
//!    through (q₀ + q_g)/2 (offset −A·π·r), with its switch step, so that the
//!    arm passes the other side;
//! 3. **smooth torque perturbations** of the PD guess: the PD law's desired
//!    acceleration gains a·Σ_{j=1}^{3} c_ij sin(jπ(t + ½)/N), c uniform in
//!    [−1, 1], a = K_p·A·π/2 (a steady offset a would hold the joint A·π/2
//!    off its target), so that the torques change by M times that while the
//!    feedback keeps the chain from running away (open loop, chain5 would
//!    overflow).
//!
//! Each start draws from its own stream of one seeded ChaCha8 generator
//! (`rand_chacha`, stream k), so start k is the same whatever K is, and the
//! same bits natively (where starts run in parallel with rayon) and in wasm
//! (where they run one after another).

use super::method::{Silent, SolveResult, Summary, Trajectory};
use super::pd::{pd_guess, pd_perturbed, pd_tracking};
use super::registry::{solve, Settings, SolverKind};
use crate::error::ProblemError;
// The crate's sine, not the platform's: start k must be the same bits in
// wasm as natively (the page's search is checked against the CLI's).
use crate::numeric::trig::sin_cos;
use crate::problem::Ocp;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Amplitude A of the intermediate poses' offsets, in units of π. Default 1.
pub const DEFAULT_AMPLITUDE: f64 = 1.0;

/// The number of start families (see the module doc).
pub const FAMILIES: usize = 4;

/// The generator of start k: stream k of one fixed seed.
fn stream(k: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_5EED);
    rng.set_stream(k as u64);
    rng
}

/// A random intermediate pose (its offset from the midpoint, to be added
/// or, mirrored, subtracted) and a switch step in [N/4, 3N/4].
fn pose_offset(ocp: &Ocp, rng: &mut ChaCha8Rng, amplitude: f64) -> (Vec<f64>, usize) {
    let n = ocp.model.nq();
    let offset = (0..n)
        .map(|_| amplitude * std::f64::consts::PI * rng.gen_range(-1.0..=1.0))
        .collect();
    // Drawn as u64: a usize draw takes other bits of the stream where usize
    // is 32 bits (wasm32), and start k must be the same bits everywhere.
    let switch = rng.gen_range(ocp.steps as u64 / 4..=3 * ocp.steps as u64 / 4) as usize;
    (offset, switch)
}

/// The state at rest at the midpoint of start and goal plus `sign`·offset.
fn pose(ocp: &Ocp, offset: &[f64], sign: f64) -> Vec<f64> {
    let mut x = vec![0.0; ocp.nx()];
    for (i, o) in offset.iter().enumerate() {
        x[i] = 0.5 * (ocp.x0[i] + ocp.goal[i]) + sign * o;
    }
    x
}

/// The k-th initial guess (k = 0: the PD guess; see the module doc).
pub fn start_guess(ocp: &Ocp, k: usize, amplitude: f64) -> Trajectory {
    if k == 0 {
        return pd_guess(ocp, ocp.pd);
    }
    let mut rng = stream(k);
    match (k - 1) % FAMILIES {
        0 => {
            let (offset, switch) = pose_offset(ocp, &mut rng, amplitude);
            let mid = pose(ocp, &offset, 1.0);
            pd_tracking(ocp, ocp.pd, |t| if t < switch { &mid } else { &ocp.goal })
        }
        1 => {
            let (a, s1) = pose_offset(ocp, &mut rng, amplitude);
            let (b, s2) = pose_offset(ocp, &mut rng, amplitude);
            let (first, second) = (pose(ocp, &a, 1.0), pose(ocp, &b, 1.0));
            let (s1, s2) = (s1.min(s2), s1.max(s2));
            pd_tracking(ocp, ocp.pd, |t| {
                if t < s1 {
                    &first
                } else if t < s2 {
                    &second
                } else {
                    &ocp.goal
                }
            })
        }
        2 => {
            // k ≥ 3 here, and k − 2 is the family-0 start it mirrors.
            let (offset, switch) = pose_offset(ocp, &mut stream(k - 2), amplitude);
            let mid = pose(ocp, &offset, -1.0);
            pd_tracking(ocp, ocp.pd, |t| if t < switch { &mid } else { &ocp.goal })
        }
        _ => {
            let a = ocp.pd.kp * amplitude * std::f64::consts::FRAC_PI_2;
            let c: Vec<[f64; 3]> = (0..ocp.model.nq())
                .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..=1.0)))
                .collect();
            let n = ocp.steps as f64;
            pd_perturbed(
                ocp,
                ocp.pd,
                |_| &ocp.goal,
                |t, i| {
                    let phase = std::f64::consts::PI * (t as f64 + 0.5) / n;
                    a * (0..3)
                        .map(|j| c[i][j] * sin_cos((j + 1) as f64 * phase).0)
                        .sum::<f64>()
                },
            )
        }
    }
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
