use super::feedback::Gains;
use super::report_update::{report_iteration, CostateSign};
use super::sweep::{rollout, Jacobians};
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
    ocp.cost(&xs, &us) + al.penalty(ocp, &xs)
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

/// The same check under torque limits with LQR gains: components at a
/// limit at the centre are not fed back (u = v), the others are clamped in
/// the rollout, and a clamped torque contributes nothing to ∂J_A/∂v.
#[test]
fn costate_gradient_with_limits_and_lqr_gains_matches_central_differences() {
    let ocp = preset("seed_limited").unwrap().discretise().unwrap();
    let mut al = AugmentedLagrangian::new(&ocp, AlSettings::default());
    for (k, v) in al.nu.iter_mut().enumerate() {
        *v = 0.4 - 0.2 * k as f64;
    }
    al.rho = 50.0;
    let guess = pd_guess(&ocp, ocp.pd);
    let mut xs = vec![0.0; guess.xs.len()];
    let mut us = vec![0.0; guess.us.len()];
    let mut jac = Jacobians::new(&ocp);
    jac.forward(&ocp, None, &guess.us, &mut xs, &mut us);
    let mut lqr = Gains::new(&ocp);
    assert!(lqr.riccati(&ocp, al.rho, 0.0, 0.0, &xs, &us, &jac.fx, &jac.fu));
    let active = lqr.active.iter().filter(|&&a| a).count();
    // Push the fed-back torques around so that some of them clamp.
    let v: Vec<f64> = guess
        .us
        .iter()
        .enumerate()
        .map(|(k, u)| u + 3.0 * (0.37 * k as f64).sin())
        .collect();
    jac.forward(&ocp, Some(&lqr), &v, &mut xs, &mut us);
    let saturated = lqr.count_saturated(&us);
    assert!(
        active > 0 && saturated > 0,
        "active {active}, saturated {saturated}"
    );
    let mut grad = vec![0.0; v.len()];
    jac.backward(&ocp, &mut al, Some(&lqr), &xs, &us, &mut grad);
    let scale = grad.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for k in (0..v.len()).step_by(7) {
        let mut vp = v.clone();
        let mut vm = v.clone();
        vp[k] += h;
        vm[k] -= h;
        let fd = (objective(&ocp, &al, Some(&lqr), &vp) - objective(&ocp, &al, Some(&lqr), &vm))
            / (2.0 * h);
        worst = worst.max((fd - grad[k]).abs() / scale.max(1.0));
    }
    println!(
        "limits + LQR: {active} active, {saturated} clamped, worst relative error {worst:.1e}"
    );
    assert!(worst <= 1e-6, "worst relative gradient error {worst}");
}

struct Outcome {
    status: Status,
    cost: f64,
    iterations: usize,
    terminal: f64,
    /// `kkt::kkt` (solver-independent).
    stationarity: f64,
    /// The solver's own stopping measure (in its variables v).
    own: f64,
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
        own: r.kkt,
        ms: r.solve_ms,
    };
    println!(
        "adjoint {name}: {:?} J = {:.10} iterations = {} terminal error = {:.2e} \
         stationarity: own (v) {:.2e}, kkt::kkt (u) {:.2e}; max|u| = {:.4} {:.1} ms",
        o.status, o.cost, o.iterations, o.terminal, o.own, o.stationarity, r.max_torque, o.ms
    );
    // The trajectory is the solver's own (closed-loop) rollout: every step
    // must satisfy the dynamics to rounding. Replaying its torques open loop
    // is a different computation, whose rounding the unstable chain5
    // amplifies (by ~1e15): printed, asserted only where it is benign.
    let nx = ocp.nx();
    let mut next = vec![0.0; nx];
    let mut defect: f64 = 0.0;
    for t in 0..ocp.steps {
        ocp.model
            .step(t, r.trajectory.x(t), r.trajectory.u(t), &mut next);
        for (a, b) in next.iter().zip(r.trajectory.x(t + 1)) {
            defect = defect.max((a - b).abs());
        }
    }
    assert!(defect < 1e-10, "{name}: dynamics defect {defect}");
    let mut re = r.trajectory.clone();
    re.rollout(&ocp);
    let drift = re
        .xs
        .iter()
        .zip(&r.trajectory.xs)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    println!("adjoint {name}: max defect {defect:.1e}, open-loop replay drift {drift:.2e}");
    if name != "chain5" {
        assert!(drift < 1e-6, "{name}: re-simulation drift {drift}");
    }
    if let Some(lim) = &ocp.umax {
        assert!(r.trajectory.max_torque() <= lim[0] + 1e-9);
    }
    o
}

fn check(name: &str) -> Outcome {
    let o = solve(name);
    assert_eq!(o.status, Status::Converged, "{name}");
    assert!(o.terminal <= 1e-8, "{name}: terminal error {}", o.terminal);
    let promised = AdjointSettings::default().kkt_tolerance;
    assert!(o.own <= promised, "{name}: own measure {}", o.own);
    assert!(o.cost.is_finite() && o.iterations > 0);
    o
}

