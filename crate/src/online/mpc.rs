//! Receding-horizon control on top of the trajectory optimiser (Tassa, Erez &
//! Todorov 2012, "Synthesis and Stabilization of Complex Behaviors through
//! Online Trajectory Optimization", IROS, §III–IV).
//!
//! Each tick k, at the measured state x(t_k):
//!
//! 1. **Shift and warm-start.** The previous plan (ū, x̄, K) over steps
//!    1 … N is shifted by one step, its last control repeated, and rolled
//!    out from the measured state with the previous feedback policy,
//!
//!    ```text
//!        u_t = ū_{t+1} + K_{t+1} (x_t − x̄_{t+1}),   x_{t+1} = F(x_t, u_t),   x_0 = x(t_k),
//!    ```
//!
//!    so that a disturbance does not make the open-loop guess diverge on an
//!    unstable chain (open loop if no gains are available).
//! 2. **Bounded optimisation.** `start(ocp, guess)`, then at most
//!    `iterations_per_tick` iterations of compute_direction + try_step, and
//!    none started after `budget_ms` of wall clock.
//! 3. **Apply the first torque plus feedback.** The plan's x̄_0 is the
//!    measured state, so u = ū_0 + K_0 (x − x̄_0) = ū_0 when the solver moved;
//!    when it could not (stalled, or diverged), the warm start's first
//!    control, ū_1 + K_1 (x − x̄_1) of the old plan, is applied instead.
//!
//! Two integral actions make the loop offset-free (both on by default, both
//! documented in [`MpcSettings`]): a *goal integral* that shifts the
//! planner's goal until the world settles on the true one (the effort cost
//! otherwise trades goal error for holding torque), and a torque-disturbance
//! observer against model error.
//!
//! The torque-disturbance observer makes the
//! controller offset-free under model error: with ẍ_model(q, q̇, v) the
//! model's acceleration under torque v, the world is modelled as the model
//! under v = u + d, and d is estimated from the velocity prediction error,
//!
//! ```text
//!     d̂ ← d̂ + β M(q_k) (q̇_{k+1} − q̂̇_{k+1}) / dt,   q̂̇_{k+1} from F(x_k, u_k + d̂),
//! ```
//!
//! the classic disturbance-model approach of offset-free MPC (Pannocchia &
//! Rawlings 2003). The plan is made for the model torque v; the world gets
//! u = v − d̂, clamped to the torque limits.

use super::settings::MpcSettings;
use crate::clock::now_ms;
use crate::error::ProblemError;
use crate::model::dynamics::mass_matrix;
use crate::model::{Chain, MAX_LINKS};
use crate::problem::{ConstraintKind, Ocp, PdGains, Problem};
use crate::solver::pd::pd_guess;
use crate::solver::{method, Method, Trajectory};
use serde::{Deserialize, Serialize};

/// What one tick did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TickStats {
    /// Solver iterations run this tick.
    pub iterations: usize,
    /// Wall-clock time of the tick (warm start, iterations, bookkeeping), ms.
    pub elapsed_ms: f64,
    /// J of the plan.
    pub cost: f64,
    /// Whether the solver's stopping criterion held at the end of the tick.
    pub converged: bool,
    /// The solver's failure this tick, if any (the warm start was then used).
    pub failure: Option<String>,
}

/// The feedback gains K_t of the solver's current plan, flat N·nu·nx
/// (row-major nu × nx per step), or `None` if the solver does not expose
/// them.
///
/// Without them (a solver that keeps none) the warm start is the
/// open-loop shifted plan (u_t = ū_{t+1}). That is enough for the 2-link
/// presets, but not for `chain5`: there the open-loop shifted plan, rolled
/// out from a slightly different measured state over 100 steps of an
/// unstable chain, diverges within a second (measured; with DDP's gains the
/// same loop swings up and holds).
fn feedback_of(method: &dyn Method) -> Option<Vec<f64>> {
    method.feedback().map(<[f64]>::to_vec)
}

