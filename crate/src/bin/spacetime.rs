//! Command line: simulate the PD guess or solve a task with any solver.
//!
//! ```text
//! spacetime simulate --task seed [--integrator rk4] [--json]
//! spacetime solve --task seed --solver ddp [--json] [--out traj.csv] [--multistart 8]
//!                 [--settings JSON] [--time-limit-ms MS]
//! spacetime presets
//! ```

#[cfg(not(target_arch = "wasm32"))]
mod cli {
    /// `println!` that ends the process quietly (status 0, as ripgrep does)
    /// once stdout is closed, e.g. by `spacetime solve … | head`, where
    /// `println!` panics; any other write error is reported and fails.
    macro_rules! out {
        ($($arg:tt)*) => {{
            use std::io::Write as _;
            if let Err(e) = writeln!(std::io::stdout().lock(), $($arg)*) {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    std::process::exit(0);
                }
                eprintln!("error: cannot write to stdout: {e}");
                std::process::exit(1);
            }
        }};
    }

    use clap::{Parser, Subcommand};
    use serde_json::json;
    use spacetime::export;
    use spacetime::presets::{catalogue, preset, PRESETS};
    use spacetime::problem::{Ocp, Problem};
    use spacetime::solver::multistart::multistart;
    use spacetime::solver::pd::{check_guess, pd_guess};
    use spacetime::solver::{solve, IterationReport, Settings, SolveResult, SolverKind, Status};
    use std::path::{Path, PathBuf};
    use std::process::ExitCode;

    #[derive(Parser)]
    #[command(
        name = "spacetime",
        version,
        about = "Minimum-effort motion of a planar arm"
    )]
    struct Cli {
        #[command(subcommand)]
        command: Command,
    }

    #[derive(clap::Args)]
    struct ProblemArgs {
        /// Task preset (see `spacetime presets`).
        #[arg(long, default_value = "seed")]
        task: String,
        /// A problem as JSON (the serde form of `Problem`); overrides --task.
        #[arg(long)]
        problem: Option<std::path::PathBuf>,
        /// Integrator: euler, semi-implicit or rk4 (default: the task's, euler).
        #[arg(long)]
        integrator: Option<String>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    }

    #[derive(Subcommand)]
    enum Command {
        /// Roll out the PD initial guess and print terminal error and J.
        Simulate {
            #[command(flatten)]
            p: ProblemArgs,
        },
        /// Solve a task: per-iteration table, then the result.
        Solve {
            #[command(flatten)]
            p: ProblemArgs,
            /// ddp, ilqr, adjoint, sqp, or all.
            #[arg(long, default_value = "ddp")]
            solver: String,
            /// Write the trajectory (t, q, q̇, u) to FILE: .csv or .json (any
            /// case); with --solver all, one file per solver, FILE.ddp.json, ….
            #[arg(long)]
            out: Option<std::path::PathBuf>,
            /// Solve from K perturbed initial guesses (in parallel) and keep the best.
            #[arg(long)]
            multistart: Option<usize>,
            /// Solver settings as JSON (the serde form of `Settings`).
            #[arg(long)]
            settings: Option<String>,
            /// Wall-clock limit of each solve, ms (overrides the settings'
            /// `time_limit_ms`); past it the solve ends as `time-limit`.
            #[arg(long)]
            time_limit_ms: Option<f64>,
        },
        /// List the task presets (with --json: each with its full problem).
        Presets {
            #[arg(long)]
            json: bool,
        },
    }

    fn load(p: &ProblemArgs) -> Result<(String, Problem, Ocp), String> {
        let (name, mut problem) = match &p.problem {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                let prob =
                    Problem::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
                (path.display().to_string(), prob)
            }
            None => (p.task.clone(), preset(&p.task).map_err(|e| e.to_string())?),
        };
        if let Some(i) = &p.integrator {
            problem.integrator = i
                .parse()
                .map_err(|e: spacetime::error::ProblemError| e.to_string())?;
        }
        let ocp = problem.discretise().map_err(|e| e.to_string())?;
        Ok((name, problem, ocp))
    }

    /// Terminal error when the solver's controls are re-simulated open loop
    /// from x₀: on ill-conditioned problems (chain5, explicit Euler) rounding
    /// is amplified along the horizon, so this can be far larger than the
    /// error of the solver's own trajectory.
    fn open_loop_error(ocp: &Ocp, r: &SolveResult) -> f64 {
        let mut t = r.trajectory.clone();
        t.rollout(ocp);
        ocp.terminal_error(&t.xs)
    }

    /// The result's [`Summary`](spacetime::solver::Summary) with what only
    /// the CLI knows: the task, the integrator, the open-loop error and the
    /// iteration rate.
    fn summary(task: &str, ocp: &Ocp, r: &SolveResult) -> serde_json::Value {
        let mut v = serde_json::to_value(&r.summary).expect("a summary is plain data");
        let extra = json!({
            "task": task,
            "integrator": ocp.model.integrator.name(),
            "open_loop_terminal_error": open_loop_error(ocp, r),
            "iterations_per_s": if r.solve_ms > 0.0 { r.iterations as f64 / (r.solve_ms * 1e-3) } else { 0.0 },
        });
        if let (Some(v), serde_json::Value::Object(extra)) = (v.as_object_mut(), extra) {
            v.extend(extra);
        }
        v
    }

    fn print_row(r: &IterationReport) {
        out!(
            "{:>5} {:>14.6e} {:>11.3e} {:>11.3e} {:>8.4} {:>10.2e} {:>10.2}",
            r.iteration,
            r.cost,
            r.violation,
            r.kkt,
            r.step,
            r.regularization,
            r.elapsed_ms
        );
    }

    /// Whether `--out` names a CSV (else JSON) file, by its extension in
    /// any case; other extensions are refused before anything is solved.
    fn is_csv(path: &Path) -> Result<bool, String> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
        {
            Some(e) if e == "csv" => Ok(true),
            Some(e) if e == "json" => Ok(false),
            _ => Err(format!(
                "--out {}: use a .csv or .json file",
                path.display()
            )),
        }
    }

    /// Where one solver's trajectory goes: `--out` itself for one solver,
    /// `f.ddp.json`, `f.sqp.json`, … for `--solver all`.
    fn out_path(path: &Path, solver: &str, several: bool) -> PathBuf {
        if !several {
            return path.to_path_buf();
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("json");
        path.with_file_name(format!("{stem}.{solver}.{ext}"))
    }

    fn write_out(path: &Path, r: &SolveResult, dt: f64) -> Result<(), String> {
        let text = if is_csv(path)? {
            export::csv(&r.trajectory, dt)
        } else {
            export::json(&r.trajectory, dt)
        }
        .map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
    }

    fn run(cli: Cli) -> Result<(), String> {
        match cli.command {
            Command::Presets { json } => {
                if json {
                    out!(
                        "{}",
                        serde_json::to_string(&catalogue()).expect("presets are plain data")
                    );
                } else {
                    for (name, what) in PRESETS {
                        out!("{name:<14} {what}");
                    }
                }
            }
            Command::Simulate { p } => {
                let (task, _, ocp) = load(&p)?;
                let g = pd_guess(&ocp, ocp.pd);
                check_guess(&ocp, &g).map_err(|e| e.to_string())?;
                let cost = ocp.cost(&g.xs, &g.us);
                let err = ocp.terminal_error(&g.xs);
                if p.json {
                    out!(
                        "{}",
                        json!({"task": task, "integrator": ocp.model.integrator.name(),
                           "cost": cost, "terminal_error": err, "max_torque": g.max_torque(),
                           "steps": ocp.steps, "dt": ocp.dt()})
                    );
                } else {
                    out!(
                        "task {task}: PD guess (K_p = {}, K_v = {}), {} steps of {} s, {}",
                        ocp.pd.kp,
                        ocp.pd.kv,
                        ocp.steps,
                        ocp.dt(),
                        ocp.model.integrator.name()
                    );
                    out!(
                        "J = {cost:.6e}   terminal error = {err:.3e}   max |u| = {:.3}",
                        g.max_torque()
                    );
                }
            }
            Command::Solve {
                p,
                solver,
                out,
                multistart: starts,
                settings,
                time_limit_ms,
            } => {
                let (task, _, ocp) = load(&p)?;
                let mut settings = Settings::from_json(settings.as_deref().unwrap_or(""))
                    .map_err(|e| format!("--settings: {e}"))?;
                if time_limit_ms.is_some() {
                    settings.time_limit_ms = time_limit_ms;
                    settings
                        .validate()
                        .map_err(|e| format!("--time-limit-ms: {e}"))?;
                }
                let kinds: Vec<SolverKind> = if solver == "all" {
                    SolverKind::ALL.to_vec()
                } else {
                    vec![solver
                        .parse()
                        .map_err(|e: spacetime::error::ProblemError| e.to_string())?]
                };
                if let Some(path) = &out {
                    is_csv(path)?;
                }
                let several = kinds.len() > 1;
                let mut last = None;
                for kind in kinds {
                    let result = if let Some(k) = starts {
                        let ms = multistart(&ocp, kind, &settings, k).map_err(|e| e.to_string())?;
                        if !p.json {
                            for (i, r) in ms.results.iter().enumerate() {
                                out!("start {i:>3}: {:<16} J = {:.6e}  iterations {}  terminal error {:.2e}", r.status.name(), r.cost, r.iterations, r.terminal_error);
                            }
                        }
                        let best = ms.best.unwrap_or(0);
                        ms.results
                            .into_iter()
                            .nth(best)
                            .expect("at least one start")
                    } else {
                        let guess = pd_guess(&ocp, ocp.pd);
                        if !p.json {
                            out!("{kind:?} on {task}");
                            out!(
                                "{:>5} {:>14} {:>11} {:>11} {:>8} {:>10} {:>10}",
                                "iter",
                                "J",
                                "violation",
                                "kkt",
                                "step",
                                "reg",
                                "ms"
                            );
                        }
                        let json_mode = p.json;
                        let mut obs = |r: &IterationReport| {
                            if !json_mode {
                                print_row(r);
                            }
                            true
                        };
                        solve(kind, &ocp, &guess, &settings, &mut obs)
                    };
                    let s = summary(&task, &ocp, &result);
                    if p.json {
                        out!("{s}");
                    } else {
                        out!("{}: {}  J = {:.9e}  terminal error = {:.3e}  max |u| = {:.4}  {} iterations in {:.2} ms",
                        result.solver, result.status.name(), result.cost, result.terminal_error, result.max_torque, result.iterations, result.solve_ms);
                        match &result.status {
                            Status::Stalled(why) | Status::Diverged(why) => out!("reason: {why}"),
                            Status::ConvergedAtFloor(kkt) => out!(
                                "at the merit's rounding floor: first-order measure {kkt:.3e}, above the tolerance, within the acceptable one"
                            ),
                            _ => {}
                        }
                    }
                    if let Some(path) = &out {
                        write_out(&out_path(path, kind.name(), several), &result, ocp.dt())?;
                    }
                    last = Some(result);
                }
                // `converged-at-floor` is a success; every other end is not.
                if let Some(r) = last {
                    if !r.status.is_converged() {
                        return Err(format!("solver ended with status {}", r.status.name()));
                    }
                }
            }
        }
        Ok(())
    }

    pub fn main() -> ExitCode {
        match run(Cli::parse()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    cli::main()
}

// The CLI is native only; `cargo test --target wasm32` still builds every bin.
#[cfg(target_arch = "wasm32")]
fn main() {}
