//! Closed loop against the engine: the MPC of `spacetime::online` steering the
//! Rapier world (`spacetime::world`), ticked in world time.
//!
//! Each test prints its measured final error, max-abs of x − x_g over the
//! last second of the run (so "holds" is checked, not just "passes
//! through"), and asserts a tolerance set from that measurement.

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
            s.impulse(1, 0.0, -3.0);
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
    let mut errors = vec![];
    for gain in [0.0, MpcSettings::default().disturbance_gain] {
        let settings = OnlineSettings {
            mpc: MpcSettings {
                disturbance_gain: gain,
                ..MpcSettings::default()
            },
            ..OnlineSettings::default()
        };
        let mut s = session("seed", settings);
        let chain = preset("seed").unwrap().chain;
        for (i, l) in chain.links.iter().enumerate() {
            s.set_world_mass(i, 1.2 * l.mass);
        }
        let r = run(&mut s, 5.0, 1.0, |_, _| {});
        report(&format!("mass +20 %, observer gain {gain}"), &r);
        errors.push(r.final_error);
    }
    // With the default (observer on) the offset is removed.
    assert!(errors[1] < 1e-2, "{}", errors[1]);
    assert!(errors[1] < errors[0], "{errors:?}");
}