/// The receding-horizon controller.
pub struct Mpc {
    settings: MpcSettings,
    problem: Problem,
    ocp: Ocp,
    method: Box<dyn Method>,
    /// The current plan x̄, ū over the horizon.
    plan: Trajectory,
    /// K_t of the current plan (flat N·nu·nx), if the solver gives them.
    gains: Option<Vec<f64>>,
    /// Whether the next tick has no warm start worth shifting.
    cold: bool,
    /// Whether the goal moved since the last tick (more iterations allowed).
    retarget: bool,
    /// Torque-disturbance estimate d̂.
    disturbance: Vec<f64>,
    /// Last measured state and model torque, for the observer.
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Torque sent to the world by the last tick.
    u: Vec<f64>,
    /// Goal shift o of the goal integral (positions only).
    goal_offset: Vec<f64>,
    stats: TickStats,
}

impl Mpc {
    /// A controller of `chain` (its model of the world) at state `x0`,
    /// steering to `goal` = [q; q̇].
    pub fn new(
        chain: &Chain,
        x0: &[f64],
        goal: &[f64],
        settings: MpcSettings,
    ) -> Result<Self, ProblemError> {
        let problem = Problem {
            chain: chain.clone(),
            tree: None,
            phases: Vec::new(),
            friction: 1.0,
            ground: Vec::new(),
            start: x0.to_vec(),
            goal: goal.to_vec(),
            horizon: settings.horizon_steps as f64 * settings.control_dt,
            steps: settings.horizon_steps,
            integrator: settings.integrator,
            control_weight: settings.control_weight.clone(),
            state_weight: if settings.state_weight.is_empty() {
                (0..2 * chain.n())
                    .map(|i| {
                        if i < chain.n() {
                            settings.position_weight
                        } else {
                            settings.velocity_weight
                        }
                    })
                    .collect()
            } else {
                settings.state_weight.clone()
            },
            terminal: settings.terminal,
            free_terminal: vec![],
            torque_limit: settings.torque_limit.clone(),
            via_points: vec![],
            obstacles: vec![],
            obstacle_margin: 0.0,
            pd: PdGains::default(),
        };
        settings.validate("")?;
        let ocp = problem.discretise()?;
        let method = method(settings.solver, &ocp, &settings.solver_settings);
        let n = chain.n();
        let plan = Trajectory::zeros(ocp.nx(), ocp.nu(), ocp.steps);
        Ok(Mpc {
            settings,
            problem,
            ocp,
            method,
            plan,
            gains: None,
            cold: true,
            retarget: false,
            disturbance: vec![0.0; n],
            last: None,
            u: vec![0.0; n],
            goal_offset: vec![0.0; n],
            stats: TickStats::default(),
        })
    }

    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The goal x_g = [q; q̇].
    pub fn goal(&self) -> &[f64] {
        &self.problem.goal
    }

    /// Moves the goal. The next tick still warm-starts from the shifted plan
    /// (so dragging the goal every frame stays cheap) but may run up to
    /// `warmup_iterations`, within the time budget.
    pub fn set_goal(&mut self, goal: &[f64]) -> Result<(), ProblemError> {
        let moved = goal
            .iter()
            .zip(&self.problem.goal)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let mut p = self.problem.clone();
        p.goal = goal.to_vec();
        p.start = self.ocp.x0.clone();
        self.ocp = p.discretise()?;
        self.problem = p;
        self.retarget = true;
        // The goal integral's shift belongs to a pose: keep it for small
        // moves (a drag), drop it for a new target.
        if moved > self.settings.goal_integral_radius {
            self.goal_offset.iter_mut().for_each(|o| *o = 0.0);
        }
        Ok(())
    }

    /// The current plan (x̄_0 is the state measured at the last tick).
    pub fn plan(&self) -> &Trajectory {
        &self.plan
    }

