//! Cross-cutting: every solver on every preset, from the PD guess, on the
//! same discretised problem. Each must converge and its answer must pass the
//! solver-independent KKT check (`kkt::kkt`: multipliers by least squares
//! from (x, u) alone); answers whose J differ are reported as distinct
//! optima, each verified on its own. A feasible trajectory that is not
//! optimal must fail the same check by orders of magnitude.

use spacetime::diff::plant::jacobian;
use spacetime::presets::preset;
use spacetime::problem::Ocp;
use spacetime::solver::kkt::kkt;
use spacetime::solver::multistart::multistart;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::sqp::riccati::{ConRows, LqProblem, Riccati};
use spacetime::solver::sqp::SqpSettings;
use spacetime::solver::{solve, Settings, Silent, SolveResult, SolverKind, Status, Trajectory};

/// The relative residual (to max |2Ru|) below which an answer passes: the
/// solvers stop at 1e-8 (SQP 1e-6, adjoint 1e-7) in their own measures,
/// which differ from this one by the conditioning of their variables.
const STATIONARITY: f64 = 1e-6;

fn run(ocp: &Ocp, kind: SolverKind) -> SolveResult {
    let guess = pd_guess(ocp, ocp.pd);
    solve(kind, ocp, &guess, &Settings::default(), &mut Silent)
}

fn check_preset(task: &str) -> Vec<SolveResult> {
    check(task, &preset(task).unwrap().discretise().unwrap())
}

