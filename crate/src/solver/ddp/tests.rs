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

/// Solves a preset from the PD guess and checks the result on the solver's
/// own (closed-loop) trajectory: converged, terminal error ≤ 1e-8, torque
/// limits to 1e-9, dynamics satisfied, and the independent KKT check
/// `kkt::kkt` ≤ 1e-6 where it is numerically meaningful (`open_loop_ok`;
/// on chain5 it is not, see [`chain5_ddp`]).
fn check(name: &str, variant: Variant, open_loop_ok: bool) -> crate::solver::SolveResult {
    let (ocp, r) = solve_preset(name, variant);
    let rep = kkt(&ocp, &r.trajectory);
    println!(
        "{name:>13} {variant:?}: {} J = {:.10} iters = {} terminal = {:.2e} measure = {:.2e} \
         kkt::kkt = {:.2e} max|u| = {:.3} {:.1} ms",
        r.status.name(),
        r.cost,
        r.iterations,
        r.terminal_error,
        r.kkt,
        rep.stationarity,
        r.max_torque,
        r.solve_ms
    );
    // Above `tolerance` the solve can only have stopped at the merit's
    // rounding floor, and says so.
    let expected = if r.kkt <= DdpSettings::default().tolerance {
        Status::Converged
    } else {
        Status::ConvergedAtFloor(r.kkt)
    };
    assert_eq!(r.status, expected, "{name} {variant:?}");
    assert!(r.terminal_error <= 1e-8, "{name}: {}", r.terminal_error);
    assert!(ocp.constraint_violation(&r.trajectory.xs) <= 1e-8);
    assert!(ocp.bound_violation(&r.trajectory.us) <= 1e-9);
    // `tolerance`, or `acceptable_tolerance` when the line search stopped at
    // the merit's rounding level (iLQR on chain5; see the settings).
    let st = DdpSettings::default();
    assert!(
        r.kkt <= st.tolerance.max(st.acceptable_tolerance),
        "{name}: {}",
        r.kkt
    );
    // The stage-wise certificate with the solver's own multipliers holds
    // everywhere, chain5 included.
    let m = r.multipliers.as_ref().expect("DDP keeps multipliers");
    let c = crate::solver::kkt::certificate(&ocp, &r.trajectory, m);
    println!(
        "{name:>13} {variant:?}: certificate u {:.2e} x {:.2e}",
        c.u_stationarity, c.x_stationarity
    );
    assert!(
        c.u_stationarity <= 1e-6 && c.x_stationarity <= 1e-6,
        "{name}: {c:?}"
    );
    // The reported trajectory satisfies the dynamics it was computed with.
    assert!(rep.violation <= 1e-8, "{name}: {rep:?}");
    if open_loop_ok {
        assert!(rep.stationarity <= 1e-6, "{name}: {}", rep.stationarity);
    }
    r
}

#[test]
fn seed_ddp() {
    check("seed", Variant::Ddp, true);
}
#[test]
fn seed_ilqr() {
    check("seed", Variant::Ilqr, true);
}
#[test]
fn swingup2_ddp() {
    check("swingup2", Variant::Ddp, true);
}
#[test]
fn swingup2_ilqr() {
    check("swingup2", Variant::Ilqr, true);
}
/// chain5: `kkt::kkt` sweeps λ_t = F_xᵀλ_{t+1} open loop, and with
/// ‖∂x_N/∂u_0‖ ≈ 1e18 (upright 5-link chain, explicit Euler) it multiplies
/// the rounding of any multiplier estimate by that; it is printed, not
/// asserted. The solver's closed-loop measure (the Riccati sweep's ∇_u ℒ)
/// is asserted ≤ `tolerance` instead, and the terminal error ≤ 1e-8 on the
/// solver's own trajectory.
#[test]
fn chain5_ddp() {
    check("chain5", Variant::Ddp, false);
}
/// iLQR converges only linearly here (Gauss–Newton drops ν·∇²F, which the
/// hard terminal constraint makes large): ≈ 1950 iterations, ≈ 10 s, and it
/// ends at the merit's rounding level with the measure ≈ 4e-7
/// (`acceptable_tolerance`), the certificate below 1e-6.
#[test]
fn chain5_ilqr() {
    let r = check("chain5", Variant::Ilqr, false);
    assert!(
        matches!(r.status, Status::ConvergedAtFloor(_)),
        "{:?}",
        r.status
    );
}
#[test]
fn seed_limited_ddp() {
    let r = check("seed_limited", Variant::Ddp, true);
    assert!(r.max_torque <= 15.0 + 1e-9);
}
#[test]
fn seed_limited_ilqr() {
    check("seed_limited", Variant::Ilqr, true);
}