fn check_with_kkt(name: &str) {
    let o = check(name);
    assert!(
        o.stationarity <= 1e-6,
        "{name}: stationarity {}",
        o.stationarity
    );
}

#[test]
fn converges_on_seed() {
    check_with_kkt("seed");
}

#[test]
fn converges_on_seed_limited() {
    check_with_kkt("seed_limited");
}

#[test]
fn converges_on_swingup2() {
    check_with_kkt("swingup2");
}

/// chain5, where a backward costate sweep is useless (open-loop sensitivity
/// ≈ 1e18), passes the banded least-squares check all the same.
#[test]
fn converges_on_chain5() {
    check_with_kkt("chain5");
}

/// The diagnosis behind the LQR variables, measured: the sensitivity of the
/// terminal state to the first control, max_i |Δx_N,i| / h for a change h of
/// u_0 (open loop) or of v_0 (under the gains), on swingup2 from the PD guess.
#[test]
fn lqr_feedback_shrinks_the_terminal_sensitivity_on_swingup2() {
    let ocp = preset("swingup2").unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let mut xs = vec![0.0; guess.xs.len()];
    let mut us = vec![0.0; guess.us.len()];
    let mut jac = Jacobians::new(&ocp);
    jac.forward(&ocp, None, &guess.us, &mut xs, &mut us);
    let mut lqr = Gains::new(&ocp);
    let rho = ocp.cost(&xs, &us);
    assert!(lqr.riccati(&ocp, rho, 0.0, 0.0, &xs, &us, &jac.fx, &jac.fu));
    let h = 1e-7;
    let nx = ocp.nx();
    let sens = |gains: Option<&Gains>| {
        let mut v = guess.us.clone();
        let mut base = vec![0.0; xs.len()];
        let mut moved = vec![0.0; xs.len()];
        rollout(&ocp, gains, &v, &mut base, &mut us.clone());
        v[0] += h;
        rollout(&ocp, gains, &v, &mut moved, &mut us.clone());
        (0..nx).fold(0.0f64, |a, i| {
            let k = ocp.steps * nx + i;
            a.max((moved[k] - base[k]).abs() / h)
        })
    };
    let (open, closed) = (sens(None), sens(Some(&lqr)));
    println!(
        "swingup2 from PD: |dx_N/du_0| open loop {open:.3e}, |dx_N/dv_0| with LQR {closed:.3e}"
    );
    assert!(closed < 1e-3 * open, "open {open}, closed {closed}");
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

/// Debugging aid: per-iteration trace (PRESET, ITERS, RHO, RC, KP, FB, QREG, MEM env vars).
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
    if let Ok(v) = std::env::var("FB") {
        set.feedback = match v.as_str() {
            "open" => Feedback::Open,
            "pd" => Feedback::Pd,
            _ => Feedback::Lqr,
        };
    }
    if let Ok(v) = std::env::var("QREG") {
        set.lqr_state_weight = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("GROW") {
        set.initial_step_growth = v.parse().unwrap();
        set.adaptive_initial_step = set.initial_step_growth > 0.0;
    }
    if let Ok(v) = std::env::var("MU") {
        set.lqr_regularization = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("CT") {
        set.constraint_tolerance = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("KKT") {
        set.kkt_tolerance = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("MEM") {
        set.memory = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("RC") {
        set.recenter_interval = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("KP") {
        set.feedback_gains.kp = v.parse().unwrap();
        set.feedback_gains.kv = 2.0 * set.feedback_gains.kp.sqrt();
    }
    let mut m = Adjoint::new(&ocp, set);
    m.start(&ocp, &guess, None).unwrap();
    let iters: usize = std::env::var("ITERS")
        .map(|v| v.parse().unwrap())
        .unwrap_or(20000);
    for it in 0..iters {
        let r = m.compute_direction(&ocp).and_then(|_| m.try_step(&ocp));
        let ms = m.measures();
        let every: usize = std::env::var("EVERY")
            .map(|v| v.parse().unwrap())
            .unwrap_or(50);
        if it % every == 0 || r.is_err() || m.converged(&ocp) {
            println!(
                "{it} J={:.8} fa={:.8} viol={:.3e} kkt={:.3e} rho={:e} outer={} inner_tol={:e} step={:?} pairs={}",
                ms.cost, m.fa, ms.violation, ms.kkt, m.al.rho, m.outer, m.inner_tol, r, m.lbfgs.pairs()
            );
        }
        if r.is_err() || m.converged(&ocp) {
            break;
        }
    }
    let rep = kkt(&ocp, m.trajectory());
    println!(
        "end: kkt::kkt stationarity = {:.3e}, open-loop measure = {:.3e}, terminal error = {:.3e}",
        rep.stationarity,
        m.open_loop_measure(&ocp),
        ocp.terminal_error(&m.trajectory().xs)
    );
}