/// Every solver on `ocp` converges to a point that passes the check; the
/// answers, in `SolverKind::ALL`'s order.
fn check(task: &str, ocp: &Ocp) -> Vec<SolveResult> {
    let results: Vec<SolveResult> = SolverKind::ALL.iter().map(|&k| run(ocp, k)).collect();
    for r in &results {
        // Every solver's default terminal tolerance.
        let tol = 1e-8;
        let rep = kkt(ocp, &r.trajectory);
        println!(
            "{task:<13} {:<8} {:<10} J = {:.10e}  iterations {:>5}  terminal error {:.2e}  \
             KKT: u {:.2e} x {:.2e} (abs) / |2Ru| {:.3e} = {:.2e}, violation {:.2e}  {:.1} ms",
            r.solver,
            r.status.name(),
            r.cost,
            r.iterations,
            r.terminal_error,
            rep.u_residual,
            rep.x_residual,
            rep.effort_scale,
            rep.stationarity,
            rep.violation,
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
        assert!(
            rep.violation <= 1e-8,
            "{task}/{}: {}",
            r.solver,
            rep.violation
        );
        assert!(
            rep.stationarity <= STATIONARITY,
            "{task}/{}: stationarity {:e}",
            r.solver,
            rep.stationarity
        );
    }
    let mut optima: Vec<(f64, Vec<&str>)> = Vec::new();
    for r in &results {
        match optima
            .iter_mut()
            .find(|(j, _)| (j - r.cost).abs() <= 1e-5 * j.abs().max(r.cost.abs()))
        {
            Some((_, who)) => who.push(&r.solver),
            None => optima.push((r.cost, vec![&r.solver])),
        }
    }
    for (j, who) in &optima {
        println!("{task}: optimum J = {j:.10e} found by {}", who.join(", "));
    }
    if optima.len() > 1 {
        println!("{task}: {} distinct verified optima", optima.len());
    }
    results
}

/// Minimum-norm feasibility restoration: the SQP's QP with the cost's
/// gradient and state curvature removed (H = diag(0, I), g = 0), so that its
/// step is the smallest δu (with the δx it implies) meeting the linearised
/// dynamics and, through the SQP's default augmented term (ρ = `qp_penalty`),
/// the constraints; repeated to the rounding floor. States and
/// controls move together (multiple shooting), so nothing is rolled out open
/// loop.
fn restore_feasibility(ocp: &Ocp, traj: &mut Trajectory) {
    let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
    let mut offset = 0;
    let cons: Vec<ConRows> = ocp
        .constraints
        .iter()
        .map(|c| {
            let r = ConRows {
                step: c.step,
                offset,
                dim: c.dim(),
            };
            offset += c.dim();
            r
        })
        .collect();
    let mut lq = LqProblem::new(n, nx, nu, cons);
    let rho = SqpSettings::default().qp_penalty;
    lq.exact_constraints = false;
    // Controls at a torque limit stay there (δu = 0), so the box holds.
    if let Some(lim) = &ocp.umax {
        for (k, u) in traj.us.iter().enumerate() {
            lq.fixed[k] = u.abs() >= lim[k % nu] * (1.0 - 1e-12);
        }
    }
    for h in &mut lq.h {
        for i in nx..nx + nu {
            h[(i, i)] = 1.0;
        }
    }
    let mut ric = Riccati::new(&lq);
    let mut next = vec![0.0; nx];
    // A control the step pushes past its limit is clamped and held there,
    // and the restoration runs again (an active set on the box).
    for _ in 0..10 {
        for _ in 0..50 {
            let mut worst: f64 = 0.0;
            for t in 0..n {
                jacobian(
                    &ocp.model,
                    t,
                    traj.x(t),
                    traj.u(t),
                    &mut next,
                    &mut lq.a[t],
                    &mut lq.b[t],
                );
                let d = &mut lq.d[t * nx..(t + 1) * nx];
                for ((d, a), b) in d.iter_mut().zip(&next).zip(traj.x(t + 1)) {
                    *d = a - b;
                    worst = worst.max(d.abs());
                }
            }
            for (j, c) in ocp.constraints.iter().enumerate() {
                let r = lq.cons[j];
                let x = traj.x(c.step);
                c.eval(&ocp.model, x, &mut lq.c_val[r.offset..r.offset + r.dim]);
                c.jacobian(&ocp.model, x, &mut lq.c_jac[j]);
                for v in &lq.c_val[r.offset..r.offset + r.dim] {
                    worst = worst.max(v.abs());
                }
            }
            if worst <= 1e-13 {
                break;
            }
            ric.solve(&lq, rho, 0.0)
                .expect("the restoration QP is convex");
            for (x, d) in traj.xs.iter_mut().zip(&ric.dx) {
                *x += d;
            }
            for (u, d) in traj.us.iter_mut().zip(&ric.du) {
                *u += d;
            }
        }
        let Some(lim) = &ocp.umax else { return };
        let mut clamped = false;
        for (k, u) in traj.us.iter_mut().enumerate() {
            let l = lim[k % nu];
            if u.abs() > l {
                *u = u.clamp(-l, l);
                lq.fixed[k] = true;
                clamped = true;
            }
        }
        if !clamped {
            return;
        }
    }
}

/// The check separates: each preset's SQP optimum passes it; the same
/// trajectory with u moved along a smooth direction (a half-sine in time on
/// every joint, 1 % of max |u|) and restored to feasibility fails it by
/// orders of magnitude, on chain5 too.
#[test]
fn a_feasible_non_optimal_trajectory_fails_the_check() {
    for task in ["seed", "swingup2", "chain5", "seed_limited"] {
        let ocp = preset(task).unwrap().discretise().unwrap();
        let r = run(&ocp, SolverKind::Sqp);
        assert_eq!(r.status, Status::Converged, "{task}");
        let good = kkt(&ocp, &r.trajectory);
        let mut traj = r.trajectory.clone();
        let (nu, n) = (ocp.nu(), ocp.steps);
        let size = 0.01 * r.max_torque;
        for t in 0..n {
            let s = (std::f64::consts::PI * (t as f64 + 0.5) / n as f64).sin();
            for i in 0..nu {
                traj.us[t * nu + i] += size * s * if i % 2 == 0 { 1.0 } else { -1.0 };
            }
        }
        // Keep the torque limits: clamped, the perturbed controls stay in the box.
        ocp.project_controls(&mut traj.us);
        restore_feasibility(&ocp, &mut traj);
        let bad = kkt(&ocp, &traj);
        let dj = ocp.cost(&traj.xs, &traj.us) - r.cost;
        println!(
            "{task:<13} optimum: stationarity {:.2e} violation {:.2e}; perturbed (ΔJ = {dj:.3e}): \
             stationarity {:.2e} violation {:.2e}",
            good.stationarity, good.violation, bad.stationarity, bad.violation
        );
        assert!(good.stationarity <= STATIONARITY, "{task}: {good:?}");
        assert!(
            bad.violation <= 1e-8,
            "{task}: restoration left {}",
            bad.violation
        );
        assert!(
            bad.stationarity >= 1e3 * good.stationarity.max(1e-9)
                && bad.stationarity > STATIONARITY,
            "{task}: perturbed {} vs optimum {}",
            bad.stationarity,
            good.stationarity
        );
    }
}

#[test]
fn seed() {
    check_preset("seed");
}

/// seed with the final velocities left free (`free_terminal` = [2, 3]):
/// every solver reaches the goal angles and passes the check, whose
/// transversality rows λ_N,i = 0 on the free components are what the
/// answer's costates must meet; the arm then does not stop at T, since
/// stopping costs effort. The optimum of seed itself (at rest at T) is
/// feasible here but fails the same check.
#[test]
fn seed_with_free_final_velocities() {
    let mut p = preset("seed").unwrap();
    p.free_terminal = vec![3, 2];
    let ocp = p.discretise().unwrap();
    assert_eq!(ocp.free_terminal, [2, 3]);
    let results = check("seed/free q̇_N", &ocp);
    let nx = ocp.nx();
    for r in &results {
        let xn = &r.trajectory.xs[ocp.steps * nx..];
        assert!(
            xn[2].hypot(xn[3]) > 0.1,
            "{}: q̇_N = {:?}, the free velocities unused",
            r.solver,
            &xn[2..]
        );
    }
    let full = run(
        &preset("seed").unwrap().discretise().unwrap(),
        SolverKind::Sqp,
    );
    assert_eq!(full.status, Status::Converged);
    let rep = kkt(&ocp, &full.trajectory);
    assert!(
        rep.violation <= 1e-8,
        "seed's optimum is feasible here: {}",
        rep.violation
    );
    assert!(
        rep.stationarity > 1e-2,
        "seed's optimum passes the free-velocity check: {:e}",
        rep.stationarity
    );
}

/// seed around a disc its own optimum passes through: every solver keeps
/// each link 2 cm clear at every step, touching the margin where the path
/// bends round the disc, and passes the check with non-negative path
/// multipliers. The detour costs effort, and seed's optimum, feasible for
/// the dynamics and the goal, enters the disc; the detour's answer, feasible
/// for seed, fails seed's check, where nothing holds it off the disc.
#[test]
fn arm_obstacle() {
    let ocp = preset("arm_obstacle").unwrap().discretise().unwrap();
    let results = check_preset("arm_obstacle");
    let free = preset("seed").unwrap().discretise().unwrap();
    let seed = run(&free, SolverKind::Sqp);
    assert_eq!(seed.status, Status::Converged);
    let entered = ocp.path_violation(&seed.trajectory.xs);
    assert!(entered > 0.05, "seed's optimum keeps clear: {entered}");
    let (nx, p) = (ocp.nx(), ocp.path_rows());
    for r in &results {
        assert!(
            r.cost > seed.cost,
            "{}: J {} ≤ seed's {}",
            r.solver,
            r.cost,
            seed.cost
        );
        let mut closest = f64::INFINITY;
        let mut g = vec![0.0; p];
        for t in 1..=ocp.steps {
            ocp.path_eval(t, &r.trajectory.xs[t * nx..(t + 1) * nx], &mut g);
            closest = g.iter().fold(closest, |a, &b| a.min(b));
        }
        assert!(
            closest.abs() <= 1e-8,
            "{}: closest approach {closest:e}",
            r.solver
        );
        let rep = kkt(&ocp, &r.trajectory);
        let mu = &rep.multipliers.path;
        assert!(
            mu.iter().any(|&m| m > 1.0),
            "{}: no path multiplier",
            r.solver
        );
        let worst = mu.iter().fold(0.0f64, |a, &b| a.min(b));
        assert!(
            worst >= -1e-6 * rep.effort_scale,
            "{}: μ = {worst:e}",
            r.solver
        );
        let against_seed = kkt(&free, &r.trajectory);
        assert!(against_seed.violation <= 1e-8, "{}", r.solver);
        assert!(
            against_seed.stationarity > 1e-2,
            "{}: the detour passes seed's check: {:e}",
            r.solver,
            against_seed.stationarity
        );
    }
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

/// With K = 32 starts, multi-start with DDP (its default solver, chosen by
/// measurement: docs/solvers.md) reaches the lowest optima known for seed and
/// seed_limited, far below the PD-started ones, and each best answer passes
/// the independent check.
#[test]
fn multistart_reaches_the_lowest_known_optima() {
    for (task, lowest) in [("seed", 8615.7287), ("seed_limited", 8642.3722)] {
        let ocp = preset(task).unwrap().discretise().unwrap();
        let base = run(&ocp, SolverKind::Ddp);
        assert_eq!(base.status, Status::Converged);
        let ms = multistart(&ocp, SolverKind::Ddp, &Settings::default(), 32).unwrap();
        let r = &ms.results[ms.best.expect("some start converged")];
        let rep = kkt(&ocp, &r.trajectory);
        println!(
            "{task}: PD start J = {:.4}, best of 32 J = {:.7} (stationarity {:.1e})",
            base.cost, r.cost, rep.stationarity
        );
        assert!(r.terminal_error <= 1e-8);
        assert!(rep.stationarity <= STATIONARITY, "{task}: {rep:?}");
        assert!(
            r.cost <= lowest * (1.0 + 1e-8),
            "{task}: best {} above {lowest}",
            r.cost
        );
        assert!(r.cost < base.cost * (1.0 - 1e-6));
    }
}
