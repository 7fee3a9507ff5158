//! Controller time per tick (warm start + bounded iterations) against the
//! Rapier world, horizon 100 steps, for `seed` and `chain5`, with the default
//! solver (iLQR) and with full DDP.
//!
//! Each sample is one control tick of an [`OnlineSession`] already running
//! (its cold warm-up plan done before measuring), including the 10 engine
//! steps of that tick; the engine's share is measured separately as
//! `world_only`. The session keeps running across samples, so most samples
//! are ticks that hold the arm at (or bring it to) the goal.

use criterion::{criterion_group, criterion_main, Criterion};
use spacetime::online::{OnlineSession, OnlineSettings};
use spacetime::presets::preset;
use spacetime::solver::SolverKind;
use spacetime::world::{RapierChain, WorldSettings};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("online_tick_h100");
    group
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for task in ["seed", "chain5"] {
        let p = preset(task).unwrap();
        for solver in [SolverKind::Ilqr, SolverKind::Ddp] {
            let mut settings = OnlineSettings::default();
            settings.mpc.solver = solver;
            let dt = settings.mpc.control_dt;
            let mut s = OnlineSession::new(&p.chain, &p.start, &p.goal, settings).unwrap();
            // the cold warm-up plan and a little motion
            for _ in 0..20 {
                s.tick(dt);
            }
            group.bench_function(format!("{task}/tick_{}", solver.name()), |b| {
                b.iter(|| s.tick(dt))
            });
        }
        let mut w = RapierChain::new(&p.chain, &p.start, WorldSettings::default());
        let u = vec![0.0; p.chain.n()];
        group.bench_function(format!("{task}/world_only"), |b| {
            b.iter(|| w.advance(&u, 0.01))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
