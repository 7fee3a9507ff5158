//! Warm starts: a solve started from an answer (its controls, for the SQP
//! its states too, and the multipliers of every solver that keeps them,
//! the path rows' included) instead of the PD guess.

use spacetime::presets::preset;
use spacetime::solver::kkt::kkt;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{solve, solve_warm, Settings, Silent, SolverKind, Status};

const PRESETS: [&str; 4] = ["seed", "swingup2", "chain5", "seed_limited"];

/// From its own optimum every solver stops within two iterations at the same
/// J. An answer that converged at the merit's rounding floor (iLQR on
/// swingup2 and chain5) sits above the measure's tolerance by definition,
/// and that exit needs steps that fail to lower the merit, so it is held to
/// a tenth of its cold iterations instead.
#[test]
fn a_warm_start_from_an_optimum_stops_at_once() {
    let settings = Settings::default();
    for name in PRESETS.into_iter().chain(["arm_obstacle"]) {
        let ocp = preset(name).unwrap().discretise().unwrap();
        for kind in SolverKind::ALL {
            let cold = solve(kind, &ocp, &pd_guess(&ocp, ocp.pd), &settings, &mut Silent);
            assert!(
                cold.status.is_converged(),
                "{name}/{kind:?}: {:?}",
                cold.status
            );
            let warm = solve_warm(
                kind,
                &ocp,
                &cold.trajectory,
                cold.multipliers.clone(),
                &settings,
                &mut Silent,
            );
            eprintln!(
                "{name}/{}: cold {} iterations ({}), J {:.10}; warm {} iterations ({}), J {:.10}",
                kind.name(),
                cold.iterations,
                cold.status.name(),
                cold.cost,
                warm.iterations,
                warm.status.name(),
                warm.cost
            );
            assert!(
                warm.status.is_converged(),
                "{name}/{kind:?} warm: {:?}",
                warm.status
            );
            let bound = match cold.status {
                Status::Converged => 2,
                _ => cold.iterations / 10,
            };
            assert!(
                warm.iterations <= bound,
                "{name}/{kind:?}: {} iterations from its own optimum (bound {bound})",
                warm.iterations
            );
            assert!(
                (warm.cost - cold.cost).abs() <= 1e-8 * cold.cost,
                "{name}/{kind:?}: J {} from the optimum {}",
                warm.cost,
                cold.cost
            );
        }
    }
}

/// After a 5° move of the goal's first joint angle, DDP and the SQP
/// warm-started from the old answer need at most half the iterations of the
/// PD start; every solver still converges. (iLQR, which converges linearly,
/// and the adjoint method, whose old multipliers belong to the old goal, do
/// not always gain: docs/solvers.md lists the figures.)
#[test]
fn after_a_five_degree_goal_move_a_warm_start_halves_the_iterations() {
    let settings = Settings::default();
    for name in PRESETS {
        let problem = preset(name).unwrap();
        let ocp = problem.discretise().unwrap();
        let mut moved = problem.clone();
        moved.goal[0] += 5f64.to_radians();
        let moved = moved.discretise().unwrap();
        for kind in SolverKind::ALL {
            let answer = solve(kind, &ocp, &pd_guess(&ocp, ocp.pd), &settings, &mut Silent);
            let cold = solve(
                kind,
                &moved,
                &pd_guess(&moved, moved.pd),
                &settings,
                &mut Silent,
            );
            let warm = solve_warm(
                kind,
                &moved,
                &answer.trajectory,
                answer.multipliers.clone(),
                &settings,
                &mut Silent,
            );
            eprintln!(
                "{name}/{}: moved goal, PD start {} iterations ({}, J {:.4}), warm start {} iterations ({}, J {:.4})",
                kind.name(),
                cold.iterations,
                cold.status.name(),
                cold.cost,
                warm.iterations,
                warm.status.name(),
                warm.cost
            );
            assert!(
                warm.status.is_converged(),
                "{name}/{kind:?} warm: {:?}",
                warm.status
            );
            if matches!(kind, SolverKind::Ddp | SolverKind::Sqp) {
                assert!(
                    2 * warm.iterations <= cold.iterations,
                    "{name}/{kind:?}: warm {} against PD start {}",
                    warm.iterations,
                    cold.iterations
                );
            }
        }
    }
}

