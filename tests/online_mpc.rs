//! Closed loop against the engine: the MPC of `spacetime::online` steering the
//! Rapier world (`spacetime::world`), ticked in world time.
//!
//! Each test prints its measured final error, max-abs of x − x_g over the
//! last second of the run (so "holds" is checked, not just "passes
//! through"), and asserts a tolerance set from that measurement.
//!
//! Measured (release, defaults: iLQR, horizon 100, 2 iterations per tick;
//! the first tick's 30 warm-up iterations are the "worst" tick times printed):
//!
//! | test | max-abs x − x_g over the last second |
//! |---|---|
//! | seed, 4 s | 1.5e-3 |
//! | swingup2, 5 s | 2.7e-3 |
//! | impulse 3 N·s on link 2 at 0.5 s, 5 s | 5.0e-4 – 5.9e-4 |
//! | world masses +20 %, 5 s: pure MPC / goal integral / default | 3.5e-2 / 1.3e-3 / 5.2e-4 |
//! | goal moved at 3 s, 8 s | 4.7e-3 |
//! | chain5 (with DDP gains), 6 s | 1.0e-2 |
//!
//! The 1e-2 tolerances are 2–20× those; they are loose because the tick's
//! time budget makes the iteration count depend on the machine's load.

use spacetime::online::{MpcSettings, OnlineSession, OnlineSettings};
use spacetime::presets::preset;

struct Run {
    /// max-abs of x − x_g over the last `hold` seconds.
    final_error: f64,
    /// max |q − q_g| at the very end.
    end_error: f64,
    worst_tick_ms: f64,
    mean_tick_ms: f64,
}

/// Runs `session` for `seconds` in 60 Hz frames, calling `during(t, s)`
/// before each frame, and measures the error over the last `hold` seconds.
fn run(
    session: &mut OnlineSession,
    seconds: f64,
    hold: f64,
    mut during: impl FnMut(f64, &mut OnlineSession),
) -> Run {
    let frame = 1.0 / 60.0;
    let mut final_error: f64 = 0.0;
    let (mut worst, mut total, mut count) = (0.0f64, 0.0, 0usize);
    while session.time() < seconds - 1e-9 {
        during(session.time(), session);
        if session.tick(frame) > 0 {
            worst = worst.max(session.last_tick_ms());
            total += session.last_tick_ms();
            count += 1;
        }
        assert!(
            session.state().iter().all(|v| v.is_finite()),
            "non-finite world state at t = {}",
            session.time()
        );
        if session.time() > seconds - hold {
            final_error = final_error.max(session.goal_error());
        }
    }
    let n = session.state().len() / 2;
    let end_error = session.state()[..n]
        .iter()
        .zip(session.goal())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    Run {
        final_error,
        end_error,
        worst_tick_ms: worst,
        mean_tick_ms: total / count.max(1) as f64,
    }
}

fn session(task: &str, settings: OnlineSettings) -> OnlineSession {
    let p = preset(task).unwrap();
    OnlineSession::new(&p.chain, &p.start, &p.goal, settings).unwrap()
}

fn report(name: &str, r: &Run) {
    println!(
        "{name}: max |x − x_g| over the last second = {:.2e}, |q − q_g| at the end = {:.2e}; tick {:.2} ms mean, {:.2} ms worst",
        r.final_error, r.end_error, r.mean_tick_ms, r.worst_tick_ms
    );
}

#[test]
fn reaches_and_holds_the_goal_from_seed() {
    let mut s = session("seed", OnlineSettings::default());
    let r = run(&mut s, 4.0, 1.0, |_, _| {});
    report("seed", &r);
    assert!(r.final_error < 1e-2, "{}", r.final_error);
}

#[test]
fn reaches_and_holds_the_goal_from_swingup2() {
    let mut s = session("swingup2", OnlineSettings::default());
    let r = run(&mut s, 5.0, 1.0, |_, _| {});
    report("swingup2", &r);
    assert!(r.final_error < 1e-2, "{}", r.final_error);
}

