use super::*;
use crate::presets::preset;
use crate::problem::{ViaPoint, ViaTarget};
use crate::solver::kkt::kkt;
use crate::solver::pd::pd_guess;
use crate::solver::{run, IterationReport, SolveResult, Status};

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
    run(Box::new(Sqp::new(ocp, settings)), ocp, &guess, &mut observer)
}

/// Converged, on the goal, in the box, and stationary by the independent check.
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
    assert!(rep.violation <= 1e-8, "{name}: kkt violation {}", rep.violation);
    assert!(ocp.bound_violation(&res.trajectory.us) <= 1e-9, "{name}");
    assert!(rep.stationarity <= 1e-6, "{name}: stationarity {}", rep.stationarity);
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
    println!("seed soft terminal: {:?} J {:.8} it {} stationarity {:.1e}", res.status, res.cost, res.iterations, rep.stationarity);
    assert_eq!(res.status, Status::Converged);
    assert!(rep.stationarity <= 1e-6);
}

#[test]
fn debug_gn() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let s = SqpSettings { exact_hessian: true, max_iterations: 200, ..Default::default() };
    let res = solve(&ocp, s, true);
    println!("{:?}", res.status);
}

#[test]
fn debug_newton() {
    let ocp = preset("seed").unwrap().discretise().unwrap();
    let s = SqpSettings { max_iterations: 150, ..Default::default() };
    let res = solve(&ocp, s, false);
    let mut m = Sqp::new(&ocp, s);
    m.start(&ocp, &res.trajectory).unwrap();
    for it in 0..12 {
        m.delta = 0.0;
        m.compute_direction(&ocp).unwrap();
        let du = m.du.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        m.set_trial(&ocp, 1.0);
        std::mem::swap(&mut m.traj, &mut m.trial);
        m.lam.copy_from_slice(&m.lam_qp);
        m.nu.copy_from_slice(&m.nu_qp);
        m.linearize(&ocp);
        println!("newton {it}: J {:.12e} viol {:.2e} kkt {:.2e} |du| {:.2e} delta {:.1e}", m.cost, m.violation, m.kkt, du, m.delta);
    }
}
