//! "Play in the engine": a finished plan's torques sent to the Rapier world,
//! open loop (u_t = ū_t, held for step t of the plan) and with feedback
//! (u = ū_t + K_t (x − x̄), evaluated at every engine step: [`play`]).
//!
//! The plan was optimised on our own discretisation, the engine integrates
//! differently (an arm: [`super::RapierChain`]; a character, whose contacts
//! the engine also solves its own way: [`super::RapierTree`]), so the
//! open-loop replay drifts. The gains pull the engine back onto the plan:
//! DDP's and iLQR's own, which their backward pass gives for free, or for a
//! solver that keeps none a tracking LQR about the plan
//! ([`crate::solver::lqr`]). Torques are not clamped to the problem's
//! limits: the point is to show the plan's own policy, and the corrections
//! are small where the feedback works.

use super::rapier_chain::{RapierChain, WorldSettings};
use super::rapier_tree::RapierTree;
use super::Engine;
use crate::error::ProblemError;
use crate::model::Plant;
use crate::problem::{check_len, Ocp};
use crate::solver::lqr::{tracking_gains, LqrWeights};

/// Where the feedback gains of a playback come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gains {
    /// The planner's own (DDP, iLQR).
    Plan,
    /// The tracking LQR about the plan, with [`LqrWeights::default`].
    Lqr,
}

/// One engine motion under a plan, and how far it is from the plan's aims.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Engine states at the plan's steps, flat (N + 1)·nx.
    pub states: Vec<f64>,
    /// max-abs of x_N − x_g over the components the terminal condition fixes.
    pub terminal_error: f64,
    /// A character's root x at N less the plan's, m (negative: short of
    /// the mark); `None` for an arm.
    pub landing_error: Option<f64>,
    /// The least clearance of any body from any obstacle over the motion, m
    /// ([`Ocp::obstacle_clearance`]); `None` without obstacles.
    pub clearance: Option<f64>,
}

/// The engine's motion under a plan, open loop and with feedback.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    pub open_loop: Motion,
    pub feedback: Motion,
    pub gains: Gains,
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

/// Plays the plan (`xs` flat (N + 1)·nx, `us` flat N·nu) of `ocp` in the
/// engine from `ocp.x0`, open loop and with `gains` (flat N·nu·nx row-major
/// per step, as [`crate::solver::Method::feedback`] gives them) or, given
/// none, the tracking LQR's.
pub fn play_plan(
    ocp: &Ocp,
    xs: &[f64],
    us: &[f64],
    gains: Option<&[f64]>,
) -> Result<Playback, ProblemError> {
    let (nx, nu, steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    check_len("xs", xs, (steps + 1) * nx)?;
    check_len("us", us, steps * nu)?;
    let (k, source) = match gains {
        Some(k) => {
            check_len("gains", k, steps * nu * nx)?;
            (k.to_vec(), Gains::Plan)
        }
        None => (
            tracking_gains(ocp, xs, us, &LqrWeights::default())?,
            Gains::Lqr,
        ),
    };
    let settings = engine_settings(ocp.dt());
    let run = |feedback: Option<(&[f64], &[f64])>| {
        let (states, landing_error) = match &ocp.model {
            Plant::Chain(d) => {
                let mut world = RapierChain::new(&d.chain, &ocp.x0, settings);
                (play(&mut world, ocp, us, feedback), None)
            }
            Plant::Character(c) => {
                let mut world =
                    RapierTree::new(&c.tree, &c.ground, ocp.friction, &ocp.x0, settings);
                let states = play(&mut world, ocp, us, feedback);
                let landing = states[steps * nx] - xs[steps * nx];
                (states, Some(landing))
            }
        };
        Motion {
            terminal_error: ocp.terminal_error(&states),
            landing_error,
            clearance: ocp.obstacle_clearance(&states),
            states,
        }
    };
    Ok(Playback {
        open_loop: run(None),
        feedback: run(Some((xs, &k))),
        gains: source,
    })
}

/// Drives `world` by the plan's controls `us`: u = ū_t (open loop,
/// `feedback` `None`), held over step t of `ocp`, or (with the planned
/// states x̄ and gains K) u = ū_t + K_t (x − x̄(s)) at every engine step s
/// of it, with x̄ linear between x̄_t and x̄_{t+1}. The controller runs at
/// the engine's rate because a character's contacts in the engine are
/// soft: held over a 10 ms plan step, gains stiff enough to track the plan
/// made `biped_step`'s stance ring and fall, where at the engine's 1 ms
/// they hold it. Returns the engine's states at the plan's instants, flat
/// (N + 1)·nx.
pub fn play(
    world: &mut impl Engine,
    ocp: &Ocp,
    us: &[f64],
    feedback: Option<(&[f64], &[f64])>,
) -> Vec<f64> {
    let (nx, nu, steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let substeps = (ocp.dt() / world.dt()).round().max(1.0) as usize;
    let mut out = Vec::with_capacity((steps + 1) * nx);
    let (mut u, mut xbar) = (vec![0.0; nu], vec![0.0; nx]);
    for t in 0..steps {
        out.extend_from_slice(&world.state());
        let ubar = &us[t * nu..(t + 1) * nu];
        let Some((xs_plan, gains)) = feedback else {
            world.advance(ubar, ocp.dt());
            continue;
        };
        let k = &gains[t * nu * nx..(t + 1) * nu * nx];
        let (from, to) = (
            &xs_plan[t * nx..(t + 1) * nx],
            &xs_plan[(t + 1) * nx..(t + 2) * nx],
        );
        for s in 0..substeps {
            let a = s as f64 / substeps as f64;
            for j in 0..nx {
                xbar[j] = from[j] + a * (to[j] - from[j]);
            }
            let x = world.state();
            u.copy_from_slice(ubar);
            for i in 0..nu {
                for j in 0..nx {
                    u[i] += k[i * nx + j] * (x[j] - xbar[j]);
                }
            }
            world.advance(&u, world.dt());
        }
    }
    out.extend_from_slice(&world.state());
    out
}
