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
/// `kkt::kkt` ≤ 1e-6.
fn check(name: &str, variant: Variant) -> crate::solver::SolveResult {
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
    // The reported trajectory satisfies the dynamics it was computed with,
    // and the least-squares multipliers of the independent check make it
    // stationary, chain5 included.
    assert!(rep.violation <= 1e-8, "{name}: {rep:?}");
    assert!(rep.stationarity <= 1e-6, "{name}: {}", rep.stationarity);
    r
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
/// chain5 (‖∂x_N/∂u_0‖ ≈ 1e18: upright 5-link chain, explicit Euler): the
/// banded least-squares check stays usable where a backward sweep would not.
#[test]
fn chain5_ddp() {
    check("chain5", Variant::Ddp);
}
/// iLQR converges only linearly here (Gauss–Newton drops ν·∇²F, which the
/// hard terminal constraint makes large): ≈ 1950 iterations, ≈ 10 s, and it
/// ends at the merit's rounding level with the measure ≈ 4e-7
/// (`acceptable_tolerance`), the independent check below 1e-6.
#[test]
fn chain5_ilqr() {
    let r = check("chain5", Variant::Ilqr);
    assert!(
        matches!(r.status, Status::ConvergedAtFloor(_)),
        "{:?}",
        r.status
    );
}
#[test]
fn seed_limited_ddp() {
    let r = check("seed_limited", Variant::Ddp);
    assert!(r.max_torque <= 15.0 + 1e-9);
}
#[test]
fn seed_limited_ilqr() {
    check("seed_limited", Variant::Ilqr);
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
    d.start(&ocp, &guess, None).unwrap();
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
        d.start(&ocp, &guess, None).unwrap();
        for it in 0..3 {
            d.compute_direction(&ocp).unwrap();
            // Δφ(α)/α = Dφ + O(α): the gap to the prediction shrinks with α,
            // and at α = 1e-5 it is a small part of the slope.
            let mut gaps = Vec::new();
            for a in [1e-3, 1e-4, 1e-5] {
                assert!(d.rollout(&ocp, a));
                let dphi = d.merit_change(&ocp);
                gaps.push((dphi / a - d.slope).abs());
                println!(
                    "{name} soft={soft} it {it} α {a:e}: Δφ/α {:.6e} slope {:.6e}",
                    dphi / a,
                    d.slope
                );
            }
            assert!(d.slope < 0.0, "{name} it {it}: not a descent direction");
            assert!(
                gaps[2] <= 1e-3 * d.slope.abs(),
                "{name} soft={soft} it {it}: {gaps:?} slope {}",
                d.slope
            );
            assert!(gaps[2] <= gaps[0], "{name} soft={soft} it {it}: {gaps:?}");
            d.try_step(&ocp).unwrap();
        }
    }
}

/// Q_u,t and V_x,t of a backward pass are first derivatives of J along the
/// closed-loop rollout u_s = ū_s + K_s (x_s − x̄_s) (at μ = 0 the gains make
/// the value update's feedforward terms vanish, so V_x,t is exactly the
/// gradient of that rollout's cost-to-go): checked against central finite
/// differences of `Ocp::cost`, with a soft terminal cost so that J is the
/// whole objective, for full DDP and iLQR, at the PD guess and after a few
/// iterations.
#[test]
fn value_and_q_gradients_match_finite_differences_of_the_closed_loop_cost() {
    let mut p = preset("seed").unwrap();
    p.terminal = crate::problem::Terminal::Soft { weight: 100.0 };
    let ocp = p.discretise().unwrap();
    let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
    let guess = pd_guess(&ocp, ocp.pd);
    // J of the closed-loop rollout from step t, with x_t and u_t moved by
    // dx and du off the nominal.
    let closed_loop = |d: &Ddp, t: usize, dx: &[f64], du: &[f64]| -> f64 {
        let mut traj = d.traj.clone();
        for i in 0..nx {
            traj.xs[t * nx + i] += dx[i];
        }
        for s in t..n {
            for i in 0..nu {
                let mut u = d.traj.us[s * nu + i];
                for a in 0..nx {
                    let gain = d.flat_gain[(s * nu + i) * nx + a];
                    u += gain * (traj.xs[s * nx + a] - d.traj.xs[s * nx + a]);
                }
                traj.us[s * nu + i] = u + if s == t { du[i] } else { 0.0 };
            }
            let (done, rest) = traj.xs.split_at_mut((s + 1) * nx);
            ocp.model.step(
                t,
                &done[s * nx..],
                &traj.us[s * nu..(s + 1) * nu],
                &mut rest[..nx],
            );
        }
        ocp.cost(&traj.xs, &traj.us)
    };
    for variant in [Variant::Ddp, Variant::Ilqr] {
        let mut d = Ddp::new(&ocp, DdpSettings::default(), variant);
        d.start(&ocp, &guess, None).unwrap();
        for it in 0..4 {
            d.compute_direction(&ocp).unwrap();
            if d.mu == 0.0 {
                let scale = d
                    .vx_all
                    .iter()
                    .chain(&d.qu_all)
                    .fold(1.0f64, |a, b| a.max(b.abs()));
                let mut worst: f64 = 0.0;
                for t in [0, 1, n / 2, n - 2, n - 1] {
                    for i in 0..nx {
                        let h = 1e-5 * (1.0 + d.traj.xs[t * nx + i].abs());
                        let mut e = vec![0.0; nx];
                        e[i] = h;
                        let plus = closed_loop(&d, t, &e, &[0.0; 8][..nu]);
                        e[i] = -h;
                        let minus = closed_loop(&d, t, &e, &[0.0; 8][..nu]);
                        let fd = (plus - minus) / (2.0 * h);
                        worst = worst.max((fd - d.vx_all[t * nx + i]).abs());
                    }
                    for i in 0..nu {
                        let h = 1e-5 * (1.0 + d.traj.us[t * nu + i].abs());
                        let mut e = vec![0.0; nu];
                        e[i] = h;
                        let plus = closed_loop(&d, t, &[0.0; 16][..nx], &e);
                        e[i] = -h;
                        let minus = closed_loop(&d, t, &[0.0; 16][..nx], &e);
                        let fd = (plus - minus) / (2.0 * h);
                        worst = worst.max((fd - d.qu_all[t * nu + i]).abs());
                    }
                }
                println!("{variant:?} iteration {it}: max |FD − (V_x, Q_u)| = {worst:.2e} of {scale:.2e}");
                assert!(
                    worst <= 1e-6 * scale,
                    "{variant:?} it {it}: {worst} (scale {scale})"
                );
            }
            d.try_step(&ocp).unwrap();
        }
        assert!(d.passes[0] > 0);
    }
}
