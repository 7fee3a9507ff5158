//! Articulated characters through the whole stack: the lamp's hop as a
//! problem, its hop over a hurdle and up onto a block, solved by the SQP from the keyframe
//! guess, the answers held to the problem's constraints and to the
//! solver-independent first-order check, and that check shown to reject
//! the answer of another problem.

mod common;

use spacetime::model::ground::Block;
use spacetime::model::tree::kinematics::contact_position;
use spacetime::model::Plant;
use spacetime::presets::preset;
use spacetime::problem::Problem;
use spacetime::solver::kkt::kkt;
use spacetime::solver::pd::pd_guess;

/// The lamp hops 0.6 m: the SQP converges from the infeasible keyframe
/// guess with every defect, terminal and touchdown residual and ground
/// row within 1e-8, the foot flies clear of the ground (its heel above
/// 0.2 m mid-flight) and lands on both points, and the answer passes the
/// independent check.
#[test]
fn luxo_hop_by_the_sqp() {
    let ocp = preset("luxo_hop").unwrap().discretise().unwrap();
    let Plant::Character(c) = &ocp.model else {
        panic!("luxo_hop is a character")
    };
    let guess = pd_guess(&ocp, ocp.pd);
    assert!(
        ocp.constraint_violation(&guess.xs) > 0.1
            || common::max_defect(&ocp, &guess.xs, &guess.us) > 0.1,
        "the keyframe guess is far from feasible"
    );
    let r = common::solve_checked("luxo_hop", &ocp);
    let xs = &r.trajectory.xs;
    let nx = ocp.nx();
    let q = |t: usize| &xs[t * nx..t * nx + c.nq()];
    let heel = c.tree.contact("heel").unwrap();
    let toe = c.tree.contact("toe").unwrap();
    assert!(
        contact_position(&c.tree, q(60), heel)[1] > 0.2,
        "the hop stays low"
    );
    for t in 80..=120 {
        for k in [heel, toe] {
            let y = contact_position(&c.tree, q(t), k)[1];
            assert!(
                y.abs() <= 1e-8,
                "point {k} at step {t} is {y:e} off the ground"
            );
        }
    }
    assert!(
        (q(120)[0] - 0.6).abs() <= 1e-8,
        "the heel lands at {}",
        q(120)[0]
    );
}

/// The lamp hops 0.6 m over a box standing midway: the SQP converges from
/// the keyframe guess with every defect, terminal row and inequality
/// (ground, obstacle and contact-force rows) within 1e-8, the answer passes
/// the independent check, and every body, rebuilt from the trajectory
/// file's poses, keeps the margin from the box by a segment–box distance
/// computed here, not by the problem's rows.
#[test]
fn luxo_hurdle_by_the_sqp() {
    let ocp = preset("luxo_hurdle").unwrap().discretise().unwrap();
    let Plant::Character(c) = &ocp.model else {
        panic!("luxo_hurdle is a character")
    };
    assert_eq!(ocp.obstacles.len(), 1);
    assert_eq!(
        ocp.path_rows(),
        c.tree.contacts.len() + c.tree.n(),
        "ground rows, then one row per body"
    );
    let r = common::solve_checked("luxo_hurdle", &ocp);
    let (xs, us) = (&r.trajectory.xs, &r.trajectory.us);
    assert!(
        ocp.inequality_violation(xs, us) >= ocp.path_violation(xs),
        "the inequality violation covers the obstacle rows"
    );
    let nx = ocp.nx();
    let q = |t: usize| &xs[t * nx..t * nx + c.nq()];
    assert!(
        (q(120)[0] - 0.6).abs() <= 1e-8,
        "the heel lands at {}",
        q(120)[0]
    );
    for t in 80..=120 {
        for k in 0..c.tree.contacts.len() {
            let y = contact_position(&c.tree, q(t), k)[1];
            assert!(
                y.abs() <= 1e-8,
                "point {k} at step {t} is {y:e} off the ground"
            );
        }
    }
    // The trajectory file's bodies: the centre of mass and the angle of
    // each, so the joint is c − l_c e and the far end the joint + l e.
    let file: serde_json::Value =
        serde_json::from_str(&spacetime::export::json(&ocp, &r.trajectory, None).unwrap()).unwrap();
    let obstacle = &file["obstacles"][0];
    assert_eq!(obstacle["kind"], "box");
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let (centre, half) = (
        [f(&obstacle["centre"][0]), f(&obstacle["centre"][1])],
        [f(&obstacle["size"][0]), f(&obstacle["size"][1])],
    );
    assert_eq!((centre, half), ([0.3, 0.05], [0.02, 0.05]));
    let bodies = file["bodies"].as_array().unwrap();
    let mut least = (f64::INFINITY, 0, 0);
    for t in 1..=ocp.steps {
        for (i, body) in bodies.iter().enumerate() {
            let (l, lc) = (f(&body["length"]), f(&body["com"]));
            let com = &file["body_com"][t][i];
            let phi = f(&file["body_angle"][t][i]);
            let e = [phi.cos(), phi.sin()];
            let a = [f(&com[0]) - lc * e[0], f(&com[1]) - lc * e[1]];
            let b = [a[0] + l * e[0], a[1] + l * e[1]];
            let d = segment_box_distance(a, b, centre, half);
            if d < least.0 {
                least = (d, t, i);
            }
        }
    }
    assert!(
        least.0 >= ocp.margin - 1e-8,
        "body {} at step {} is {} m from the box, the margin {} m",
        least.2,
        least.1,
        least.0,
        ocp.margin
    );
    eprintln!(
        "luxo_hurdle: least clearance {:.6} m (body {}, step {})",
        least.0, least.2, least.1
    );
}

