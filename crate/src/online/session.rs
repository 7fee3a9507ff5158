//! The controller and the engine world, ticked together in world time.

use super::mpc::{Mpc, TickStats};
use super::settings::MpcSettings;
use crate::error::{FieldError, ModelError, ProblemError, Short};
use crate::json::overlay_defaults;
use crate::model::Chain;
use crate::problem::{check_finite, check_finite_value};
use crate::solver::settings_check::Check;
use crate::world::{RapierChain, WorldSettings};
use serde::{Deserialize, Serialize};

/// Most Rapier solver iterations (substeps) per engine step: its default is
/// 4, and each costs a whole constraint solve.
pub const MAX_WORLD_SOLVER_ITERATIONS: usize = 100;

/// Settings of an [`OnlineSession`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct OnlineSettings {
    pub mpc: MpcSettings,
    pub world: WorldSettings,
    /// Most world time one [`OnlineSession::tick`] simulates, s; the rest of
    /// a long frame is dropped (the world slows down rather than the page
    /// freezing to catch up). Default 0.1 s.
    pub max_tick: f64,
}

/// A live session: the world (Rapier) and the controller (MPC).
///
/// The world advances in steps of its own dt; every `control_dt / dt` of
/// them the controller reads x from the world and sets the torque held over
/// the next control step. Time is world time only: however long a frame
/// took on the wall clock, `tick(dt_world)` simulates `dt_world` seconds.
///
/// Every getter returns a flat `Vec<f64>`, so the wasm bindings can pass
/// them to JavaScript as `Float64Array`s unchanged.
pub struct OnlineSession {
    world: RapierChain,
    mpc: Mpc,
    /// Engine steps per control tick.
    steps_per_tick: usize,
    /// Engine steps taken.
    steps: u64,
    /// World time owed by `tick` calls but not yet simulated, s.
    owed: f64,
    max_tick: f64,
    ticks: u64,
    /// A push or an impulse acted since the last control tick.
    disturbed: bool,
    /// A push is set for the current `tick` call.
    pushing: bool,
}

impl OnlineSettings {
    /// Settings from their JSON form: any subset of the fields at any
    /// depth, the rest at their defaults; "" (or blanks) gives the defaults.
    pub fn from_json(text: &str) -> Result<OnlineSettings, FieldError> {
        overlay_defaults(text, "settings")
    }
}

impl OnlineSession {
    /// A session for `chain` (the controller's model; the world starts as an
    /// identical copy) starting at `x0` and steering to `goal`.
    pub fn new(
        chain: &Chain,
        x0: &[f64],
        goal: &[f64],
        settings: OnlineSettings,
    ) -> Result<Self, ProblemError> {
        let mut settings = settings;
        if settings.max_tick == 0.0 {
            settings.max_tick = 0.1;
        }
        settings.mpc.validate("mpc")?;
        Check { prefix: "world" }.count_in(
            "solver_iterations",
            settings.world.solver_iterations,
            1,
            MAX_WORLD_SOLVER_ITERATIONS,
        )?;
        // Checked here because nothing downstream would report them: a zero
        // or NaN engine step makes `tick` loop forever, and a NaN cap makes
        // its clamp panic.
        if !(settings.max_tick.is_finite() && settings.max_tick > 0.0) {
            return Err(ProblemError::NonPositive {
                field: "max_tick".into(),
                value: settings.max_tick,
            });
        }
        let w = settings.world.dt;
        if !(w.is_finite() && w > 0.0 && w <= settings.mpc.control_dt) {
            return Err(ProblemError::Invalid {
                field: "world.dt".into(),
                value: w,
                expected: format!(
                    "finite, positive and at most mpc.control_dt = {}",
                    Short(settings.mpc.control_dt)
                ),
            });
        }
        let mpc = Mpc::new(chain, x0, goal, settings.mpc.clone())?;
        let world = RapierChain::new(chain, x0, settings.world);
        let steps_per_tick = (settings.mpc.control_dt / settings.world.dt)
            .round()
            .max(1.0) as usize;
        Ok(OnlineSession {
            world,
            mpc,
            steps_per_tick,
            steps: 0,
            owed: 0.0,
            max_tick: settings.max_tick,
            ticks: 0,
            disturbed: false,
            pushing: false,
        })
    }

    /// Simulates `dt_world` seconds of world time (capped at `max_tick`),
    /// running the controller at every control instant passed. Forces set by
    /// [`push`](Self::push) act during this call and are then cleared.
    /// Returns the number of control ticks run.
    /// [`tick`](Self::tick) that refuses a non-finite `dt_world` instead of
    /// reading it as 0, for callers that must hear of it (the JS binding).
    pub fn try_tick(&mut self, dt_world: f64) -> Result<usize, ProblemError> {
        check_finite_value("dt_world", dt_world)?;
        Ok(self.tick(dt_world))
    }

