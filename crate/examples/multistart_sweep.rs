//! Solves each task from the first K multi-start guesses (solver/multistart.rs)
//! with both Euler schemes and prints, per task and scheme, how many
//! converged, their iterations and time, and each start's iterations/J (`!`
//! marks a start that did not converge; its status goes to stderr): a
//! globalisation setting is judged on these starts, not only on the
//! presets' own PD guesses.
//!
//! ```text
//! cargo run --release --example multistart_sweep -- seed,swingup2,seed_limited,chain5 12 sqp '{"sqp":{"violation_cap":1e4}}'
//! ```
//!
//! Arguments: tasks (comma-separated), K, solver (default sqp), settings as
//! JSON (default: the defaults).

use spacetime::model::integrator::Integrator;
use spacetime::presets::preset;
use spacetime::solver::multistart::{start_guess, DEFAULT_AMPLITUDE};
use spacetime::solver::{solve, Settings, Silent, SolverKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: multistart_sweep TASKS K [SOLVER] [SETTINGS_JSON]".into());
    }
    let k: usize = args[2].parse()?;
    let kind: SolverKind = args.get(3).map_or(Ok(SolverKind::Sqp), |s| s.parse())?;
    let settings: Settings = match args.get(4) {
        Some(json) => Settings::from_json(json)?,
        None => Settings::default(),
    };
    for task in args[1].split(',') {
        for integrator in [Integrator::Euler, Integrator::SemiImplicit] {
            let mut p = preset(task)?;
            p.integrator = integrator;
            let ocp = p.discretise()?;
            let (mut converged, mut iterations, mut ms) = (0, 0, 0.0);
            let mut starts = String::new();
            for i in 0..k {
                let guess = start_guess(&ocp, i, DEFAULT_AMPLITUDE);
                let r = solve(kind, &ocp, &guess, &settings, &mut Silent);
                let ok = r.status.is_converged();
                converged += usize::from(ok);
                iterations += r.iterations;
                ms += r.solve_ms;
                let mark = if ok { "" } else { "!" };
                if !ok {
                    eprintln!("{task} {integrator:?} start {i}: {:?}", r.status);
                }
                starts += &format!(" {mark}{}/{:.0}", r.iterations, r.cost);
            }
            println!(
                "{task} {integrator:?}: converged {converged}/{k}, {iterations} iterations, \
                 {ms:.0} ms |{starts}"
            );
        }
    }
    Ok(())
}
