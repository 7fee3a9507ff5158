//! "Play in the engine": a finished plan's torques sent to the Rapier world,
//! open loop (u_t = ū_t) and with the planner's feedback gains
//! (u_t = ū_t + K_t (x_t − x̄_t)), each held for one step of the plan.
//!
//! The plan was optimised on our own discretisation (explicit Euler at
//! dt = T/N by default), the engine integrates differently (see
//! [`super::RapierChain`]), so the open-loop replay drifts; the gains, which
//! the DDP/iLQR backward pass gives for free, pull the engine's arm back onto
//! the plan. Torques are not clamped to the problem's limits: the point is
//! to show the plan's own policy, and the corrections are small where the
//! feedback works.

use super::rapier_chain::{play, WorldSettings};
use crate::error::ProblemError;
use crate::problem::{check_len, Ocp};

/// The engine's motion under a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    /// Engine states at the plan's steps, open loop, flat (N + 1)·nx.
    pub open_loop: Vec<f64>,
    /// The same with feedback, if gains were given.
    pub feedback: Option<Vec<f64>>,
    /// max-abs of x_N − x_g of each.
    pub open_loop_terminal_error: f64,
    pub feedback_terminal_error: Option<f64>,
}

/// The engine step: the plan's dt split into whole steps of at most 1 ms,
/// so that the held torques change exactly at the plan's instants whatever
/// T/N is.
pub fn engine_settings(control_dt: f64) -> WorldSettings {
    let default = WorldSettings::default();
    let k = (control_dt / default.dt).ceil().max(1.0);
    WorldSettings {
        dt: control_dt / k,
        ..default
    }
}

/// Plays the plan (`xs` flat (N + 1)·nx, `us` flat N·nu, optional `gains`
/// flat N·nu·nx row-major per step, as [`crate::solver::Method::feedback`]
/// gives them) of `ocp` in the engine from `ocp.x0`.
pub fn play_plan(
    ocp: &Ocp,
    xs: &[f64],
    us: &[f64],
    gains: Option<&[f64]>,
) -> Result<Playback, ProblemError> {
    let (nx, nu, steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    check_len("xs", xs, (steps + 1) * nx)?;
    check_len("us", us, steps * nu)?;
    if let Some(k) = gains {
        check_len("gains", k, steps * nu * nx)?;
    }
    let Some(d) = ocp.model.chain() else {
        return Err(ProblemError::Invalid {
            field: "tree".into(),
            value: ocp.nq() as f64,
            expected: "absent: the engine plays arms".into(),
        });
    };
    let chain = &d.chain;
    let settings = engine_settings(ocp.dt());
    let open_loop = play(chain, &ocp.x0, ocp.dt(), us, None, settings);
    let feedback = gains.map(|k| play(chain, &ocp.x0, ocp.dt(), us, Some((xs, k)), settings));
    Ok(Playback {
        open_loop_terminal_error: ocp.terminal_error(&open_loop),
        feedback_terminal_error: feedback.as_deref().map(|f| ocp.terminal_error(f)),
        open_loop,
        feedback,
    })
}
