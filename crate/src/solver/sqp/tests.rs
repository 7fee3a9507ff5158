use super::*;
use crate::presets::preset;
use crate::problem::{ViaPoint, ViaTarget};
use crate::solver::kkt::kkt;
use crate::solver::pd::pd_guess;
use crate::solver::{run, IterationReport, SolveResult, Status};

/// Runs the SQP through the crate's [`Driver`].
fn solve(ocp: &Ocp, settings: SqpSettings, log: bool) -> SolveResult {
    let guess = pd_guess(ocp, ocp.pd);
    let mut observer = |r: &IterationReport| {
        if log {
            println!(
                "  it {:3}  J {:.10e}  viol {:.2e}  kkt {:.2e}  α {:.3}  δ {:.0e}",
                r.iteration, r.cost, r.violation, r.kkt, r.step, r.regularization
            );
        }
        true
    };
    run(
        Box::new(Sqp::new(ocp, settings)),
        ocp,
        &guess,
        &mut observer,
    )
}

/// Converged, on the goal, in the box, and stationary by the independent
/// check (chain5 included).
fn check(name: &str, ocp: &Ocp, res: &SolveResult) {
    let rep = kkt(ocp, &res.trajectory);
    println!(
        "{name}: {:?} J = {:.10} iterations {} terminal error {:.2e} violation {:.2e} \
         kkt(own) {:.2e} kkt::kkt stationarity {:.2e} max|u| {:.4} solve {:.1} ms",
        res.status,
        res.cost,
        res.iterations,
        res.terminal_error,
        rep.violation,
        res.kkt,
        rep.stationarity,
        res.max_torque,
        res.solve_ms
    );
    assert_eq!(res.status, Status::Converged, "{name}");
    assert!(res.terminal_error <= 1e-8, "{name}: {}", res.terminal_error);
    assert!(
        rep.violation <= 1e-8,
        "{name}: kkt violation {}",
        rep.violation
    );
    assert!(ocp.bound_violation(&res.trajectory.us) <= 1e-9, "{name}");
    assert!(
        rep.stationarity <= 1e-6,
        "{name}: stationarity {}",
        rep.stationarity
    );
}

#[test]
fn converges_on_all_presets_from_the_pd_guess() {
    for name in ["seed", "swingup2", "chain5", "seed_limited"] {
        let ocp = preset(name).unwrap().discretise().unwrap();
        println!("{name}:");
        let res = solve(&ocp, SqpSettings::default(), true);
        check(name, &ocp, &res);
    }
}

#[test]
fn via_points_and_soft_terminal() {
    let mut p = preset("seed").unwrap();
    p.via_points.push(ViaPoint {
        time: 1.0,
        target: ViaTarget::EndEffector { x: 0.5, y: 1.2 },
    });
    p.via_points.push(ViaPoint {
        time: 0.5,
        target: ViaTarget::Joints { q: vec![0.5, 0.3] },
    });
    let ocp = p.discretise().unwrap();
    let res = solve(&ocp, SqpSettings::default(), true);
    check("seed + via-points", &ocp, &res);
    assert!(ocp.constraint_violation(&res.trajectory.xs) <= 1e-8);

    let mut p = preset("seed").unwrap();
    p.terminal = crate::problem::Terminal::Soft { weight: 1e3 };
    let ocp = p.discretise().unwrap();
    let res = solve(&ocp, SqpSettings::default(), false);
    let rep = kkt(&ocp, &res.trajectory);
    println!(
        "seed soft terminal: {:?} J {:.8} it {} stationarity {:.1e}",
        res.status, res.cost, res.iterations, rep.stationarity
    );
    assert_eq!(res.status, Status::Converged);
    assert!(rep.stationarity <= 1e-6);
}

/// The multi-start guesses (multistart.rs) track a random pose first and
/// miss the goal by up to radians. With Wächter & Biegler's cap θ_max =
/// 10⁴ max(1, θ₀) the first, Gauss–Newton step from 3 of seed's 12 (and 4
/// with the semi-implicit scheme) jumped to defects of ~300 rad/s and the
/// solve stalled there; with the default `violation_cap` all converge.
#[test]
fn converges_from_every_multistart_guess() {
    use crate::model::integrator::Integrator;
    use crate::solver::multistart::{start_guess, DEFAULT_AMPLITUDE};
    for name in ["seed", "swingup2"] {
        for integrator in [Integrator::Euler, Integrator::SemiImplicit] {
            let mut p = preset(name).unwrap();
            p.integrator = integrator;
            let ocp = p.discretise().unwrap();
            for k in 0..12 {
                let guess = start_guess(&ocp, k, DEFAULT_AMPLITUDE);
                let res = run(
                    Box::new(Sqp::new(&ocp, SqpSettings::default())),
                    &ocp,
                    &guess,
                    &mut crate::solver::Silent,
                );
                check(&format!("{name} {integrator:?} start {k}"), &ocp, &res);
            }
        }
    }
}

/// The monotone search (memory 0) stays available and still converges to
/// KKT points; its optima on seed and swingup2 are those of the default.
#[test]
fn monotone_search_converges_to_the_same_optima() {
    for name in ["seed", "swingup2"] {
        let ocp = preset(name).unwrap().discretise().unwrap();
        let monotone = SqpSettings {
            nonmonotone_memory: 0,
            ..SqpSettings::default()
        };
        let a = solve(&ocp, monotone, false);
        check(&format!("{name} monotone"), &ocp, &a);
        let b = solve(&ocp, SqpSettings::default(), false);
        check(name, &ocp, &b);
        assert!(
            (a.cost - b.cost).abs() <= 1e-8 * a.cost,
            "{name}: {} against {}",
            a.cost,
            b.cost
        );
    }
}

/// The reference is the largest remembered φ, never below φ(0), capped at
/// slack · J, and the ring keeps exactly the last `nonmonotone_memory`.
#[test]
fn nonmonotone_reference_is_the_largest_of_the_last_merits_capped_by_the_slack() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let settings = SqpSettings {
        nonmonotone_memory: 3,
        nonmonotone_slack: 0.1,
        ..SqpSettings::default()
    };
    let mut m = Sqp::new(&ocp, settings);
    m.cost = 100.0;
    assert_eq!(m.nonmonotone_allowance(50.0), 0.0);
    for phi in [60.0, 52.0, 51.0] {
        m.remember_merit(phi);
    }
    assert_eq!(m.nonmonotone_allowance(50.0), 10.0); // 60 − 50, at the cap
    m.remember_merit(40.0); // pushes 60 out: the ring holds 52, 51, 40
    assert_eq!(m.merit_history.len(), 3);
    assert_eq!(m.nonmonotone_allowance(50.0), 2.0);
    assert_eq!(m.nonmonotone_allowance(55.0), 0.0);
    let capacity = m.merit_history.capacity();
    for k in 0..10 {
        m.remember_merit(f64::from(k));
    }
    assert_eq!(m.merit_history.capacity(), capacity, "the ring reallocated");
    assert_eq!(m.nonmonotone_allowance(5.0), 4.0); // holds 7, 8, 9
    let mut off = Sqp::new(
        &ocp,
        SqpSettings {
            nonmonotone_memory: 0,
            ..settings
        },
    );
    off.cost = 100.0;
    off.remember_merit(1e9);
    assert_eq!(off.nonmonotone_allowance(0.0), 0.0);
}
