//! The hopper's two hops and the biped's step through the whole stack:
//! each preset solved by the SQP from its keyframe guess, every residual
//! of its answer held to 1e-8, the answer held to the solver-independent
//! first-order check, and a property of the motion that a feasible answer
//! need not have.

mod common;

use spacetime::model::tree::character::Character;
use spacetime::model::tree::kinematics::contact_position;
use spacetime::model::Plant;
use spacetime::presets::preset;
use spacetime::problem::Ocp;
use spacetime::solver::SolveResult;

/// The preset `name` solved and checked ([`common::solve_checked`]).
fn solved(name: &str) -> (Ocp, SolveResult) {
    let ocp = preset(name).unwrap().discretise().unwrap();
    let r = common::solve_checked(name, &ocp);
    (ocp, r)
}

fn character(ocp: &Ocp) -> &Character {
    match &ocp.model {
        Plant::Character(c) => c,
        Plant::Chain(_) => panic!("a character preset"),
    }
}

/// The first step of each phase, in order, with N after the last.
fn phase_starts(c: &Character) -> Vec<usize> {
    let mut starts = vec![0];
    for (_, steps) in c.schedule.spans() {
        starts.push(starts.last().unwrap() + steps);
    }
    starts
}

/// The hopper hops twice: in each flight heel and toe are clear of the
/// ground (above 1 cm mid-flight) and the heel lands ahead of where it
/// took off (by more than 2 cm: neither hop is a hop on the spot or back),
/// and in each stance the flat foot stays where it landed.
#[test]
fn hopper_hops_twice_by_the_sqp() {
    let (ocp, r) = solved("hopper");
    let c = character(&ocp);
    let nx = ocp.nx();
    let xs = &r.trajectory.xs;
    let at = |t: usize, k: usize| contact_position(&c.tree, &xs[t * nx..t * nx + c.nq()], k);
    let (heel, toe) = (
        c.tree.contact("heel").unwrap(),
        c.tree.contact("toe").unwrap(),
    );
    let starts = phase_starts(c);
    let spans: Vec<(usize, usize)> = starts.windows(2).map(|w| (w[0], w[1])).collect();
    let mut flights = 0;
    for (k, &(a, b)) in spans.iter().enumerate() {
        if c.schedule.active(a).is_empty() {
            flights += 1;
            let mid = (a + b) / 2;
            let clear = at(mid, heel)[1].min(at(mid, toe)[1]);
            let hop = at(b, heel)[0] - at(a, heel)[0];
            eprintln!(
                "hopper flight {flights}: foot {clear:.3} m up mid-flight, the heel {hop:.3} m on"
            );
            assert!(
                clear > 0.01,
                "flight {flights}: foot {clear} m up mid-flight"
            );
            assert!(hop > 0.02, "flight {flights}: the heel moves {hop} m");
        } else {
            for point in [heel, toe] {
                let (p, q) = (at(a, point), at(b, point));
                let moved = (q[0] - p[0]).hypot(q[1] - p[1]);
                assert!(moved <= 1e-9, "phase {k}: point {point} moves {moved:e} m");
                assert!(
                    p[1].abs() <= 1e-8,
                    "phase {k}: point {point} at y = {:e}",
                    p[1]
                );
            }
        }
    }
    assert_eq!(flights, 2);
}

/// The biped steps: the left foot stays where it stood throughout (RK4
/// holds a pivoting point foot to its O(dt⁴) drift, well within 0.1 mm),
/// the right foot stays put in both double supports, is above the ground
/// over the second half of the swing but for its last steps, and lands
/// 0.3 m ahead of where it started, 0.15 m ahead of the left.
#[test]
fn biped_steps_by_the_sqp() {
    let (ocp, r) = solved("biped_step");
    let c = character(&ocp);
    let nx = ocp.nx();
    let xs = &r.trajectory.xs;
    let at = |t: usize, k: usize| contact_position(&c.tree, &xs[t * nx..t * nx + c.nq()], k);
    let (left, right) = (
        c.tree.contact("left foot").unwrap(),
        c.tree.contact("right foot").unwrap(),
    );
    let starts = phase_starts(c);
    let (lift, land) = (starts[1], starts[2]);
    let stood = at(0, left);
    for t in 0..=ocp.steps {
        let p = at(t, left);
        let moved = (p[0] - stood[0]).hypot(p[1] - stood[1]);
        assert!(
            moved <= 1e-4,
            "the left foot is {moved:e} m from its place at step {t}"
        );
    }
    for (a, b) in [(0, lift), (land, ocp.steps)] {
        let (p, q) = (at(a, right), at(b, right));
        let moved = (q[0] - p[0]).hypot(q[1] - p[1]);
        assert!(
            moved <= 1e-4,
            "the right foot moves {moved:e} m in double support"
        );
    }
    let swing = land - lift;
    let lowest = (lift + swing / 2..land - swing / 8)
        .map(|t| at(t, right)[1])
        .fold(f64::INFINITY, f64::min);
    let highest = (lift..land).map(|t| at(t, right)[1]).fold(0.0, f64::max);
    let (from, to) = (at(lift, right)[0], at(land, right)[0]);
    eprintln!(
        "biped swing: the right foot from x = {from:.4} to {to:.4} m (the left at {:.4}), at least {lowest:.4} m up over the swing's second half but its last eighth, {highest:.4} m at most",
        stood[0]
    );
    assert!(lowest > 0.005, "the swing foot is {lowest} m up");
    assert!(to - from > 0.25, "the swing foot lands {} m on", to - from);
    assert!(
        to - stood[0] > 0.1,
        "the swing foot lands {} m ahead of the left",
        to - stood[0]
    );
}
