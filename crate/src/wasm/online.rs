//! Bindings of the online mode (`--features rapier`, built into the page's
//! second package, `web/pkg-live`, so that the main page's wasm stays
//! without the engine): the live session and "play in the engine".
//! Conversion only; the checks that turn bad input into typed errors live
//! in [`crate::online::OnlineSession`] and [`crate::world::play_plan`].

use super::{err, parse_problem, text};
use crate::error::{whole, FieldError};
use crate::model::{Chain, MAX_LINKS};
use crate::online::{OnlineSession, OnlineSettings};
use crate::world::{play_plan, Gains, Playback};
use wasm_bindgen::prelude::*;

/// A link index from JS; the session checks it against its chain.
fn link_index(link: f64) -> Result<usize, FieldError> {
    whole("link", link, 0, MAX_LINKS)
}

/// The arm in the engine under the receding-horizon controller.
#[wasm_bindgen]
pub struct LiveSession {
    inner: OnlineSession,
}

#[wasm_bindgen]
impl LiveSession {
    /// A session for the chain (its JSON), from `x0` steering to `goal`
    /// (both [q; q̇]); `settings_json` ({mpc, world, max_tick}) may be "".
    #[wasm_bindgen(constructor)]
    pub fn new(
        #[wasm_bindgen(unchecked_param_type = "string")] chain_json: JsValue,
        x0: &[f64],
        goal: &[f64],
        #[wasm_bindgen(unchecked_param_type = "string")] settings_json: JsValue,
    ) -> Result<LiveSession, FieldError> {
        let chain = Chain::from_json(&text("chain", &chain_json)?)?;
        let settings = OnlineSettings::from_json(&text("settings", &settings_json)?)?;
        let inner = OnlineSession::new(&chain, x0, goal, settings).map_err(err)?;
        Ok(LiveSession { inner })
    }

    /// The same for a problem's chain, start and goal (its horizon, steps
    /// and costs are the offline solve's, not the controller's).
    pub fn from_problem(
        #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
        #[wasm_bindgen(unchecked_param_type = "string")] settings_json: JsValue,
    ) -> Result<LiveSession, FieldError> {
        let (p, _) = parse_problem(&text("problem", &problem_json)?)?;
        let settings = OnlineSettings::from_json(&text("settings", &settings_json)?)?;
        let inner = OnlineSession::new(&p.chain, &p.start, &p.goal, settings).map_err(err)?;
        Ok(LiveSession { inner })
    }

    /// Simulates `dt_world` seconds (capped); returns the control ticks run.
    pub fn tick(&mut self, dt_world: f64) -> Result<usize, FieldError> {
        self.inner.try_tick(dt_world).map_err(err)
    }

    /// A force (fx, fy), N, at the centre of mass of `link` (0-based) during
    /// the next tick.
    pub fn push(&mut self, link: f64, fx: f64, fy: f64) -> Result<(), FieldError> {
        self.inner.push(link_index(link)?, fx, fy).map_err(err)
    }

    /// An impulse (px, py), N·s, at the centre of mass of `link`.
    pub fn impulse(&mut self, link: f64, px: f64, py: f64) -> Result<(), FieldError> {
        self.inner.impulse(link_index(link)?, px, py).map_err(err)
    }

    pub fn set_goal(&mut self, goal: &[f64]) -> Result<(), FieldError> {
        self.inner.set_goal(goal).map_err(err)
    }

    /// A link's mass in the world only (the controller keeps its model).
    pub fn set_world_mass(&mut self, link: f64, mass: f64) -> Result<(), FieldError> {
        self.inner
            .set_world_mass(link_index(link)?, mass)
            .map_err(err)
    }

    /// The world's link masses (after any `set_world_mass`).
    pub fn world_masses(&self) -> Vec<f64> {
        self.inner.world_masses()
    }

    pub fn links(&self) -> usize {
        self.inner.world().n()
    }
    /// World time, s.
    pub fn time(&self) -> f64 {
        self.inner.time()
    }
    /// Control ticks so far (a JS number: exact up to 2⁵³).
    pub fn ticks(&self) -> f64 {
        self.inner.ticks() as f64
    }
    pub fn state(&self) -> Vec<f64> {
        self.inner.state()
    }
    /// [x₀, y₀, …, x_n, y_n]: the joints and the end effector.
    pub fn joint_positions(&self) -> Vec<f64> {
        self.inner.joint_positions()
    }
    pub fn goal(&self) -> Vec<f64> {
        self.inner.goal()
    }
    /// The controller's plan x̄_0 … x̄_N, flat.
    pub fn plan_states(&self) -> Vec<f64> {
        self.inner.plan_states()
    }
    pub fn torque(&self) -> Vec<f64> {
        self.inner.torque()
    }
    pub fn disturbance(&self) -> Vec<f64> {
        self.inner.disturbance()
    }
    /// Wall-clock ms of the last control tick.
    pub fn last_tick_ms(&self) -> f64 {
        self.inner.last_tick_ms()
    }
    /// Solver iterations in the last control tick.
    pub fn last_tick_iterations(&self) -> usize {
        self.inner.last_tick().iterations
    }
    /// max-abs of x − x_g in the world.
    pub fn goal_error(&self) -> f64 {
        self.inner.goal_error()
    }
}

/// The engine's motion under a finished plan, open loop and with feedback.
#[wasm_bindgen]
pub struct EnginePlayback {
    inner: Playback,
}

/// NaN for an absent figure.
fn or_nan(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

#[wasm_bindgen]
impl EnginePlayback {
    /// Engine states open loop, flat (N + 1)·nx.
    pub fn open_loop(&self) -> Vec<f64> {
        self.inner.open_loop.states.clone()
    }
    /// Engine states with feedback, flat (N + 1)·nx.
    pub fn feedback(&self) -> Vec<f64> {
        self.inner.feedback.states.clone()
    }
    /// Whether the feedback gains were the plan's own (DDP, iLQR) rather
    /// than the tracking LQR's.
    pub fn plan_gains(&self) -> bool {
        self.inner.gains == Gains::Plan
    }
    pub fn open_loop_terminal_error(&self) -> f64 {
        self.inner.open_loop.terminal_error
    }
    pub fn feedback_terminal_error(&self) -> f64 {
        self.inner.feedback.terminal_error
    }
    /// A character's root x at N less the plan's, m; NaN for an arm.
    pub fn open_loop_landing_error(&self) -> f64 {
        or_nan(self.inner.open_loop.landing_error)
    }
    pub fn feedback_landing_error(&self) -> f64 {
        or_nan(self.inner.feedback.landing_error)
    }
    /// The least clearance from the obstacles, m; NaN without obstacles.
    pub fn open_loop_clearance(&self) -> f64 {
        or_nan(self.inner.open_loop.clearance)
    }
    pub fn feedback_clearance(&self) -> f64 {
        or_nan(self.inner.feedback.clearance)
    }
}

/// Plays a finished solve of `problem_json` (states `xs`, controls `us`, and
/// the DDP/iLQR gains from `Session.feedback_gains()`, or an empty array
/// for the tracking LQR's) in the engine.
#[wasm_bindgen]
pub fn play_in_engine(
    #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
    xs: &[f64],
    us: &[f64],
    gains: &[f64],
) -> Result<EnginePlayback, FieldError> {
    let (_, ocp) = parse_problem(&text("problem", &problem_json)?)?;
    let gains = (!gains.is_empty()).then_some(gains);
    let inner = play_plan(&ocp, xs, us, gains).map_err(err)?;
    Ok(EnginePlayback { inner })
}
