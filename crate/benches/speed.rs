//! Speed benchmarks (criterion, release): dynamics and derivatives per call
//! for n = 2, 5, 8; one iteration of each solver; a full solve of each preset
//! by each solver; and the scaling of one iteration with the horizon N and
//! the link count n. Run with `cargo bench -p spacetime --bench speed`
//! (`-- scaling` for the scaling tables only).

use criterion::{black_box, criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use nalgebra::DMatrix;
use spacetime::diff::step::{
    jacobian, jacobian_and_weighted_hessian, jacobian_and_weighted_hessian2, jacobian_dual,
    weighted_hessian, PairOut,
};
use spacetime::model::{Chain, Discrete, Integrator};
use spacetime::presets::preset;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{method, solve, Settings, Silent, SolverKind};
use std::time::Duration;

fn dynamics(c: &mut Criterion) {
    let mut g = c.benchmark_group("dynamics");
    for n in [2, 5, 8] {
        let d = Discrete {
            chain: Chain::uniform(n, 1.0, 0.5),
            integrator: Integrator::Euler,
            dt: 0.01,
        };
        let x: Vec<f64> = (0..2 * n).map(|i| 0.1 * i as f64).collect();
        let u: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let mut out = vec![0.0; 2 * n];
        let mut fx = DMatrix::zeros(2 * n, 2 * n);
        let mut fu = DMatrix::zeros(2 * n, n);
        let mut h = DMatrix::zeros(3 * n, 3 * n);
        let w = vec![1.0; 2 * n];
        g.bench_with_input(BenchmarkId::new("step", n), &n, |b, _| {
            b.iter(|| d.step(black_box(&x), black_box(&u), &mut out))
        });
        g.bench_with_input(BenchmarkId::new("jacobian", n), &n, |b, _| {
            b.iter(|| jacobian(&d, black_box(&x), black_box(&u), &mut out, &mut fx, &mut fu))
        });
        g.bench_with_input(BenchmarkId::new("jacobian_dual", n), &n, |b, _| {
            b.iter(|| jacobian_dual(&d, black_box(&x), black_box(&u), &mut out, &mut fx, &mut fu))
        });
        g.bench_with_input(BenchmarkId::new("second_derivatives", n), &n, |b, _| {
            b.iter(|| weighted_hessian(&d, black_box(&x), black_box(&u), &w, &mut h))
        });
        // The SQP's linearisation per stage, one stage and two at once
        // (numeric::lanes; natively the lane kernel): the pair's time is
        // for two stages.
        let x2: Vec<f64> = x.iter().map(|v| v - 0.7).collect();
        let mut out2 = vec![0.0; 2 * n];
        g.bench_with_input(BenchmarkId::new("jacobian_and_hessian", n), &n, |b, _| {
            b.iter(|| {
                jacobian_and_weighted_hessian(
                    &d,
                    black_box(&x),
                    &u,
                    &w,
                    &mut out,
                    &mut fx,
                    &mut fu,
                    &mut h,
                )
            })
        });
        let (mut fx2, mut fu2, mut h2) = (fx.clone(), fu.clone(), h.clone());
        g.bench_with_input(
            BenchmarkId::new("jacobian_and_hessian2 (two stages)", n),
            &n,
            |b, _| {
                b.iter(|| {
                    let out = PairOut {
                        next: [&mut out, &mut out2],
                        fx: [&mut fx, &mut fx2],
                        fu: [&mut fu, &mut fu2],
                        h: [&mut h, &mut h2],
                    };
                    jacobian_and_weighted_hessian2(
                        &d,
                        [black_box(&x), black_box(&x2)],
                        [&u, &u],
                        [&w, &w],
                        out,
                    )
                })
            },
        );
    }
    g.finish();
}

fn iterations(c: &mut Criterion) {
    let mut g = c.benchmark_group("one_iteration");
    g.sample_size(20);
    for task in ["seed", "chain5"] {
        let ocp = preset(task).unwrap().discretise().unwrap();
        let guess = pd_guess(&ocp, ocp.pd);
        for kind in SolverKind::ALL {
            let mut m = method(kind, &ocp, &Settings::default());
            if m.start(&ocp, &guess, None).is_err() {
                continue;
            }
            g.bench_function(BenchmarkId::new(kind.name(), task), |b| {
                b.iter(|| {
                    // Direction and step from the same iterate each time would
                    // need a reset; iterating onward is what a solve does.
                    let _ = m.compute_direction(&ocp).and_then(|_| m.try_step(&ocp));
                })
            });
        }
    }
    g.finish();
}

fn solves(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve");
    g.sample_size(10);
    for task in ["seed", "swingup2", "chain5", "seed_limited"] {
        for integrator in [Integrator::Euler, Integrator::SemiImplicit] {
            let mut p = preset(task).unwrap();
            p.integrator = integrator;
            let ocp = p.discretise().unwrap();
            let guess = pd_guess(&ocp, ocp.pd);
            for kind in SolverKind::ALL {
                let id = format!("{task}/{}/{}", integrator.name(), kind.name());
                g.bench_function(id, |b| {
                    b.iter(|| solve(kind, &ocp, &guess, &Settings::default(), &mut Silent))
                });
            }
        }
    }
    g.finish();
}

/// The seed task with `n` links (goal: the first joint at 3π/4, the others
/// at −π/2/(n−1), at rest) and `steps` steps of 10 ms.
fn scaled(n: usize, steps: usize) -> spacetime::problem::Ocp {
    let mut p = preset("seed").unwrap();
    p.chain = Chain::uniform(n, 1.0, 1.0);
    p.start = vec![0.0; 2 * n];
    p.goal = vec![0.0; 2 * n];
    p.goal[0] = 3.0 * std::f64::consts::FRAC_PI_4;
    for i in 1..n {
        p.goal[i] = -std::f64::consts::FRAC_PI_2 / (n - 1) as f64;
    }
    p.steps = steps;
    p.horizon = 0.01 * steps as f64;
    p.discretise().unwrap()
}

/// One iteration (the step from the PD guess: line search, derivatives and
/// the next direction) of each solver, against N = 100 … 6400 (n = 2) and
/// against n = 1 … 8 (N = 200). Setting up the solver at the PD guess is
/// outside the timing (`iter_batched`), so every sample times the same
/// first iteration.
fn scaling(c: &mut Criterion) {
    let mut cases: Vec<(String, spacetime::problem::Ocp)> = Vec::new();
    for steps in [100, 200, 400, 800, 1600, 3200, 6400] {
        cases.push((format!("N/{steps}"), scaled(2, steps)));
    }
    for n in 1..=8 {
        cases.push((format!("n/{n}"), scaled(n, 200)));
    }
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for (name, ocp) in &cases {
        let guess = pd_guess(ocp, ocp.pd);
        for kind in SolverKind::ALL {
            g.bench_function(BenchmarkId::new(kind.name(), name), |b| {
                b.iter_batched_ref(
                    || {
                        let mut m = method(kind, ocp, &Settings::default());
                        let _ = m.start(ocp, &guess, None);
                        m
                    },
                    |m| {
                        let _ = m.compute_direction(ocp).and_then(|_| m.try_step(ocp));
                    },
                    BatchSize::PerIteration,
                )
            });
        }
    }
    g.finish();
}

criterion_group!(benches, dynamics, iterations, solves, scaling);
criterion_main!(benches);