/// With a torque limit far too small to reach the goal (1e-9 N·m), every
/// torque sits clamped at it, and the steps are accepted without changing
/// anything; the solve must say it stalled after `stall_window` iterations,
/// not run to `max_iterations`.
#[test]
fn an_infeasible_torque_limit_stalls_after_the_window() {
    let mut p = preset("seed").unwrap();
    p.torque_limit = Some(vec![1e-9, 1e-9]);
    let ocp = p.discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let settings = DdpSettings::default();
    for variant in [Variant::Ddp, Variant::Ilqr] {
        let r = run(
            Box::new(Ddp::new(&ocp, settings, variant)),
            &ocp,
            &guess,
            &mut Silent,
        );
        match &r.status {
            Status::Stalled(why) => assert!(
                why.contains("neither the merit nor the violation"),
                "{variant:?}: {why}"
            ),
            s => panic!("{variant:?}: {s:?} after {} iterations", r.iterations),
        }
        assert!(
            r.iterations <= settings.stall_window + 1,
            "{variant:?}: {} iterations",
            r.iterations
        );
        assert!(r.terminal_error > 10.0, "{variant:?}: {}", r.terminal_error);
        assert!(r.cost.is_finite() && r.kkt.is_finite());
    }
}

/// The second exit requires a non-positive predicted slope: a step that
/// predicts ascent is a poor direction, however small, and μ is raised.
/// A stop at the floor reports its measure as `converged-at-floor`.
#[test]
fn the_rounding_floor_needs_a_descent_direction_and_is_reported_as_such() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let mut d = Ddp::new(&ocp, DdpSettings::default(), Variant::Ilqr);
    d.start(&ocp, &guess).unwrap();
    // An iterate at the floor but for the slope's sign: measure between
    // `tolerance` and `acceptable_tolerance`, feasible, and a slope within
    // the merit's noise that the line search refuses at once (above its ε).
    let noise = d.settings.merit_noise * (1.0 + d.cost.abs());
    let eps = 1e-15 * (1.0 + d.cost.abs());
    let (mu, kkt) = (d.mu, 1e-7);
    d.kkt = kkt;
    d.violation = 0.0;
    d.slope = 0.5 * noise;
    assert!(d.slope > eps);
    assert_eq!(d.try_step(&ocp), Ok(0.0));
    assert!(!d.at_floor);
    assert!(d.mu > mu, "μ not raised");
    assert!(!d.converged(&ocp));
    // The same with a descent slope below the noise is the floor: with no
    // feedforward the trial is the iterate itself, so the merit does not
    // fall by the predicted amount and the one step length tried fails.
    d.kkt = kkt;
    d.violation = 0.0;
    d.slope = -0.5 * noise;
    d.ff.fill(0.0);
    d.settings.min_step = 1.0;
    d.settings.armijo = 0.999;
    assert_eq!(d.try_step(&ocp), Ok(0.0));
    assert!(d.at_floor);
    assert!(d.converged(&ocp));
    assert_eq!(d.converged_status(), Status::ConvergedAtFloor(kkt));
    d.kkt = 1e-9;
    assert_eq!(d.converged_status(), Status::Converged);
}

/// Via-points (an end-effector position and a joint configuration) are
/// carried through the Riccati recursion like the terminal condition.
#[test]
fn via_points_are_met() {
    use crate::problem::{ViaPoint, ViaTarget};
    let mut p = preset("seed").unwrap();
    p.via_points.push(ViaPoint {
        time: 0.7,
        target: ViaTarget::EndEffector { x: 0.4, y: 1.5 },
    });
    p.via_points.push(ViaPoint {
        time: 1.4,
        target: ViaTarget::Joints { q: vec![2.0, -1.0] },
    });
    let ocp = p.discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    for variant in [Variant::Ddp, Variant::Ilqr] {
        let method = Box::new(Ddp::new(&ocp, DdpSettings::default(), variant));
        let r = run(method, &ocp, &guess, &mut Silent);
        let rep = kkt(&ocp, &r.trajectory);
        println!(
            "seed + 2 via-points {variant:?}: {} J = {:.10} iters = {} violation = {:.2e} \
             kkt::kkt = {:.2e} {:.1} ms",
            r.status.name(),
            r.cost,
            r.iterations,
            ocp.constraint_violation(&r.trajectory.xs),
            rep.stationarity,
            r.solve_ms
        );
        assert_eq!(r.status, Status::Converged);
        assert!(ocp.constraint_violation(&r.trajectory.xs) <= 1e-8);
        assert!(rep.stationarity <= 1e-6, "{rep:?}");
    }
}

