//! Rapier's motion against our own dynamics under the same torques.
//!
//! The engine (`spacetime::world::RapierChain`) and our model
//! (`model::Integrator::Rk4` at a small step, effectively exact) start from
//! the same state and receive the same piecewise-constant joint torques
//! (10 ms holds). We measure max_t max_i |q_i^Rapier(t) − q_i^ours(t)| over
//! 0.5 s.
//!
//! Why they differ at all: Rapier integrates every link as a free body in
//! maximal coordinates with symplectic Euler over `solver_iterations`
//! substeps per step (its "TGS soft" scheme, first order in the substep), and
//! holds the links together with joint constraints solved iteratively
//! (projected Gauss–Seidel, a stiff spring-damper softness and position
//! stabilisation), so the joints are only satisfied to within a small drift.
//! Our model moves exactly on the constraint manifold in joint coordinates
//! with RK4. The difference therefore shrinks roughly linearly with the
//! engine's substep (the numbers below), which is what shows that it is the
//! engine's discretisation and not a modelling mismatch (masses, inertias,
//! anchors, torque signs) — those would leave an O(1) error at any step.

use spacetime::model::{Chain, Integrator, Link};
use spacetime::presets::preset;
use spacetime::world::{reference_rollout, RapierChain, WorldSettings};

const HOLD: f64 = 0.01;

/// Torque for step k: zero, or a PD law around a fixed pose evaluated on our
/// own reference trajectory (so both simulations get identical torques).
fn compare(
    chain: &Chain,
    x0: &[f64],
    pd: bool,
    settings: WorldSettings,
    seconds: f64,
) -> (f64, f64) {
    let n = chain.n();
    let mut world = RapierChain::new(chain, x0, settings);
    let mut ours = x0.to_vec();
    let mut worst: f64 = 0.0;
    let mut drift: f64 = 0.0;
    let k = (seconds / HOLD).round() as usize;
    for _ in 0..k {
        let mut u = vec![0.0; n];
        if pd {
            for i in 0..n {
                u[i] = 8.0 * (0.5 - ours[i]) - 1.0 * ours[n + i];
            }
        }
        world.advance(&u, HOLD);
        ours = reference_rollout(chain, Integrator::Rk4, 1e-4, &ours, &u, HOLD);
        let xw = world.state();
        for i in 0..n {
            worst = worst.max((xw[i] - ours[i]).abs());
        }
        drift = drift.max(world.joint_drift());
    }
    (worst, drift)
}

fn cases() -> Vec<(&'static str, Chain, Vec<f64>)> {
    let seed = preset("seed").unwrap().chain;
    let mut uneven = Chain::uniform(3, 1.0, 0.7);
    uneven.links[1] = Link {
        mass: 2.0,
        length: 0.5,
        com: 0.15,
        inertia: 0.03,
    };
    let five = preset("chain5").unwrap().chain;
    vec![
        ("seed", seed, vec![0.3, 0.5, 0.0, 0.0]),
        ("uneven3", uneven, vec![-0.4, 1.0, -0.5, 1.0, 0.0, -2.0]),
        (
            "chain5",
            five,
            vec![-1.2, 0.3, 0.3, 0.3, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
    ]
}

#[test]
fn rapier_agrees_with_our_dynamics_over_half_a_second() {
    let default = WorldSettings::default();
    for (name, chain, x0) in cases() {
        for pd in [false, true] {
            let (dq, drift) = compare(&chain, &x0, pd, default, 0.5);
            let (dq_fine, _) = compare(
                &chain,
                &x0,
                pd,
                WorldSettings {
                    dt: default.dt / 4.0,
                    ..default
                },
                0.5,
            );
            println!(
                "{name:8} {:4}: max |Δq| over 0.5 s = {dq:.2e} rad at dt = 1 ms, {dq_fine:.2e} at 0.25 ms; joint drift ≤ {drift:.1e} m",
                if pd { "pd" } else { "zero" }
            );
            // Measured (rapier2d-f64 0.36.1, 4 solver iterations):
            //   seed     zero 4.4e-4, pd 2.6e-4 rad   (0.25 ms: 1.1e-4, 6.4e-5)
            //   uneven3  zero 1.3e-3, pd 1.2e-3 rad   (0.25 ms: 3.3e-4, 3.0e-4)
            //   chain5   zero 5.6e-4, pd 3.5e-4 rad   (0.25 ms: 1.4e-4, 9.0e-5)
            //   joint drift ≤ 8e-6 m everywhere.
            // The tolerance is about twice the worst measured case.
            assert!(dq < 3e-3, "{name}: {dq}");
            // First order in the step: 4× finer gave 4.0× smaller every time.
            assert!(dq_fine < 0.35 * dq, "{name}: {dq_fine} vs {dq}");
            assert!(drift < 5e-5, "{name}: joint drift {drift}");
        }
    }
}