    pub fn tick(&mut self, dt_world: f64) -> usize {
        // A NaN would stay in `owed` and stop the world for good.
        let dt_world = if dt_world.is_finite() { dt_world } else { 0.0 };
        self.owed += dt_world.clamp(0.0, self.max_tick);
        let dt = self.world.dt();
        let mut ticks = 0;
        while self.owed >= 0.5 * dt {
            if self.steps.is_multiple_of(self.steps_per_tick as u64) {
                if self.disturbed {
                    self.mpc.skip_observation();
                    self.disturbed = false;
                }
                let x = self.world.state();
                let u = self.mpc.update(&x).to_vec();
                self.world.set_torques(&u);
                self.ticks += 1;
                ticks += 1;
            }
            self.world.step();
            self.disturbed |= self.pushing;
            self.steps += 1;
            self.owed -= dt;
        }
        self.world.clear_forces();
        self.pushing = false;
        ticks
    }

    /// A force (fx, fy), N, on `link` (0-based) at its centre of mass, acting
    /// during the next [`tick`](Self::tick) (the page calls it every frame
    /// while the mouse drags).
    pub fn push(&mut self, link: usize, fx: f64, fy: f64) -> Result<(), ProblemError> {
        self.check_vector(link, "push force", [fx, fy])?;
        self.world.set_force(link, [fx, fy]);
        self.pushing = true;
        Ok(())
    }

    /// An instantaneous impulse (px, py), N·s, on `link` at its centre of mass.
    pub fn impulse(&mut self, link: usize, px: f64, py: f64) -> Result<(), ProblemError> {
        self.check_vector(link, "impulse", [px, py])?;
        self.world.apply_impulse(link, [px, py]);
        self.disturbed = true;
        Ok(())
    }

    fn check_link(&self, link: usize) -> Result<(), ProblemError> {
        let n = self.world.n();
        if link >= n {
            return Err(ProblemError::NoSuchLink { index: link, n });
        }
        Ok(())
    }

    fn check_vector(&self, link: usize, field: &str, v: [f64; 2]) -> Result<(), ProblemError> {
        self.check_link(link)?;
        check_finite(field, &v)
    }

    /// Moves the goal x_g = [q; q̇] (length 2n).
    pub fn set_goal(&mut self, goal: &[f64]) -> Result<(), ProblemError> {
        self.mpc.set_goal(goal)
    }

    /// Changes a link's mass in the world only (the controller's model keeps
    /// its own): a model error for the controller to cope with.
    pub fn set_world_mass(&mut self, link: usize, mass: f64) -> Result<(), ProblemError> {
        self.check_link(link)?;
        if !(mass.is_finite() && mass > 0.0) {
            // numbered from 1, as in the chain's own validation
            return Err(ModelError::NonPositive {
                field: "world mass",
                link: link + 1,
                value: mass,
            }
            .into());
        }
        self.world.set_link_mass(link, mass);
        Ok(())
    }

    /// World time, s.
    pub fn time(&self) -> f64 {
        self.world.time()
    }

    /// Control ticks run so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// x = [q; q̇] of the world.
    pub fn state(&self) -> Vec<f64> {
        self.world.state()
    }

    /// Joint positions and end effector of the world's arm, flat
    /// [x₀, y₀, x₁, y₁, …] (2(n + 1) values).
    pub fn joint_positions(&self) -> Vec<f64> {
        self.world.joint_positions()
    }

    /// The goal x_g.
    pub fn goal(&self) -> Vec<f64> {
        self.mpc.goal().to_vec()
    }

    /// The controller's current plan x̄_0 … x̄_N, flat (N + 1)·2n.
    pub fn plan_states(&self) -> Vec<f64> {
        self.mpc.plan().xs.clone()
    }

    /// The torque applied now, length n.
    pub fn torque(&self) -> Vec<f64> {
        self.mpc.torque().to_vec()
    }

    /// The torque-disturbance estimate d̂, length n.
    pub fn disturbance(&self) -> Vec<f64> {
        self.mpc.disturbance().to_vec()
    }

    /// Wall-clock time of the last control tick, ms (for the page's plot of
    /// time per tick against the frame budget).
    pub fn last_tick_ms(&self) -> f64 {
        self.mpc.stats().elapsed_ms
    }

    /// Everything about the last control tick.
    pub fn last_tick(&self) -> &TickStats {
        self.mpc.stats()
    }

    /// max-abs of x − x_g in the world now.
    pub fn goal_error(&self) -> f64 {
        self.state()
            .iter()
            .zip(self.mpc.goal())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }

    pub fn world(&self) -> &RapierChain {
        &self.world
    }

    /// The world's link masses (after any [`set_world_mass`](Self::set_world_mass)).
    pub fn world_masses(&self) -> Vec<f64> {
        self.world.chain().links.iter().map(|l| l.mass).collect()
    }