/// The distance between the segment [a, b] and the box of centre c and half
/// sizes h, 0 if they meet: for a segment and a convex polygon apart, the
/// least of the ends' distances to the box and the corners' distances to
/// the segment.
fn segment_box_distance(a: [f64; 2], b: [f64; 2], c: [f64; 2], h: [f64; 2]) -> f64 {
    let (lo, hi) = ([c[0] - h[0], c[1] - h[1]], [c[0] + h[0], c[1] + h[1]]);
    // Liang–Barsky: the part of the segment inside the box, if any.
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut s0, mut s1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        if d[k] == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                s0 = 2.0;
            }
        } else {
            let (u, v) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
            s0 = s0.max(u.min(v));
            s1 = s1.min(u.max(v));
        }
    }
    if s0 <= s1 {
        return 0.0;
    }
    let to_box = |p: [f64; 2]| {
        let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
        let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
        dx.hypot(dy)
    };
    let to_segment = |p: [f64; 2]| {
        let len2 = d[0] * d[0] + d[1] * d[1];
        let s = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
        (a[0] + s * d[0] - p[0]).hypot(a[1] + s * d[1] - p[1])
    };
    let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    corners
        .into_iter()
        .map(to_segment)
        .chain([to_box(a), to_box(b)])
        .fold(f64::INFINITY, f64::min)
}

/// The check rejects a feasible answer of another problem: the hop's
/// optimum meets every constraint of the same hop with the first hinge's
/// torque weighted twice, but is not that problem's optimum.
#[test]
fn the_check_rejects_the_hop_of_other_weights() {
    let base = preset("luxo_hop").unwrap();
    let r = common::solve_checked("luxo_hop", &base.discretise().unwrap());
    let other = Problem {
        control_weight: vec![2.0, 1.0, 1.0],
        ..base
    }
    .discretise()
    .unwrap();
    let rep = kkt(&other, &r.trajectory);
    eprintln!(
        "luxo_hop's optimum against the hop with R = diag(2, 1, 1): stationarity {:.1e}, violation {:.1e}",
        rep.stationarity, rep.violation
    );
    assert!(rep.violation <= 1e-8, "{:e}", rep.violation);
    assert!(rep.stationarity > 1e-2, "{:e}", rep.stationarity);
}

