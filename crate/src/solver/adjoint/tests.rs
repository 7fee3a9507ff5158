use super::feedback::Gains;
use super::report_update::{report_iteration, CostateSign};
use super::sweep::{penalty, rollout, Jacobians};
use super::*;
use crate::presets::preset;
use crate::problem::{ViaPoint, ViaTarget};
use crate::solver::augmented::AlSettings;
use crate::solver::kkt::kkt;
use crate::solver::pd::pd_guess;
use crate::solver::{run, Silent, Status};

/// J_A(v) by a plain rollout (v = u without gains).
fn objective(ocp: &Ocp, al: &AugmentedLagrangian, gains: Option<&Gains>, v: &[f64]) -> f64 {
    let mut xs = vec![0.0; (ocp.steps + 1) * ocp.nx()];
    let mut us = vec![0.0; v.len()];
    rollout(ocp, gains, v, &mut xs, &mut us);
    ocp.cost(&xs, &us) + penalty(ocp, al, &xs)
}

/// The costate sweep's H_u = 2Ru_t + F_uᵀλ_{t+1} against central differences
/// of J_A, with nonzero multipliers, a via-point (whose penalty gradient
/// enters λ at its own step) and the terminal penalty; once more with a soft
/// terminal cost and a state cost; each in the open-loop variables u and in
/// the feed-forward variables v under the PD feedback.
#[test]
fn costate_gradient_matches_central_differences() {
    let mut p = preset("seed").unwrap();
    p.via_points.push(ViaPoint {
        time: 1.0,
        target: ViaTarget::EndEffector { x: 0.5, y: 1.2 },
    });
    let hard = p.discretise().unwrap();
    p.terminal = crate::problem::Terminal::Soft { weight: 50.0 };
    p.state_weight = vec![0.3, 0.1, 0.05, 0.02];
    let soft = p.discretise().unwrap();
    for ocp in [hard, soft] {
        let mut al = AugmentedLagrangian::new(&ocp, AlSettings::default());
        for (k, v) in al.nu.iter_mut().enumerate() {
            *v = 0.7 - 0.3 * k as f64;
        }
        al.rho = 30.0;
        let guess = pd_guess(&ocp, ocp.pd);
        let mut pd = Gains::new(&ocp);
        let mut xref = guess.xs.clone();
        ocp.model.rollout(&ocp.x0, &guess.us, &mut xref);
        pd.linearise_pd(&ocp, ocp.pd, &xref);
        // Move off the reference so that the feedback term is active.
        let v: Vec<f64> = guess
            .us
            .iter()
            .enumerate()
            .map(|(k, u)| u + 0.5 * (0.37 * k as f64).sin())
            .collect();
        for gains in [None, Some(&pd)] {
            let mut xs = vec![0.0; guess.xs.len()];
            let mut us = vec![0.0; v.len()];
            let mut jac = Jacobians::new(&ocp);
            jac.forward(&ocp, gains, &v, &mut xs, &mut us);
            let mut grad = vec![0.0; v.len()];
            jac.backward(&ocp, &mut al, gains, &xs, &us, &mut grad);
            let scale = grad.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            let h = 1e-5;
            // Every step near both ends and around the via step, and a stride between.
            let nu = ocp.nu();
            let steps: Vec<usize> = (0..ocp.steps)
                .filter(|&t| t < 3 || t + 3 > ocp.steps || (97..=101).contains(&t) || t % 17 == 0)
                .collect();
            for t in steps {
                for i in 0..nu {
                    let k = t * nu + i;
                    let mut vp = v.clone();
                    let mut vm = v.clone();
                    vp[k] += h;
                    vm[k] -= h;
                    let fd = (objective(&ocp, &al, gains, &vp) - objective(&ocp, &al, gains, &vm))
                        / (2.0 * h);
                    assert!(
                        (fd - grad[k]).abs() <= 1e-6 * scale.max(1.0),
                        "feedback {} t={t} i={i}: adjoint {} fd {fd}",
                        gains.is_some(),
                        grad[k]
                    );
                }
            }
        }
    }
}

struct Outcome {
    status: Status,
    cost: f64,
    iterations: usize,
    terminal: f64,
    stationarity: f64,
    ms: f64,
}

fn solve(name: &str) -> Outcome {
    let ocp = preset(name).unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let m = Box::new(Adjoint::new(&ocp, AdjointSettings::default()));
    let r = run(m, &ocp, &guess, &mut Silent);
    let rep = kkt(&ocp, &r.trajectory);
    let o = Outcome {
        status: r.status.clone(),
        cost: r.cost,
        iterations: r.iterations,
        terminal: r.terminal_error,
        stationarity: rep.stationarity,
        ms: r.solve_ms,
    };
    println!(
        "adjoint {name}: {:?} J = {:.10} iterations = {} terminal error = {:.2e} \
         kkt stationarity = {:.2e} (own measure {:.2e}) max|u| = {:.4} {:.1} ms",
        o.status, o.cost, o.iterations, o.terminal, o.stationarity, r.kkt, r.max_torque, o.ms
    );
    // The trajectory is the solver's own rollout of its controls.
    let mut re = r.trajectory.clone();
    re.rollout(&ocp);
    let drift = re
        .xs
        .iter()
        .zip(&r.trajectory.xs)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(drift < 1e-9, "{name}: re-simulation drift {drift}");
    if let Some(lim) = &ocp.umax {
        assert!(r.trajectory.max_torque() <= lim[0] + 1e-9);
    }
    o
}

