//! "Play in the engine": a converged plan replayed in Rapier, open loop and
//! with feedback: a DDP/iLQR plan's own gains, or for the SQP a tracking
//! LQR about its plan.
//!
//! The plan is optimised on our own discretisation, the engine integrates
//! the bodies in maximal coordinates at ≤ 1 ms (and a character's contacts
//! by its own soft contact solver), so the open-loop torques drive a
//! slightly different system and the error grows along the horizon; the
//! gains correct it.

use spacetime::model::Plant;
use spacetime::presets::preset;
use spacetime::solver::keyframe::keyframe_guess;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{method, Driver, Settings, SolverKind, Status};
use spacetime::world::{play_plan, playback::engine_settings, Gains};

fn playback(task: &str, kind: SolverKind) -> (f64, f64) {
    let ocp = preset(task).unwrap().discretise().unwrap();
    let mut d = Driver::new(
        method(kind, &ocp, &Settings::default()),
        &pd_guess(&ocp, ocp.pd),
    );
    while d.step(&ocp, false).is_some() {}
    assert_eq!(d.status(), Some(&Status::Converged), "{task}");
    let m = d.method();
    let traj = m.trajectory();
    let gains = m.feedback().expect("DDP and iLQR keep their gains");
    let p = play_plan(&ocp, &traj.xs, &traj.us, Some(gains)).unwrap();
    assert_eq!(p.gains, Gains::Plan);
    let fb = p.feedback.terminal_error;
    println!(
        "{task}/{}: terminal error open loop {:.3e}, with feedback {fb:.3e}",
        kind.name(),
        p.open_loop.terminal_error
    );
    assert_eq!(p.open_loop.states.len(), traj.xs.len());
    assert_eq!(
        (p.open_loop.landing_error, p.open_loop.clearance),
        (None, None)
    );
    (p.open_loop.terminal_error, fb)
}

#[test]
fn feedback_gains_hold_the_engine_on_the_plan_where_open_loop_drifts() {
    for (task, kind) in [
        ("seed", SolverKind::Ddp),
        ("seed", SolverKind::Ilqr),
        ("swingup2", SolverKind::Ddp),
    ] {
        let (open, fb) = playback(task, kind);
        assert!(open > 1.0, "{task}: open loop did not drift ({open})");
        // 8.0e-3, 8.8e-3 and 3.1e-2 rad with the controller at the engine's
        // rate (playback::play says why it runs there)
        assert!(fb < 0.05, "{task}: feedback {fb} vs open loop {open}");
    }
}

/// An SQP plan keeps no gains; the tracking LQR about it holds the engine's
/// arm near the goal where open loop it swings off.
#[test]
fn the_lqr_holds_an_sqp_plan_in_the_engine() {
    for task in ["seed", "arm_obstacle"] {
        let ocp = preset(task).unwrap().discretise().unwrap();
        let mut d = Driver::new(
            method(SolverKind::Sqp, &ocp, &Settings::default()),
            &pd_guess(&ocp, ocp.pd),
        );
        while d.step(&ocp, false).is_some() {}
        assert_eq!(d.status(), Some(&Status::Converged), "{task}");
        let traj = d.method().trajectory();
        let p = play_plan(&ocp, &traj.xs, &traj.us, None).unwrap();
        assert_eq!(p.gains, Gains::Lqr);
        let (open, fb) = (p.open_loop.terminal_error, p.feedback.terminal_error);
        println!(
            "{task}/sqp: terminal error open loop {open:.3e}, with the LQR {fb:.3e}; \
             clearance {:?} / {:?}",
            p.open_loop.clearance, p.feedback.clearance
        );
        assert!(open > 1.0, "{task}: open loop did not drift ({open})");
        assert!(fb < 0.1 && fb < open / 100.0, "{task}: {fb} vs {open}");
        if task == "arm_obstacle" {
            let c = p.feedback.clearance.unwrap();
            assert!(
                c > 0.0,
                "{task}: the engine's arm entered the obstacle ({c} m)"
            );
        }
    }
}

#[test]
fn bad_plans_are_typed_errors() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let g = pd_guess(&ocp, ocp.pd);
    let e = play_plan(&ocp, &g.xs, &g.us[1..], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("us has length"), "{e}");
    let mut us = g.us.clone();
    us[3] = f64::NAN;
    let e = play_plan(&ocp, &g.xs, &us, None).unwrap_err().to_string();
    assert!(e.contains("us[3]"), "{e}");
    let e = play_plan(&ocp, &g.xs, &g.us, Some(&[1.0]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("gains has length"), "{e}");
    // engine steps divide the plan's step exactly
    for dt in [0.01, 2.0 / 150.0, 0.0005] {
        let s = engine_settings(dt);
        let k = dt / s.dt;
        assert!((k - k.round()).abs() < 1e-9 && s.dt <= 1e-3 + 1e-15, "{dt}");
    }
}

/// The SQP's answer on each character, played with the tracking LQR's
/// gains.
///
/// `biped_step`'s gentle step is tracked: the LQR puts the engine's biped
/// on its mark where open loop it falls short. The jumps are not: their
/// optima spin the light links far faster than a 10 ms step resolves
/// (luxo_hop's head reaches 179 rad/s, 1.8 rad a step; the hopper's foot
/// 90 rad/s), so the plan's own torques, run in our own model at 1 ms with
/// the contacts held exactly, already leave it (luxo_hop's head by 0.08
/// rad in 50 ms), and the LQR about it does not land them, in that model or
/// in the engine (docs/online.md). On the lamp the LQR still more than
/// halves the open loop's miss (−36 cm against −87 cm on luxo_hop); the
/// hopper falls with it.
#[test]
fn the_lqr_tracks_a_characters_plan_that_its_step_resolves() {
    for task in ["biped_step", "luxo_hop", "luxo_hurdle", "hopper"] {
        let ocp = preset(task).unwrap().discretise().unwrap();
        let Plant::Character(c) = &ocp.model else {
            panic!("{task} is a character")
        };
        let mut d = Driver::new(
            method(SolverKind::Sqp, &ocp, &Settings::default()),
            &keyframe_guess(&ocp, c),
        );
        while d.step(&ocp, false).is_some() {}
        assert_eq!(d.status(), Some(&Status::Converged), "{task}");
        let traj = d.method().trajectory();
        let p = play_plan(&ocp, &traj.xs, &traj.us, None).unwrap();
        assert_eq!(p.gains, Gains::Lqr);
        let (open, fb) = (&p.open_loop, &p.feedback);
        println!(
            "{task}/sqp: landing error open loop {:+.4} m, with the LQR {:+.4} m; \
             terminal error {:.3e} / {:.3e}; clearance {:?} / {:?}",
            open.landing_error.unwrap(),
            fb.landing_error.unwrap(),
            open.terminal_error,
            fb.terminal_error,
            open.clearance,
            fb.clearance,
        );
        assert!(fb.states.iter().all(|v| v.is_finite()), "{task}");
        assert_eq!(fb.clearance.is_some(), !ocp.obstacles.is_empty(), "{task}");
        let (o, f) = (open.landing_error.unwrap(), fb.landing_error.unwrap());
        if task.starts_with("luxo") {
            assert!(
                f.abs() < 0.5 * o.abs(),
                "{task}: {f} m with the LQR, {o} m open loop"
            );
        }
        if task == "biped_step" {
            assert!(o.abs() > 0.1, "{task}: open loop landed {o} m off");
            assert!(f.abs() < 0.01, "{task}: the LQR landed {f} m off");
            assert!(fb.terminal_error < 0.1, "{task}: {}", fb.terminal_error);
        }
    }
}