/// Bad character input is refused with the field at fault.
#[test]
fn character_errors_name_their_field() {
    let field = |f: &dyn Fn(&mut Problem)| {
        let mut p = preset("luxo_hop").unwrap();
        f(&mut p);
        let e = p.discretise().unwrap_err();
        (e.field(), e.to_string())
    };
    type Edit = Box<dyn Fn(&mut Problem)>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "tree.bodies[2].parent",
            Box::new(|p| p.tree.as_mut().unwrap().bodies[2].parent = Some(3)),
        ),
        (
            "tree.contacts[1].body",
            Box::new(|p| p.tree.as_mut().unwrap().contacts[1].body = 9),
        ),
        (
            "tree.bodies[1].mass",
            Box::new(|p| p.tree.as_mut().unwrap().bodies[1].mass = -1.0),
        ),
        ("phases", Box::new(|p| p.phases[2].steps = 39)),
        (
            "phases[1].contacts[0]",
            Box::new(|p| p.phases[1].contacts = vec!["nose".into()]),
        ),
        ("friction", Box::new(|p| p.friction = -0.5)),
        ("friction", Box::new(|p| p.friction = f64::NAN)),
        (
            "phases[0].contacts",
            Box::new(|p| {
                p.phases[0].contacts.clear();
            }),
        ),
        (
            "chain",
            Box::new(|p| p.chain = spacetime::model::Chain::uniform(2, 1.0, 1.0)),
        ),
        ("start", Box::new(|p| p.start.pop().map(|_| ()).unwrap())),
        (
            "control_weight",
            Box::new(|p| p.control_weight = vec![1.0; 6]),
        ),
    ];
    for (want, f) in cases {
        let (got, message) = field(&*f);
        assert_eq!(got, want, "{message}");
    }
    // An arm has no phases, and no ground blocks.
    let mut arm = preset("seed").unwrap();
    arm.phases = preset("luxo_hop").unwrap().phases;
    assert_eq!(arm.discretise().unwrap_err().field(), "phases");
    let mut arm = preset("seed").unwrap();
    arm.ground = vec![block(0.5, 0.9, 0.05)];
    assert_eq!(arm.discretise().unwrap_err().field(), "ground");
    // A block under the start's foot leaves it below the surface it stands on.
    let mut sunk = preset("luxo_hop").unwrap();
    sunk.ground = vec![block(-0.5, 0.5, 0.05)];
    let e = sunk.discretise().unwrap_err();
    assert_eq!(e.field(), "phases[0].contacts[0]", "{e}");
}

fn block(left: f64, right: f64, height: f64) -> Block {
    Block {
        x: [left, right],
        height,
    }
}

/// The lamp hops 0.6 m up onto a block 5 cm high: the SQP converges with
/// every defect, terminal and touchdown row and inequality within 1e-8,
/// the feet stand on the block's top from the touchdown, no contact point
/// enters the block or the floor at any step (by the block's box, not the
/// problem's rows), and the answer passes the independent check.
#[test]
fn luxo_hops_onto_a_block() {
    let (left, right, h) = (0.45, 0.9, 0.05);
    let mut p = preset("luxo_hop").unwrap();
    p.ground = vec![block(left, right, h)];
    p.goal[1] += h;
    let ocp = p.discretise().unwrap();
    let Plant::Character(c) = &ocp.model else {
        panic!("luxo_hop is a character")
    };
    let r = common::solve_checked("luxo onto a block", &ocp);
    let xs = &r.trajectory.xs;
    let nx = ocp.nx();
    let q = |t: usize| &xs[t * nx..t * nx + c.nq()];
    let landing = (0..ocp.steps).find(|&t| c.schedule.touchdown(t)).unwrap();
    let mut deepest = f64::NEG_INFINITY;
    for t in 0..=ocp.steps {
        for k in 0..c.tree.contacts.len() {
            let [x, y] = contact_position(&c.tree, q(t), k);
            if t >= landing {
                assert!(
                    (y - h).abs() <= 1e-8 && (left..=right).contains(&x),
                    "point {k} at step {t} stands at ({x}, {y}), not on the block's top"
                );
            }
            // How deep inside the floor or the block the point is (≤ 0 outside).
            let in_block = (x - left).min(right - x).min(h - y);
            deepest = deepest.max((-y).max(in_block));
        }
    }
    assert!(
        deepest <= 1e-8,
        "a contact point is {deepest:e} m inside the ground"
    );
    eprintln!("luxo onto a block: deepest contact point {deepest:.1e} m");
}
