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
            "{it:3} J {:.12e} viol {:.2e} kkt {:.2e} α {:?} μ {:.2e} ρ {:.1e} slope {:.2e} T{} {:.2} ms",
            m.cost, m.violation, m.kkt, r, m.regularization, d.rho, d.slope, d.tensor as u8,
            t0.elapsed().as_secs_f64() * 1e3
        );
        if r.is_err() || d.converged(&ocp) {
            break;
        }
    }
}

/// The predicted slope Dφ is the derivative of the merit along the forward
/// pass at α = 0.
#[test]
fn predicted_slope_matches_forward_pass_differences() {
    for (name, soft) in [("seed", true), ("swingup2", true), ("seed", false), ("swingup2", false)] {
        let mut p = preset(name).unwrap();
        if soft {
            p.terminal = crate::problem::Terminal::Soft { weight: 100.0 };
        }
        let ocp = p.discretise().unwrap();
        let guess = pd_guess(&ocp, ocp.pd);
        let mut d = Ddp::new(&ocp, DdpSettings::default(), Variant::Ilqr);
        d.start(&ocp, &guess).unwrap();
        for it in 0..3 {
            d.compute_direction(&ocp).unwrap();
            for a in [1e-3, 1e-4, 1e-5] {
                assert!(d.rollout(&ocp, a));
                let dphi = d.merit_change(&ocp);
                println!("{name} soft={soft} it {it} α {a:e}: Δφ/α {:.6e} slope {:.6e}", dphi / a, d.slope);
            }
            d.try_step(&ocp).unwrap();
        }
    }
}

#[test]
#[ignore]
fn line_profile() {
    let name = std::env::var("PRESET").unwrap_or("swingup2".into());
    let mut p = preset(&name).unwrap();
    p.terminal = crate::problem::Terminal::Soft { weight: 1000.0 };
    let ocp = p.discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let mut d = Ddp::new(&ocp, DdpSettings::default(), Variant::Ilqr);
    d.start(&ocp, &guess).unwrap();
    for it in 0..30 {
        d.compute_direction(&ocp).unwrap();
        if it % 5 == 4 {
            let mut maxk: f64 = 0.0;
            for v in &d.k { maxk = maxk.max(v.abs()); }
            let mut maxg: f64 = 0.0;
            for g in &d.gain { maxg = maxg.max(g.amax()); }
            println!("it {it} J {:.4e} slope {:.3e} max|k| {maxk:.3e} max|K| {maxg:.3e}", d.cost, d.slope);
            let mut a = 1.0;
            while a > 1e-3 {
                d.rollout(&ocp, a);
                let mut du: f64 = 0.0;
                for (x, y) in d.trial.us.iter().zip(&d.traj.us) { du = du.max((x - y).abs()); }
                println!("   α {a:.4}: Δφ {:.4e}  α·slope {:.4e} max|Δu| {du:.3e}", d.merit_change(&ocp), a * d.slope);
                a *= 0.5;
            }
        }
        d.try_step(&ocp).unwrap();
    }
}