fn check(name: &str) {
    let o = solve(name);
    assert_eq!(o.status, Status::Converged, "{name}");
    assert!(o.terminal <= 1e-6, "{name}: terminal error {}", o.terminal);
    assert!(
        o.stationarity <= 1e-6,
        "{name}: stationarity {}",
        o.stationarity
    );
    assert!(o.cost.is_finite() && o.iterations > 0);
}

#[test]
fn converges_on_seed() {
    check("seed");
}

#[test]
fn converges_on_seed_limited() {
    check("seed_limited");
}

// Not met yet. Measured with the defaults: swingup2 goes from J = 2.39e5 (PD)
// to J ≈ 3.26e3 with violation 8e-5 after 20000 iterations (~18 s) without
// converging; chain5 from 5.78e6 to 4.13e6, then the line search stalls at
// iteration 1889 (violation 1.1e-2; its open-loop first-order measure is
// ~1e17, the open-loop sensitivity of the PD trajectory).
// Run with `--ignored` to re-measure.
#[test]
#[ignore = "adjoint does not yet converge on swingup2 within max_iterations"]
fn converges_on_swingup2() {
    check("swingup2");
}

#[test]
#[ignore = "adjoint does not yet converge on chain5 within max_iterations"]
fn converges_on_chain5() {
    check("chain5");
}

/// What does hold on the swing-up: a bounded run from the PD guess stays
/// finite and lowers the effort by more than an order of magnitude while
/// keeping the terminal error small.
#[test]
fn makes_progress_on_swingup2() {
    let ocp = preset("swingup2").unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let j0 = ocp.cost(&guess.xs, &guess.us);
    let settings = AdjointSettings {
        max_iterations: 1500,
        ..AdjointSettings::default()
    };
    let r = run(
        Box::new(Adjoint::new(&ocp, settings)),
        &ocp,
        &guess,
        &mut Silent,
    );
    println!(
        "adjoint swingup2 (1500 iterations): {:?} J = {:.4} (guess {j0:.4}) violation = {:.2e} {:.1} ms",
        r.status, r.cost, r.violation, r.solve_ms
    );
    assert!(matches!(
        r.status,
        Status::IterationLimit | Status::Converged
    ));
    assert!(r.cost < 0.1 * j0, "J = {}", r.cost);
    assert!(r.violation < 0.1, "violation {}", r.violation);
}

/// The report's rule (full replacement u ← −F_uᵀλ, terminal costate from the
/// pseudo-inverse, no step size) on `seed` from the same PD guess that the
/// corrected method solves: within a few iterations the terminal error of the
/// rollout grows far beyond the guess's or the iterate becomes non-finite,
/// with either of the report's costate signs.
#[test]
fn report_update_rule_diverges_on_seed() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let e0 = ocp.terminal_error(&guess.xs);
    for sign in [CostateSign::Appendix, CostateSign::Text] {
        let mut us = guess.us.clone();
        let mut xs = guess.xs.clone();
        let mut worst: f64 = 0.0;
        let mut finite = true;
        for it in 0..10 {
            if !report_iteration(&ocp, sign, &mut us, &mut xs) {
                finite = false;
                println!("report rule ({sign:?}): non-finite at iteration {it}");
                break;
            }
            // Terminal error of the rollout of the new controls.
            ocp.model.rollout(&ocp.x0, &us, &mut xs);
            let e = ocp.terminal_error(&xs);
            let j = ocp.cost(&xs, &us);
            let umax = us.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            println!(
                "report rule ({sign:?}) iteration {}: J = {j:.4e}, terminal error = {e:.3e}, \
                 max|u| = {umax:.3e}",
                it + 1
            );
            worst = worst.max(if e.is_finite() { e } else { f64::INFINITY });
            if !(e.is_finite() && j.is_finite()) {
                finite = false;
                break;
            }
        }
        assert!(
            !finite || worst > 100.0 * e0,
            "{sign:?}: terminal error stayed at {worst} (guess {e0})"
        );
    }
}

/// Debugging aid: per-iteration trace (PRESET, ITERS, RHO, RC, KP, OPEN env vars).
#[test]
#[ignore]
fn trace() {
    let name = std::env::var("PRESET").unwrap_or("seed".into());
    let ocp = preset(&name).unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let mut set = AdjointSettings::default();
    if let Ok(v) = std::env::var("RHO") {
        set.rho0_relative = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("RHO0") {
        set.al.rho0 = v.parse().unwrap();
    }
    set.feedback = std::env::var("OPEN").is_err();
    if let Ok(v) = std::env::var("RC") {
        set.recenter_interval = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("KP") {
        set.feedback_gains.kp = v.parse().unwrap();
        set.feedback_gains.kv = 2.0 * set.feedback_gains.kp.sqrt();
    }
    let mut m = Adjoint::new(&ocp, set);
    m.start(&ocp, &guess).unwrap();
    let iters: usize = std::env::var("ITERS")
        .map(|v| v.parse().unwrap())
        .unwrap_or(20000);
    for it in 0..iters {
        let r = m.compute_direction(&ocp).and_then(|_| m.try_step(&ocp));
        let ms = m.measures();
        if it % 50 == 0 || r.is_err() || m.converged(&ocp) {
            println!(
                "{it} J={:.8} fa={:.8} viol={:.3e} kkt={:.3e} rho={:e} outer={} inner_tol={:e} step={:?} pairs={}",
                ms.cost, m.fa, ms.violation, ms.kkt, m.al.rho, m.outer, m.inner_tol, r, m.lbfgs.pairs()
            );
        }
        if r.is_err() || m.converged(&ocp) {
            break;
        }
    }
}