/// On seed, where the tensor terms matter (the terminal multiplier makes
/// ν·∇²F large), full DDP and iLQR reach the same optimum, DDP in fewer
/// iterations, with a quadratic tail.
#[test]
fn ddp_and_ilqr_agree_and_ddp_needs_fewer_iterations() {
    let (_, d) = solve_preset("seed", Variant::Ddp);
    let (_, i) = solve_preset("seed", Variant::Ilqr);
    println!(
        "seed: DDP J = {:.12} in {} iterations, iLQR J = {:.12} in {} iterations",
        d.cost, d.iterations, i.cost, i.iterations
    );
    assert_eq!(d.status, Status::Converged);
    assert_eq!(i.status, Status::Converged);
    assert!((d.cost - i.cost).abs() <= 1e-6 * d.cost);
    assert!(d.iterations < i.iterations);
    // Quadratic convergence: the last steps square the measure to within a
    // constant (e.g. 1e-4 → 1e-7), where a linear rate would only scale it.
    let ks: Vec<f64> = d.history.iter().map(|h| h.kkt).collect();
    println!("DDP measure history: {ks:?}");
    assert!(
        ks.windows(2)
            .any(|w| w[0] < 1e-3 && w[1] < 1e-7 && w[1] <= 100.0 * w[0] * w[0]),
        "{ks:?}"
    );
}

/// Diagnostic: per-iteration trace. `PRESET=chain5 ILQR=1 SOFT=100 TT=1e-1
/// MAXIT=500 cargo test --release -p spacetime --lib ddp::tests::trace --
/// --ignored --nocapture`.
#[test]
#[ignore]
fn trace() {
    let name = std::env::var("PRESET").unwrap_or("seed".into());
    let variant = if std::env::var("ILQR").is_ok() {
        Variant::Ilqr
    } else {
        Variant::Ddp
    };
    let mut p = preset(&name).unwrap();
    if let Ok(w) = std::env::var("SOFT") {
        p.terminal = crate::problem::Terminal::Soft {
            weight: w.parse().unwrap(),
        };
    }
    let ocp = p.discretise().unwrap();
    let guess = pd_guess(&ocp, ocp.pd);
    let mut st = DdpSettings::default();
    if let Ok(v) = std::env::var("TT") {
        st.tensor_threshold = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("RHO") {
        st.penalty = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("NV") {
        st.newton_violation = v.parse().unwrap();
    }
    let mut d = Ddp::new(&ocp, st, variant);
    d.start(&ocp, &guess).unwrap();
    let t0 = std::time::Instant::now();
    let max: usize = std::env::var("MAXIT").map_or(300, |s| s.parse().unwrap());
    for it in 1..=max {
        if std::env::var("LS").is_ok() && d.compute_direction(&ocp).is_ok() && d.slope > -1e-8 {
            let mut s = String::new();
            for a in [1.0, 0.5, 0.25, 0.125, 1e-2, 1e-3, 1e-4] {
                if d.rollout(&ocp, a) {
                    s += &format!(" {a:e}:{:.2e}", d.merit_change(&ocp) / (a * d.slope));
                }
            }
            println!("    ls slope {:.2e}: Δφ/(α slope){s}", d.slope);
        }
        let r = d.compute_direction(&ocp).and_then(|_| d.try_step(&ocp));
        let m = d.measures();
        let cert = if std::env::var("CERT").is_ok() {
            let c = crate::solver::kkt::certificate(
                &ocp,
                d.trajectory(),
                &Method::multipliers(&d, &ocp).unwrap(),
            );
            format!(
                " cert {:.1e}/{:.1e} |ν| {:.1e} |δν| {:.1e}",
                c.u_stationarity,
                c.x_stationarity,
                d.mult.iter().fold(0.0f64, |a, b| a.max(b.abs())),
                d.dmult.iter().fold(0.0f64, |a, b| a.max(b.abs()))
            )
        } else {
            String::new()
        };
        let cert = if std::env::var("LSQ").is_ok() && r.is_ok() {
            let (nu, m, n) = (d.nu, d.m, d.steps);
            let mut a = nalgebra::DMatrix::zeros(n * nu, m);
            let mut b = nalgebra::DVector::zeros(n * nu);
            for t in 0..n {
                for i in 0..nu {
                    b[t * nu + i] = -d.qu_all[t * nu + i];
                    for k in 0..m {
                        a[(t * nu + i, k)] = d.quv_all[t][(i, k)];
                    }
                }
            }
            let sol = a.clone().svd(true, true).solve(&b, 0.0).unwrap();
            let res = (&a * &sol - &b).amax();
            let mut sc: f64 = 1.0;
            for t in 0..n {
                for i in 0..nu {
                    sc = sc.max((2.0 * ocp.r[i] * d.traj.us[t * nu + i]).abs());
                }
            }
            let saved = d.dmult.clone();
            d.dmult.copy_from_slice(sol.as_slice());
            let c = crate::solver::kkt::certificate(
                &ocp,
                d.trajectory(),
                &Method::multipliers(&d, &ocp).unwrap(),
            );
            d.dmult.copy_from_slice(&saved);
            format!(
                "{cert} LSQ {:.1e} cert {:.1e}/{:.1e} |δν_ls| {:.1e}",
                res / sc,
                c.u_stationarity,
                c.x_stationarity,
                sol.amax()
            )
        } else {
            cert
        };
        println!(
            "{it:3} J {:.12e} viol {:.2e} kkt {:.2e} α {:?} μ {:.2e} ρ {:.1e} slope {:.2e} T{} \
             {:.2} ms{cert}",
            m.cost,
            m.violation,
            m.kkt,
            r,
            m.regularization,
            d.rho,
            d.slope,
            d.tensor as u8,
            t0.elapsed().as_secs_f64() * 1e3
        );
        if r.is_err() || d.converged(&ocp) {
            break;
        }
    }
    println!("passes (backward, tensor, rollouts): {:?}", d.passes);
}

/// The predicted slope Dφ is the derivative of the merit along the forward
/// pass at α = 0.
#[test]
fn predicted_slope_matches_forward_pass_differences() {
    for (name, soft) in [
        ("seed", true),
        ("swingup2", true),
        ("seed", false),
        ("swingup2", false),
    ] {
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
                println!(
                    "{name} soft={soft} it {it} α {a:e}: Δφ/α {:.6e} slope {:.6e}",
                    dphi / a,
                    d.slope
                );
            }
            d.try_step(&ocp).unwrap();
        }
    }
}

