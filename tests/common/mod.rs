//! Helpers shared by the character tests.

use spacetime::problem::Ocp;

/// max over t of |F_t(x_t, u_t) − x_{t+1}|, by the model's own step.
pub fn max_defect(ocp: &Ocp, xs: &[f64], us: &[f64]) -> f64 {
    let (nx, nu) = (ocp.nx(), ocp.nu());
    let mut next = vec![0.0; nx];
    let mut worst: f64 = 0.0;
    for t in 0..ocp.steps {
        ocp.model.step(
            t,
            &xs[t * nx..(t + 1) * nx],
            &us[t * nu..(t + 1) * nu],
            &mut next,
        );
        for (a, b) in next.iter().zip(&xs[(t + 1) * nx..(t + 2) * nx]) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}