#[test]
fn recovers_from_an_impulse_mid_motion() {
    let mut s = session("seed", OnlineSettings::default());
    let mut pushed = false;
    let mut deviation: f64 = 0.0;
    let r = run(&mut s, 5.0, 1.0, |t, s| {
        if !pushed && t >= 0.5 {
            // 3 N·s sideways on the tip link at mid-motion: about 1.5 m/s
            // of sudden velocity on a 1 kg link.
            s.impulse(1, 0.0, -3.0).unwrap();
            pushed = true;
        }
        if pushed && t < 1.5 {
            deviation = deviation.max(s.state()[3].abs());
        }
    });
    report("impulse", &r);
    println!("impulse: peak |q̇_2| after the push {deviation:.2} rad/s");
    assert!(deviation > 1.0, "the impulse did disturb the arm");
    assert!(r.final_error < 1e-2, "{}", r.final_error);
}

#[test]
fn reaches_the_goal_with_a_20_percent_mass_error_in_the_world() {
    // Every link 20 % heavier in the world than in the controller's model.
    let d = MpcSettings::default();
    let configs = [
        ("pure MPC (no goal integral, no observer)", 0.0, 0.0),
        ("goal integral only", d.goal_integral_gain, 0.0),
        (
            "default (goal integral and observer)",
            d.goal_integral_gain,
            d.disturbance_gain,
        ),
    ];
    let mut errors = vec![];
    for (name, integral, observer) in configs {
        let settings = OnlineSettings {
            mpc: MpcSettings {
                goal_integral_gain: integral,
                disturbance_gain: observer,
                ..MpcSettings::default()
            },
            ..OnlineSettings::default()
        };
        let mut s = session("seed", settings);
        let chain = preset("seed").unwrap().chain;
        for (i, l) in chain.links.iter().enumerate() {
            s.set_world_mass(i, 1.2 * l.mass).unwrap();
        }
        let r = run(&mut s, 5.0, 1.0, |_, _| {});
        report(&format!("mass +20 %, {name}"), &r);
        errors.push(r.final_error);
    }
    // Pure receding-horizon control settles off the goal; the default does not.
    assert!(errors[0] > 1e-2, "{errors:?}");
    assert!(errors[2] < 1e-2, "{errors:?}");
}

#[test]
fn follows_a_goal_moved_while_holding() {
    let mut s = session("seed", OnlineSettings::default());
    let new_goal = [std::f64::consts::FRAC_PI_4, 1.0, 0.0, 0.0];
    let mut moved = false;
    let r = run(&mut s, 8.0, 1.0, |t, s| {
        if !moved && t >= 3.0 {
            s.set_goal(&new_goal).unwrap();
            moved = true;
        }
    });
    report("goal moved at 3 s", &r);
    assert_eq!(s.goal(), new_goal.to_vec());
    assert!(r.final_error < 1e-2, "{}", r.final_error);
}

#[test]
fn chain5_swings_up_and_holds() {
    let mut s = session("chain5", OnlineSettings::default());
    let r = run(&mut s, 6.0, 1.0, |_, _| {});
    report("chain5", &r);
    assert!(s.controller().gains().is_some());
    assert!(r.final_error < 5e-2, "{}", r.final_error);
}

/// A push held for 0.8 s (the page's drag on a link): the controller fights
/// it, the observer does not learn it as model error, and the arm returns
/// once it ends. Measured: peak max-abs x − x_g 4.7 (mostly q̇), |d̂| ≤ 1.4e-3.
/// Were the push learnt as model error, d̂ would reach tens of N·m and the
/// release would fling the arm.
#[test]
fn recovers_from_a_held_push_without_learning_it() {
    let mut s = session("seed", OnlineSettings::default());
    let (mut peak, mut worst_d) = (0.0f64, 0.0f64);
    let r = run(&mut s, 7.0, 1.0, |t, s| {
        if (2.0..2.8).contains(&t) {
            s.push(1, 70.0, -25.0).unwrap();
            peak = peak.max(s.goal_error());
            worst_d = s.disturbance().iter().fold(worst_d, |m, d| m.max(d.abs()));
        }
    });
    report("held push", &r);
    println!("held push: peak error {peak:.2}, largest |d| during the push {worst_d:.2e}");
    assert!(peak > 0.5, "the push did not move the arm ({peak})");
    assert!(
        worst_d < 1.0,
        "the observer learnt the push: |d| = {worst_d}"
    );
    assert!(r.final_error < 1e-2, "{}", r.final_error);
}
