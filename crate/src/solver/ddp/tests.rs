//! Preset tests: convergence, terminal error on the solver's own trajectory,
//! torque limits, and the independent KKT check.

use super::*;
use crate::presets::preset;
use crate::solver::{kkt::kkt, pd::pd_guess, run, Silent, Status};

fn solve_preset(name: &str, variant: Variant) -> (Ocp, crate::solver::SolveResult) {
    let ocp = preset(name).unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let method = Box::new(Ddp::new(&ocp, DdpSettings::default(), variant));
    let r = run(method, &ocp, &guess, &mut Silent);
    (ocp, r)
}

fn check(name: &str, variant: Variant) {
    let (ocp, r) = solve_preset(name, variant);
    let rep = kkt(&ocp, &r.trajectory);
    println!(
        "{name:>13} {variant:?}: {:?} J = {:.10} iters = {} terminal = {:.2e} kkt(own) = {:.2e} \
         kkt(check) = {:.2e} max|u| = {:.3} {:.1} ms",
        r.status,
        r.cost,
        r.iterations,
        r.terminal_error,
        r.kkt,
        rep.stationarity,
        r.max_torque,
        r.solve_ms
    );
    assert_eq!(r.status, Status::Converged, "{name} {variant:?}");
    assert!(r.terminal_error <= 1e-8, "{name}: {}", r.terminal_error);
    assert!(ocp.constraint_violation(&r.trajectory.xs) <= 1e-8);
    assert!(ocp.bound_violation(&r.trajectory.us) <= 1e-9);
    assert!(rep.violation <= 1e-8, "{name}: {rep:?}");
    assert!(rep.stationarity <= 1e-6, "{name}: {}", rep.stationarity);
}

#[test]
fn seed_ddp() {
    check("seed", Variant::Ddp);
}
#[test]
fn seed_ilqr() {
    check("seed", Variant::Ilqr);
}
#[test]
fn swingup2_ddp() {
    check("swingup2", Variant::Ddp);
}
#[test]
fn swingup2_ilqr() {
    check("swingup2", Variant::Ilqr);
}
#[test]
fn chain5_ddp() {
    check("chain5", Variant::Ddp);
}
#[test]
fn chain5_ilqr() {
    check("chain5", Variant::Ilqr);
}
#[test]
fn seed_limited_ddp() {
    check("seed_limited", Variant::Ddp);
}
#[test]
fn seed_limited_ilqr() {
    check("seed_limited", Variant::Ilqr);
}

#[test]
#[ignore]
fn trace() {
    let name = std::env::var("PRESET").unwrap_or("seed".into());
    let variant = if std::env::var("ILQR").is_ok() { Variant::Ilqr } else { Variant::Ddp };
    let mut p = preset(&name).unwrap();
    if let Ok(w) = std::env::var("SOFT") {
        p.terminal = crate::problem::Terminal::Soft { weight: w.parse().unwrap() };
    }
    let ocp = p.discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let switch: usize = std::env::var("SWITCH").map(|s| s.parse().unwrap()).unwrap_or(0);
    let mut d = Ddp::new(&ocp, DdpSettings::default(), if switch > 0 { Variant::Ilqr } else { variant });
    d.start(&ocp, &guess).unwrap();
    let t0 = std::time::Instant::now();
    for it in 1..=300 {
        if it == switch {
            d.variant = variant;
            println!("switch to {variant:?}");
        }
        let r = d.compute_direction(&ocp).and_then(|_| d.try_step(&ocp));
        let m = d.measures();
        println!(
            "{it:3} J {:.12e} viol {:.2e} kkt {:.2e} α {:?} μ {:.2e} ρ {:.1e} slope {:.2e} {:.2} ms",
            m.cost, m.violation, m.kkt, r, m.regularization, d.rho, d.slope,
            t0.elapsed().as_secs_f64() * 1e3
        );
        if r.is_err() || d.converged(&ocp) {
            break;
        }
    }
}