/// Multipliers that do not fit the problem end the solve before its first
/// iteration, naming what is wrong.
#[test]
fn warm_start_multipliers_of_the_wrong_size_are_refused() {
    let settings = Settings::default();
    let seed = preset("seed").unwrap().discretise().unwrap();
    let answer = solve(
        SolverKind::Sqp,
        &seed,
        &pd_guess(&seed, seed.pd),
        &settings,
        &mut Silent,
    );
    let mut m = answer.multipliers.clone().unwrap();
    m.constraints.pop();
    let r = solve_warm(
        SolverKind::Sqp,
        &seed,
        &answer.trajectory,
        Some(m),
        &settings,
        &mut Silent,
    );
    match &r.status {
        Status::Diverged(why) => assert!(why.contains("multipliers.constraints"), "{why}"),
        s => panic!("{s:?}"),
    }
    let mut m = answer.multipliers.clone().unwrap();
    m.costates[3] = f64::NAN;
    let r = solve_warm(
        SolverKind::Ddp,
        &seed,
        &answer.trajectory,
        Some(m),
        &settings,
        &mut Silent,
    );
    match &r.status {
        Status::Diverged(why) => assert!(why.contains("multipliers.costates[3]"), "{why}"),
        s => panic!("{s:?}"),
    }
}

/// DDP and iLQR on a character: started from the SQP's answer (its
/// controls, states and multipliers, the contact-force rows' included) they
/// converge at the SQP's J (to 1e-8 relative), with every residual within
/// 1e-8 and the independent check's stationarity within 1e-6 on their own
/// trajectories. From the keyframed sketch, whose controls do not
/// reproduce its states, both end at once, `stalled`, and say why.
#[test]
fn ddp_and_ilqr_refine_a_characters_answer_and_refuse_its_sketch() {
    let settings = Settings::default();
    for name in ["luxo_hop", "luxo_hurdle", "hopper", "biped_step"] {
        let ocp = preset(name).unwrap().discretise().unwrap();
        let sketch = pd_guess(&ocp, ocp.pd);
        let sqp = solve(SolverKind::Sqp, &ocp, &sketch, &settings, &mut Silent);
        assert!(sqp.status.is_converged(), "{name}: {:?}", sqp.status);
        for kind in [SolverKind::Ddp, SolverKind::Ilqr] {
            let cold = solve(kind, &ocp, &sketch, &settings, &mut Silent);
            match &cold.status {
                Status::Stalled(why) => assert!(why.contains("meets the dynamics"), "{why}"),
                other => panic!("{name}/{kind:?} from the sketch: {other:?}"),
            }
            assert_eq!(cold.iterations, 0);
            let r = solve_warm(
                kind,
                &ocp,
                &sqp.trajectory,
                sqp.multipliers.clone(),
                &settings,
                &mut Silent,
            );
            let (xs, us) = (&r.trajectory.xs, &r.trajectory.us);
            let rep = kkt(&ocp, &r.trajectory);
            eprintln!(
                "{name}/{}: {} in {} iterations, J {:.10} (SQP {:.10}), violation {:.1e}, \
                 stationarity {:.1e}",
                kind.name(),
                r.status.name(),
                r.iterations,
                r.cost,
                sqp.cost,
                r.violation,
                rep.stationarity
            );
            assert!(
                (r.cost - sqp.cost).abs() <= 1e-8 * sqp.cost,
                "{name}/{kind:?}"
            );
            assert!(ocp.constraint_violation(xs) <= 1e-8, "{name}/{kind:?}");
            assert!(ocp.inequality_violation(xs, us) <= 1e-8, "{name}/{kind:?}");
            assert!(rep.violation <= 1e-8, "{name}/{kind:?}: {rep:?}");
            assert!(r.status.is_converged(), "{name}/{kind:?}: {:?}", r.status);
            assert!(
                rep.stationarity <= 1e-6,
                "{name}/{kind:?}: {}",
                rep.stationarity
            );
        }
    }
}