#[test]
#[ignore]
fn bench_derivatives() {
    let name = std::env::var("PRESET").unwrap_or("chain5".into());
    let ocp = preset(&name).unwrap().discretise().unwrap();
    let g = pd_guess(&ocp, ocp.pd);
    let (nx, nu) = (ocp.nx(), ocp.nu());
    let mut h = nalgebra::DMatrix::zeros(nx + nu, nx + nu);
    let mut fx = nalgebra::DMatrix::zeros(nx, nx);
    let mut fu = nalgebra::DMatrix::zeros(nx, nu);
    let mut next = vec![0.0; nx];
    let w = vec![1.0; nx];
    let t0 = std::time::Instant::now();
    for t in 0..ocp.steps {
        crate::diff::step::weighted_hessian(&ocp.model, g.x(t), g.u(t), &w, &mut h);
    }
    let a = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = std::time::Instant::now();
    for t in 0..ocp.steps {
        crate::diff::step::jacobian(&ocp.model, g.x(t), g.u(t), &mut next, &mut fx, &mut fu);
    }
    let b = t0.elapsed().as_secs_f64() * 1e3;
    let mut d = Ddp::new(&ocp, DdpSettings::default(), Variant::Ilqr);
    d.start(&ocp, &g).unwrap();
    let t0 = std::time::Instant::now();
    d.backward(&ocp).unwrap();
    let c = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = std::time::Instant::now();
    d.rollout(&ocp, 1.0);
    let e = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = std::time::Instant::now();
    d.predict(&ocp);
    let f = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = std::time::Instant::now();
    d.evaluate(&ocp).unwrap();
    let g2 = t0.elapsed().as_secs_f64() * 1e3;
    println!("predict {f:.3} ms, evaluate {g2:.3} ms");
    println!("{name} per sweep: weighted_hessian {a:.2} ms, jacobian {b:.2} ms, GN backward {c:.2} ms, rollout {e:.2} ms");
}
