//! Cross-cutting: every solver on every preset, from the PD guess, on the same
//! discretised problem. Each must converge; the results must satisfy the
//! solver-independent KKT check; and their J must agree within 1e-5
//! relative, or both answers must be verified, distinct local optima.

use spacetime::presets::preset;
use spacetime::problem::Ocp;
use spacetime::solver::kkt::{certificate, kkt};
use spacetime::solver::multistart::multistart;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{solve, Settings, Silent, SolveResult, SolverKind, Status};

fn run(ocp: &Ocp, kind: SolverKind) -> SolveResult {
    let guess = pd_guess(ocp, ocp.pd);
    solve(kind, ocp, &guess, &Settings::default(), &mut Silent)
}

/// Largest difference between two control sequences, relative to their size.
fn control_gap(a: &SolveResult, b: &SolveResult) -> f64 {
    let d = a
        .trajectory
        .us
        .iter()
        .zip(&b.trajectory.us)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    d / a.max_torque.max(b.max_torque).max(1.0)
}

fn check_preset(task: &str) {
    let ocp = preset(task).unwrap().discretise().unwrap();
    let results: Vec<SolveResult> = SolverKind::ALL.iter().map(|&k| run(&ocp, k)).collect();
    for r in &results {
        let tol = if r.solver == "adjoint" { 1e-6 } else { 1e-8 };
        let rep = kkt(&ocp, &r.trajectory);
        println!(
            "{task:<13} {:<8} {:<10} J = {:.10e}  iterations {:>5}  terminal error {:.2e}  KKT stationarity {:.2e}  {:.1} ms",
            r.solver,
            r.status.name(),
            r.cost,
            r.iterations,
            r.terminal_error,
            rep.stationarity,
            r.solve_ms
        );
        // DDP and iLQR may stop at their merit's rounding floor, with the
        // measure within `acceptable_tolerance`; every other end fails.
        let at_floor_allowed = matches!(r.solver.as_str(), "ddp" | "ilqr");
        assert!(
            r.status == Status::Converged
                || at_floor_allowed && matches!(r.status, Status::ConvergedAtFloor(_)),
            "{task}/{}: {:?}",
            r.solver,
            r.status
        );
        assert!(
            r.terminal_error <= tol,
            "{task}/{}: terminal error {}",
            r.solver,
            r.terminal_error
        );
        assert!(
            ocp.bound_violation(&r.trajectory.us) <= 1e-9,
            "{task}/{}",
            r.solver
        );
        let stat_tol = 1e-6;
        // The sweep-based check recovers costates by one backward pass from ν;
        // on chain5 (400 explicit-Euler steps of an unstable 5-link chain) that
        // pass amplifies rounding by ~1e14 and its residual is ~1 for every
        // solver (measured: 0.98 on SQP's solution), so there the stage-wise
        // certificate with the solver's own multipliers is the check.
        let sweep_meaningful = task != "chain5";
        if sweep_meaningful {
            assert!(
                rep.stationarity <= stat_tol,
                "{task}/{}: stationarity {:e}",
                r.solver,
                rep.stationarity
            );
        }
        match &r.multipliers {
            Some(m) => {
                let c = certificate(&ocp, &r.trajectory, m);
                println!(
                    "{task:<13} {:<8} certificate: u {:.2e}  x {:.2e}  violation {:.2e}",
                    r.solver, c.u_stationarity, c.x_stationarity, c.violation
                );
                assert!(
                    c.u_stationarity <= stat_tol && c.x_stationarity <= stat_tol,
                    "{task}/{}: {c:?}",
                    r.solver
                );
                assert!(c.violation <= 1e-6);
            }
            None => assert!(
                sweep_meaningful,
                "{task}/{}: no independent first-order check possible",
                r.solver
            ),
        }
    }
    for i in 0..results.len() {
        for j in i + 1..results.len() {
            let (a, b) = (&results[i], &results[j]);
            let rel = (a.cost - b.cost).abs() / a.cost.abs().max(b.cost.abs());
            if rel > 1e-5 {
                // Not the same optimum: both passed the KKT check above, so
                // they must be genuinely different motions, not one answer
                // solved loosely.
                let gap = control_gap(a, b);
                println!(
                    "{task}: {} and {} found different local optima (J {:.6e} vs {:.6e}, control gap {:.3})",
                    a.solver, b.solver, a.cost, b.cost, gap
                );
                assert!(
                    gap > 1e-2,
                    "{task}: {} vs {}: J differs by {rel:e} but controls nearly equal",
                    a.solver,
                    b.solver
                );
            }
        }
    }
}

#[test]
fn seed() {
    check_preset("seed");
}

#[test]
fn swingup2() {
    check_preset("swingup2");
}

#[test]
fn chain5() {
    check_preset("chain5");
}

#[test]
fn seed_limited() {
    check_preset("seed_limited");
}

#[test]
fn multistart_beats_the_pd_started_optimum_on_seed() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let base = run(&ocp, SolverKind::Ddp);
    assert_eq!(base.status, Status::Converged);
    let ms = multistart(&ocp, SolverKind::Ddp, &Settings::default(), 12).unwrap();
    let best = ms.best.expect("some start converged");
    let r = &ms.results[best];
    for (i, s) in ms.results.iter().enumerate() {
        println!("start {i:>2}: {:<16} J = {:.6e}", s.status.name(), s.cost);
    }
    assert!(r.terminal_error <= 1e-8);
    assert!(kkt(&ocp, &r.trajectory).stationarity <= 1e-6);
    assert!(
        r.cost < base.cost * (1.0 - 1e-6),
        "multistart best {} not below PD-started {}",
        r.cost,
        base.cost
    );
}
