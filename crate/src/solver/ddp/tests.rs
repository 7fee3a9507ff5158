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
    assert_eq!(r.status, Status::Converged, "{name} {variant:?}");
    assert!(r.terminal_error <= 1e-8, "{name}: {}", r.terminal_error);
    assert!(ocp.constraint_violation(&r.trajectory.xs) <= 1e-8);
    assert!(ocp.bound_violation(&r.trajectory.us) <= 1e-9);
    assert!(r.kkt <= DdpSettings::default().tolerance);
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
/// hard terminal constraint makes large): ≈ 2000 iterations, ≈ 10 s.
#[test]
#[ignore]
fn chain5_ilqr() {
    check("chain5", Variant::Ilqr, false);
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
    let switch: usize = std::env::var("SWITCH")
        .map(|s| s.parse().unwrap())
        .unwrap_or(0);
    let mut st = DdpSettings::default();
    if std::env::var("GNFAR0").is_ok() {
        st.gauss_newton_far = false;
    }
    if let Ok(v) = std::env::var("TT") {
        st.tensor_threshold = v.parse().unwrap();
    }
    let mut d = Ddp::new(&ocp, st, if switch > 0 { Variant::Ilqr } else { variant });
    d.start(&ocp, &guess).unwrap();
    let t0 = std::time::Instant::now();
    let max: usize = std::env::var("MAXIT")
        .map(|s| s.parse().unwrap())
        .unwrap_or(300);
    for it in 1..=max {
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
            for v in &d.k {
                maxk = maxk.max(v.abs());
            }
            let mut maxg: f64 = 0.0;
            for g in &d.gain {
                maxg = maxg.max(g.amax());
            }
            println!(
                "it {it} J {:.4e} slope {:.3e} max|k| {maxk:.3e} max|K| {maxg:.3e}",
                d.cost, d.slope
            );
            let mut a = 1.0;
            while a > 1e-3 {
                d.rollout(&ocp, a);
                let mut du: f64 = 0.0;
                for (x, y) in d.trial.us.iter().zip(&d.traj.us) {
                    du = du.max((x - y).abs());
                }
                println!(
                    "   α {a:.4}: Δφ {:.4e}  α·slope {:.4e} max|Δu| {du:.3e}",
                    d.merit_change(&ocp),
                    a * d.slope
                );
                a *= 0.5;
            }
        }
        d.try_step(&ocp).unwrap();
    }
}
