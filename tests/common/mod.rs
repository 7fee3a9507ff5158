//! Helpers shared by the character tests.

use spacetime::problem::Ocp;
use spacetime::solver::kkt::kkt;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{solve, Settings, Silent, SolveResult, SolverKind, Status};

/// max over t of |F_t(x_t, u_t) − x_{t+1}|, by the model's own step.
pub fn max_defect(ocp: &Ocp, xs: &[f64], us: &[f64]) -> f64 {
    let (nx, nu) = (ocp.nx(), ocp.nu());
    let mut next = vec![0.0; nx];
    let mut worst: f64 = 0.0;
    for t in 0..ocp.steps {
        ocp.model.step(
            t,
            &xs[t * nx..(t + 1) * nx],
            &us[t * nu..(t + 1) * nu],
            &mut next,
        );
        for (a, b) in next.iter().zip(&xs[(t + 1) * nx..(t + 2) * nx]) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

/// `ocp` solved by the SQP from its keyframe guess, checked to converge
/// with every residual within 1e-8 (dynamics defects, terminal error, the
/// touchdown, via-point and terminal rows, and the inequalities: ground,
/// obstacle and contact-force rows) and the independent check within its
/// tolerances; `name` labels the messages and the printed figures.
pub fn solve_checked(name: &str, ocp: &Ocp) -> SolveResult {
    let r = solve(
        SolverKind::Sqp,
        ocp,
        &pd_guess(ocp, ocp.pd),
        &Settings::default(),
        &mut Silent,
    );
    assert_eq!(r.status, Status::Converged, "{name}: {:?}", r.status);
    let (xs, us) = (&r.trajectory.xs, &r.trajectory.us);
    let defect = max_defect(ocp, xs, us);
    let terminal = ocp.terminal_error(xs);
    let equality = ocp.constraint_violation(xs);
    let inequality = ocp.inequality_violation(xs, us);
    for (what, v) in [
        ("dynamics defect", defect),
        ("terminal", terminal),
        ("touchdown, via-point and terminal rows", equality),
        ("ground, obstacle and contact-force rows", inequality),
    ] {
        assert!(v <= 1e-8, "{name}: {what} {v:e}");
    }
    let rep = kkt(ocp, &r.trajectory);
    eprintln!(
        "{name} sqp: J {:.6} in {} iterations; defect {defect:.1e}, terminal {terminal:.1e}, equality rows {equality:.1e}, inequalities {inequality:.1e}; check: stationarity {:.1e}, violation {:.1e}",
        r.cost, r.iterations, rep.stationarity, rep.violation
    );
    assert!(
        rep.violation <= 1e-8,
        "{name}: check's violation {:e}",
        rep.violation
    );
    assert!(
        rep.stationarity <= 1e-6,
        "{name}: stationarity {:e}",
        rep.stationarity
    );
    r
}
