//! The multi-start table of docs/results.md: for each preset, K starts
//! (solver/multistart.rs) with each of DDP and the SQP, the distinct optima
//! the converged starts reach (J equal to 1e-6 relative), how many starts
//! reach each, and the independent KKT check (`kkt::kkt`) of the best start
//! of each, as markdown. `scripts/results.sh` appends it to docs/results.md.
//!
//! ```text
//! cargo run --release --example multistart_optima -- seed:32,swingup2:32,seed_limited:32,chain5:32,chain5:64
//! ```

use spacetime::presets::preset;
use spacetime::solver::kkt::kkt;
use spacetime::solver::multistart::multistart;
use spacetime::solver::{Settings, SolverKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arg = std::env::args()
        .nth(1)
        .ok_or("usage: multistart_optima TASK:K[,TASK:K…]")?;
    println!("| task | K | solver | converged | distinct optima (J × starts, lowest first) | lowest J | its stationarity |");
    println!("| --- | ---: | --- | ---: | --- | ---: | ---: |");
    for case in arg.split(',') {
        let (task, k) = case.split_once(':').ok_or("each case is TASK:K")?;
        let k: usize = k.parse()?;
        let ocp = preset(task)?.discretise()?;
        for kind in [SolverKind::Ddp, SolverKind::Sqp] {
            let ms = multistart(&ocp, kind, &Settings::default(), k)?;
            let mut optima: Vec<(f64, usize, usize)> = Vec::new(); // (J, count, first start)
            let mut converged = 0;
            for (i, r) in ms.results.iter().enumerate() {
                if !r.status.is_converged() {
                    continue;
                }
                converged += 1;
                match optima
                    .iter_mut()
                    .find(|(j, _, _)| (j - r.cost).abs() <= 1e-6 * j.abs())
                {
                    Some(o) => o.1 += 1,
                    None => optima.push((r.cost, 1, i)),
                }
            }
            optima.sort_by(|a, b| a.0.total_cmp(&b.0));
            let list: Vec<String> = optima
                .iter()
                .map(|(j, c, _)| format!("{j:.4} × {c}"))
                .collect();
            let (lowest, check) = match optima.first() {
                Some(&(j, _, i)) => {
                    let rep = kkt(&ocp, &ms.results[i].trajectory);
                    (format!("{j:.7}"), format!("{:.1e}", rep.stationarity))
                }
                None => ("–".into(), "–".into()),
            };
            println!(
                "| {task} | {k} | {} | {converged}/{k} | {} | {lowest} | {check} |",
                kind.name(),
                list.join(", ")
            );
        }
    }
    Ok(())
}