    /// K_t of the current plan, flat N·nu·nx, if the solver exposes them.
    pub fn gains(&self) -> Option<&[f64]> {
        self.gains.as_deref()
    }

    /// The torque-disturbance estimate d̂ (zero with the observer off).
    pub fn disturbance(&self) -> &[f64] {
        &self.disturbance
    }

    /// The torque the last tick sent to the world.
    pub fn torque(&self) -> &[f64] {
        &self.u
    }

    /// The next tick does not feed the torque-disturbance observer: a known
    /// external force acted since the last tick (a push from the page), and
    /// the observer would otherwise learn it as model error and, once the
    /// push ends, fling the arm with the compensation it had built up
    /// (measured: d̂ ≈ −75 N·m after 0.8 s of a 75 N push on `seed`).
    pub fn skip_observation(&mut self) {
        self.last = None;
    }

    pub fn stats(&self) -> &TickStats {
        &self.stats
    }

    /// The problem each plan solves (its x₀ is the last measured state).
    pub fn ocp(&self) -> &Ocp {
        &self.ocp
    }

    /// d̂ ← d̂ + β M(q) (q̇ − q̂̇)/dt from the last tick's prediction.
    fn observe(&mut self, x: &[f64]) {
        let beta = self.settings.disturbance_gain;
        let Some((x_prev, v_prev)) = self.last.take() else {
            return;
        };
        if beta == 0.0 {
            return;
        }
        // An arm's step is the same at every t.
        let chain = &self.problem.chain;
        let n = chain.n();
        let mut pred = vec![0.0; 2 * n];
        self.ocp.model.step(0, &x_prev, &v_prev, &mut pred);
        let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
        mass_matrix(chain, &x_prev[..n], &mut m);
        let dt = self.ocp.dt();
        let worst = (0..n)
            .map(|i| (x[n + i] - pred[n + i]).abs())
            .fold(0.0, f64::max);
        if worst.is_nan() || worst > self.settings.disturbance_outlier {
            return;
        }
        for i in 0..n {
            let mut dd = 0.0;
            for j in 0..n {
                dd += m[i][j] * (x[n + j] - pred[n + j]) / dt;
            }
            self.disturbance[i] += beta * dd;
        }
    }

    /// The goal integral o ← o + γ (q_g − q) near the goal, and the
    /// planner's goal q_g + o written into the problem (running cost,
    /// soft terminal, or the hard terminal constraint).
    fn shift_goal(&mut self, x: &[f64]) {
        let s = &self.settings;
        let n = self.goal_offset.len();
        let g = &self.problem.goal;
        let err = (0..n).map(|i| (g[i] - x[i]).abs()).fold(0.0, f64::max);
        if s.goal_integral_gain > 0.0 && err < s.goal_integral_radius {
            for i in 0..n {
                let o = self.goal_offset[i] + s.goal_integral_gain * (g[i] - x[i]);
                self.goal_offset[i] = o.clamp(-s.goal_offset_max, s.goal_offset_max);
            }
        }
        for i in 0..n {
            self.ocp.goal[i] = g[i] + self.goal_offset[i];
        }
        let shifted = self.ocp.goal.clone();
        let steps = self.ocp.steps;
        for c in self.ocp.constraints.iter_mut().filter(|c| c.step == steps) {
            if let ConstraintKind::State { index, target } = &mut c.kind {
                for (g, &i) in target.iter_mut().zip(index.iter()) {
                    *g = shifted[i];
                }
            }
        }
    }

    /// The goal shift o of the goal integral (positions, length n).
    pub fn goal_offset(&self) -> &[f64] {
        &self.goal_offset
    }

