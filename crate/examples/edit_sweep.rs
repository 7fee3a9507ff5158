//! Solves a task under the edits a user makes on the page, each cold (from
//! the task's own initial guess) and warm (from the unedited task's answer
//! with its multipliers, as a drag that starts from the answer does), and
//! prints per edit both solves' status, iterations, J and time: how robust
//! a solver is to edits, judged on more than the presets themselves.
//!
//! ```text
//! cargo run --release --example edit_sweep -- luxo_hurdle sqp
//! ```
//!
//! Arguments: task, solver (default sqp), settings as JSON (default: the
//! defaults, with a time limit of 20 s per solve unless they set one).
//!
//! The edits, for any task that has the part they edit: the friction
//! coefficient × 0.5 and × 0.7; the goal's first coordinate (a character's
//! landing x, an arm's first joint) ± 0.1; each obstacle moved ± 5 cm in x
//! and made 1.2 and 1.5 times as tall (a box standing where it stands, a
//! disc by its radius); each boundary between two phases moved ± 5 steps.

use spacetime::model::obstacle::{Kind, Obstacle};
use spacetime::presets::preset;
use spacetime::problem::Problem;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{solve, solve_warm, Settings, Silent, SolveResult, SolverKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let task = args
        .get(1)
        .ok_or("usage: edit_sweep TASK [SOLVER] [SETTINGS_JSON]")?;
    let kind: SolverKind = args.get(2).map_or(Ok(SolverKind::Sqp), |s| s.parse())?;
    let mut settings: Settings = match args.get(3) {
        Some(json) => Settings::from_json(json)?,
        None => Settings::default(),
    };
    settings.time_limit_ms = settings.time_limit_ms.or(Some(20_000.0));
    let base = preset(task)?;
    let ocp = base.discretise()?;
    let answer = solve(kind, &ocp, &pd_guess(&ocp, ocp.pd), &settings, &mut Silent);
    println!("{task} itself: {}", line(&answer));
    let (mut cold_ok, mut warm_ok, mut count) = (0, 0, 0);
    for (name, p) in edits(&base) {
        let ocp = match p.discretise() {
            Ok(o) => o,
            Err(e) => {
                println!("{name:<24} refused: {e}");
                continue;
            }
        };
        let cold = solve(kind, &ocp, &pd_guess(&ocp, ocp.pd), &settings, &mut Silent);
        let warm = solve_warm(
            kind,
            &ocp,
            &answer.trajectory,
            answer.multipliers.clone(),
            &settings,
            &mut Silent,
        );
        count += 1;
        cold_ok += usize::from(cold.status.is_converged());
        warm_ok += usize::from(warm.status.is_converged());
        println!("{name:<24} cold {:<44} warm {}", line(&cold), line(&warm));
    }
    println!("converged: cold {cold_ok}/{count}, warm {warm_ok}/{count}");
    Ok(())
}

/// status, iterations, J and milliseconds of one solve.
fn line(r: &SolveResult) -> String {
    let status = r.status.name();
    format!(
        "{status} {} J={:.3} {:.0} ms",
        r.iterations, r.cost, r.solve_ms
    )
}

/// The edited problems, named.
fn edits(base: &Problem) -> Vec<(String, Problem)> {
    let mut out = Vec::new();
    let mut edit = |name: String, f: &dyn Fn(&mut Problem)| {
        let mut p = base.clone();
        f(&mut p);
        out.push((name, p));
    };
    if base.tree.is_some() {
        for k in [0.5, 0.7] {
            edit(format!("friction x {k}"), &|p| p.friction *= k);
        }
    }
    for d in [-0.1, 0.1] {
        edit(format!("goal[0] {d:+}"), &|p| p.goal[0] += d);
    }
    for i in 0..base.obstacles.len() {
        for d in [-0.05, 0.05] {
            edit(format!("obstacle {i} x {d:+}"), &|p| {
                p.obstacles[i].centre[0] += d
            });
        }
        for k in [1.2, 1.5] {
            edit(format!("obstacle {i} height x {k}"), &|p| {
                taller(&mut p.obstacles[i], k)
            });
        }
    }
    for b in 0..base.phases.len().saturating_sub(1) {
        for d in [-5i64, 5] {
            let (first, next) = (
                base.phases[b].steps as i64 + d,
                base.phases[b + 1].steps as i64 - d,
            );
            if first >= 1 && next >= 1 {
                edit(format!("phase boundary {b} {d:+}"), &|p| {
                    p.phases[b].steps = first as usize;
                    p.phases[b + 1].steps = next as usize;
                });
            }
        }
    }
    out
}

/// `k` times as tall: a box keeps its bottom where it is, a disc its centre.
fn taller(o: &mut Obstacle, k: f64) {
    match o.kind {
        Kind::Box => {
            let h = o.size[1];
            o.centre[1] += (k - 1.0) * h;
            o.size[1] = k * h;
        }
        Kind::Circle => o.size[0] *= k,
    }
}