    pub fn controller(&self) -> &Mpc {
        &self.mpc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::preset;

    /// Ticks are counted in world time: frames of any length add up to the
    /// same number of control ticks and engine steps, and one very long
    /// frame is capped rather than simulated in full.
    #[test]
    fn ticks_follow_world_time_not_frames() {
        let p = preset("seed").unwrap();
        let mut settings = OnlineSettings::default();
        settings.mpc.warmup_iterations = 1;
        settings.mpc.iterations_per_tick = 1;
        let mut s = OnlineSession::new(&p.chain, &p.start, &p.goal, settings.clone()).unwrap();
        let mut ticks = 0;
        for _ in 0..30 {
            ticks += s.tick(1.0 / 60.0);
        }
        // 0.5 s of world time at 100 Hz control, 1 kHz engine
        assert!((s.time() - 0.5).abs() < 1e-9, "{}", s.time());
        assert_eq!(ticks, 50);
        assert_eq!(s.ticks(), 50);
        let mut t = OnlineSession::new(&p.chain, &p.start, &p.goal, settings).unwrap();
        // uneven frames, same total
        for dt in [0.003, 0.1, 0.047, 0.09, 0.06, 0.1, 0.1] {
            t.tick(dt);
        }
        assert!((t.time() - 0.5).abs() < 1e-9, "{}", t.time());
        assert_eq!(t.ticks(), 50);
        // a frame of 5 s simulates only max_tick = 0.1 s
        t.tick(5.0);
        assert!((t.time() - 0.6).abs() < 1e-9, "{}", t.time());
        assert_eq!(t.state().len(), 4);
        assert_eq!(t.joint_positions().len(), 6);
        assert_eq!(t.plan_states().len(), 101 * 4);
        // a NaN frame simulates nothing and does not stop later frames
        assert_eq!(t.tick(f64::NAN), 0);
        assert!(matches!(
            t.try_tick(f64::INFINITY),
            Err(ProblemError::Invalid { ref field, .. }) if field == "dt_world"
        ));
        t.tick(0.05);
        assert!((t.time() - 0.65).abs() < 1e-9, "{}", t.time());
    }

    /// Bad live input is a typed error naming the value, and leaves the
    /// world as it was.
    #[test]
    fn bad_live_input_is_an_error_not_a_panic() {
        let p = preset("seed").unwrap();
        let mut s =
            OnlineSession::new(&p.chain, &p.start, &p.goal, OnlineSettings::default()).unwrap();
        let before = s.world().chain().clone();
        let e = s.set_world_mass(0, -1.0).unwrap_err().to_string();
        assert_eq!(
            e,
            "world mass of link 1 must be finite and positive, got -1"
        );
        assert!(s.set_world_mass(0, f64::NAN).is_err());
        let e = s.set_world_mass(2, 1.0).unwrap_err().to_string();
        assert!(
            e.contains("link index 2 is out of range") && e.contains("2 links"),
            "{e}"
        );
        assert!(s.push(5, 1.0, 0.0).is_err());
        let e = s.impulse(1, f64::INFINITY, 0.0).unwrap_err().to_string();
        assert!(e.contains("impulse[0]"), "{e}");
        assert!(s.set_goal(&[1.0, 2.0]).is_err());
        assert_eq!(s.world().chain(), &before);
        s.set_world_mass(1, 2.0).unwrap();
        assert_eq!(s.world().chain().links[1].mass, 2.0);

        let mut bad = OnlineSettings::default();
        bad.world.dt = 0.0;
        let e = OnlineSession::new(&p.chain, &p.start, &p.goal, bad)
            .err()
            .expect("dt = 0 accepted")
            .to_string();
        assert!(e.contains("world.dt"), "{e}");
        let bad = OnlineSettings {
            max_tick: f64::NAN,
            ..Default::default()
        };
        assert!(OnlineSession::new(&p.chain, &p.start, &p.goal, bad).is_err());
        assert!(
            OnlineSession::new(&p.chain, &p.start[..3], &p.goal, OnlineSettings::default())
                .is_err()
        );
    }

    /// Online settings from JSON: unknown fields at any depth are refused
    /// with the nearest name, and the counts that size a session or loop in
    /// it are bounded, each error naming its path.
    #[test]
    fn online_settings_errors_name_their_path() {
        let e = OnlineSettings::from_json(r#"{"mpc":{"horizon_step":50}}"#).unwrap_err();
        assert_eq!(e.field, "mpc.horizon_step");
        assert!(
            e.message.contains("did you mean `mpc.horizon_steps`?"),
            "{}",
            e.message
        );
        let e = OnlineSettings::from_json(r#"{"world":{"dt":"fast"}}"#).unwrap_err();
        assert_eq!(e.field, "world.dt");
        let p = preset("seed").unwrap();
        let field = |json: &str| {
            let s = OnlineSettings::from_json(json).unwrap();
            OnlineSession::new(&p.chain, &p.start, &p.goal, s)
                .err()
                .expect("accepted")
                .field()
        };
        assert_eq!(
            field(r#"{"mpc":{"horizon_steps":1000000000}}"#),
            "mpc.horizon_steps"
        );
        assert_eq!(
            field(r#"{"mpc":{"solver_settings":{"ddp":{"max_iterations":1000000000000}}}}"#),
            "mpc.solver_settings.ddp.max_iterations"
        );
        assert_eq!(
            field(r#"{"world":{"solver_iterations":1000000000}}"#),
            "world.solver_iterations"
        );
        assert_eq!(field(r#"{"world":{"dt":0.5}}"#), "world.dt");
        assert_eq!(
            field(r#"{"mpc":{"disturbance_gain":2}}"#),
            "mpc.disturbance_gain"
        );
    }
}