    /// The warm start: the shifted plan rolled out from `x` under the
    /// shifted feedback policy (or the PD guess when cold).
    fn warm_start(&self, x: &[f64]) -> Trajectory {
        if self.cold {
            let mut o = self.ocp.clone();
            o.x0 = x.to_vec();
            return pd_guess(&o, o.pd);
        }
        let (nx, nu, steps) = (self.ocp.nx(), self.ocp.nu(), self.ocp.steps);
        let mut g = Trajectory::zeros(nx, nu, steps);
        g.xs[..nx].copy_from_slice(x);
        for t in 0..steps {
            let s = (t + 1).min(steps - 1);
            let mut u = self.plan.u(s).to_vec();
            if let Some(k) = &self.gains {
                let k = &k[s * nu * nx..(s + 1) * nu * nx];
                let xbar = self.plan.x(s);
                let xt = &g.xs[t * nx..(t + 1) * nx];
                for i in 0..nu {
                    for j in 0..nx {
                        u[i] += k[i * nx + j] * (xt[j] - xbar[j]);
                    }
                }
            }
            self.ocp.project_controls(&mut u);
            g.us[t * nu..(t + 1) * nu].copy_from_slice(&u);
            let (done, rest) = g.xs.split_at_mut((t + 1) * nx);
            self.ocp.model.step(
                t,
                &done[t * nx..],
                &g.us[t * nu..(t + 1) * nu],
                &mut rest[..nx],
            );
        }
        g
    }

    /// One control tick at the measured state `x`: replans and returns the
    /// torque to hold until the next tick.
    pub fn update(&mut self, x: &[f64]) -> &[f64] {
        let t0 = now_ms();
        self.observe(x);
        self.ocp.x0.copy_from_slice(x);
        self.shift_goal(x);
        let mut guess = self.warm_start(x);
        if !guess.is_finite() {
            // The shifted plan blew up from this state: start afresh.
            self.cold = true;
            guess = self.warm_start(x);
        }
        let max_it = if self.cold || self.retarget {
            self.settings.warmup_iterations.max(1)
        } else {
            self.settings.iterations_per_tick.max(1)
        };
        let mut stats = TickStats::default();
        let mut ok = self.method.start(&self.ocp, &guess, None).is_ok();
        let mut moved = false;
        while ok && stats.iterations < max_it {
            if stats.iterations > 0 && now_ms() - t0 > self.settings.budget_ms && !self.cold {
                break;
            }
            stats.iterations += 1;
            match self
                .method
                .compute_direction(&self.ocp)
                .and_then(|_| self.method.try_step(&self.ocp))
            {
                Ok(alpha) => moved |= alpha > 0.0,
                Err(f) => {
                    stats.failure = Some(format!("{f:?}"));
                    ok = false;
                }
            }
            if ok && self.method.converged(&self.ocp) {
                break;
            }
        }
        let traj = self.method.trajectory();
        let usable = traj.is_finite() && traj.steps() == self.ocp.steps && (moved || ok);
        if usable {
            self.plan = traj.clone();
            self.gains = feedback_of(self.method.as_ref());
            stats.converged = self.method.converged(&self.ocp);
        } else {
            self.plan = guess;
            // the shifted gains still belong to the shifted plan
            if let Some(k) = &mut self.gains {
                let block = self.ocp.nu() * self.ocp.nx();
                k.rotate_left(block);
            }
        }
        // The plan's x̄_0 is x, so the first torque plus feedback is ū_0.
        let v = self.plan.u(0).to_vec();
        stats.cost = self.ocp.cost(&self.plan.xs, &self.plan.us);
        for i in 0..v.len() {
            self.u[i] = v[i] - self.disturbance[i];
        }
        self.ocp.project_controls(&mut self.u);
        // the model torque actually realised, for the observer's prediction
        let realised: Vec<f64> = self
            .u
            .iter()
            .zip(&self.disturbance)
            .map(|(u, d)| u + d)
            .collect();
        self.last = Some((x.to_vec(), realised));
        self.cold = false;
        self.retarget = false;
        stats.elapsed_ms = now_ms() - t0;
        self.stats = stats;
        &self.u
    }
}
