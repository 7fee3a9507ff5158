//! Controller time per tick (warm start + bounded DDP iterations) against the
//! Rapier world, horizon 100 steps, for `seed` and `chain5`.
//!
//! Each sample is one control tick of an [`OnlineSession`] already running
//! (its warm-up plan done), including the 10 engine steps of that tick; the
//! engine's share is measured separately as `world_only`.

use criterion::{criterion_group, criterion_main, Criterion};
use spacetime::online::{OnlineSession, OnlineSettings};
use spacetime::presets::preset;
use spacetime::world::{RapierChain, WorldSettings};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("online_tick_h100");
    group.sample_size(30);
    for task in ["seed", "chain5"] {
        let p = preset(task).unwrap();
        let settings = OnlineSettings::default();
        let dt = settings.mpc.control_dt;
        let mut s = OnlineSession::new(&p.chain, &p.start, &p.goal, settings).unwrap();
        // warm-up plan and a little motion
        for _ in 0..20 {
            s.tick(dt);
        }
        group.bench_function(format!("{task}/tick"), |b| b.iter(|| s.tick(dt)));
        let mut w = RapierChain::new(&p.chain, &p.start, WorldSettings::default());
        let u = vec![0.0; p.chain.n()];
        group.bench_function(format!("{task}/world_only"), |b| {
            b.iter(|| w.advance(&u, dt))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
