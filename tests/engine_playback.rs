//! "Play in the engine": a converged DDP/iLQR plan replayed in Rapier, open
//! loop and with the plan's own feedback gains.
//!
//! The plan is optimised on explicit Euler at dt = T/N, the engine
//! integrates the bodies in maximal coordinates at ≤ 1 ms, so the open-loop
//! torques drive a slightly different system and the error grows along the
//! horizon; the gains K_t of the last backward pass correct it.

use spacetime::presets::preset;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{method, Driver, Settings, SolverKind, Status};
use spacetime::world::{play_plan, playback::engine_settings};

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
    let fb = p.feedback_terminal_error.unwrap();
    println!(
        "{task}/{}: terminal error open loop {:.3e}, with feedback {fb:.3e}",
        kind.name(),
        p.open_loop_terminal_error
    );
    assert_eq!(p.open_loop.len(), traj.xs.len());
    (p.open_loop_terminal_error, fb)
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
        assert!(fb < 0.03, "{task}: feedback {fb} vs open loop {open}");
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
