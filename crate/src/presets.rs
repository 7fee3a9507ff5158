//! Named task presets shared by the CLI, the tests and the page.

use crate::error::ProblemError;
use crate::model::obstacle::Obstacle;
use crate::model::tree::phases::Phase;
use crate::model::tree::{Body, Contact, Root, Tree};
use crate::model::{Chain, Integrator};
use crate::problem::{PdGains, Problem, Terminal, ViaPoint, ViaTarget};
use std::f64::consts::PI;

/// Every preset, with a one-line description.
pub const PRESETS: &[(&str, &str)] = &[
    (
        "seed",
        "the report's task: 2 links, [0,0,0,0] to [3π/4, −π/2, 0, 0], T = 2 s, N = 200",
    ),
    (
        "swingup2",
        "2 links from hanging [−π/2, 0] to upright [π/2, 0], T = 3 s, N = 300",
    ),
    (
        "chain5",
        "5 links of 1 kg, 0.5 m, hanging to upright, T = 4 s, N = 400",
    ),
    ("seed_limited", "seed with |u_i| ≤ 15 N·m"),
    (
        "arm_obstacle",
        "seed around a disc of radius 0.15 m at (−0.62, 1.15) m that seed's path crosses, every link 2 cm clear of it",
    ),
    (
        "luxo_hop",
        "a lamp (foot, two arm links, head; floating) hops 0.6 m: stance 0.4 s, flight 0.4 s, landing 0.4 s, N = 120",
    ),
    (
        "hopper",
        "a one-legged hopper (flat foot, floating; shank, thigh, torso; 1.6 kg) hops twice, 0.4 m in all: stance 0.3 s, flight 0.25 s, stance 0.3 s, flight 0.25 s, landing 0.3 s, N = 140",
    ),
    (
        "biped_step",
        "a biped (torso, floating, and two two-link legs with point feet; 3.2 kg) takes a step, the right foot 0.3 m forward past the left: double support 0.3 s, swing 0.4 s, double support 0.3 s, RK4, N = 100",
    ),
    (
        "luxo_hurdle",
        "luxo_hop over a box 10 cm high and 4 cm wide standing midway, at x = 0.3 m, every body 1.5 cm clear of it",
    ),
];

fn problem(chain: Chain, start: Vec<f64>, goal: Vec<f64>, horizon: f64, steps: usize) -> Problem {
    Problem {
        tree: None,
        phases: Vec::new(),
        friction: 1.0,
        ground: Vec::new(),
        chain,
        start,
        goal,
        horizon,
        steps,
        integrator: Default::default(),
        control_weight: vec![],
        state_weight: vec![],
        terminal: Terminal::Hard,
        free_terminal: vec![],
        torque_limit: None,
        via_points: vec![],
        obstacles: vec![],
        obstacle_margin: 0.0,
        pd: PdGains::default(),
    }
}

/// The preset called `name`.
pub fn preset(name: &str) -> Result<Problem, ProblemError> {
    let two = Chain::uniform(2, 1.0, 1.0);
    Ok(match name {
        "seed" => problem(
            two,
            vec![0.0; 4],
            vec![3.0 * PI / 4.0, -PI / 2.0, 0.0, 0.0],
            2.0,
            200,
        ),
        "swingup2" => problem(
            two,
            vec![-PI / 2.0, 0.0, 0.0, 0.0],
            vec![PI / 2.0, 0.0, 0.0, 0.0],
            3.0,
            300,
        ),
        "chain5" => {
            let mut start = vec![0.0; 10];
            let mut goal = vec![0.0; 10];
            start[0] = -PI / 2.0;
            goal[0] = PI / 2.0;
            problem(Chain::uniform(5, 1.0, 0.5), start, goal, 4.0, 400)
        }
        "seed_limited" => {
            let mut p = preset("seed")?;
            p.torque_limit = Some(vec![15.0; 2]);
            p
        }
        "arm_obstacle" => {
            let mut p = preset("seed")?;
            p.obstacles = vec![Obstacle::circle([-0.62, 1.15], 0.15)];
            p.obstacle_margin = 0.02;
            p
        }
        "luxo_hop" => luxo_hop(),
        "hopper" => hopper(),
        "biped_step" => biped_step(),
        "luxo_hurdle" => {
            // The margin is the clearance the optimum keeps, for the hop
            // presses a body against the box (luxo_hop's own optimum dips
            // its head 1 mm into it during stance). 1.5 cm is small against
            // the box's 10 cm and the hop's 0.2 m rise, so the hop stays
            // near luxo_hop's, and far above the solver's tolerances. The
            // SQP's convergence from the keyframe guess is erratic in it:
            // from that guess it converges at 0, 1.5 and 2 cm, and stalls
            // at 0.5, 1 and 2.5 cm (a landing's contact-force multipliers
            // blow up on the way); the preset takes a margin where it
            // converges.
            let mut p = luxo_hop();
            p.obstacles = vec![Obstacle::rect([0.3, 0.05], [0.02, 0.05])];
            p.obstacle_margin = 0.015;
            p
        }
        _ => {
            return Err(ProblemError::UnknownName {
                kind: "task",
                name: name.to_string(),
                expected: PRESETS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        }
    })
}

/// Witkin & Kass's lamp (1988): a foot (the floating root, heel at its
/// joint end, toe at its far end) carrying a lower and an upper arm link
/// and a head, three actuated hinges; 1.8 kg, 0.45 m tall standing.
pub fn lamp() -> Tree {
    Tree {
        bodies: vec![
            Body::rod(None, 0.8, 0.16),
            Body::rod(Some(0), 0.3, 0.2).at(0.08, 0.0),
            Body::rod(Some(1), 0.3, 0.2),
            Body {
                com: 0.04,
                ..Body::rod(Some(2), 0.4, 0.12)
            },
        ],
        root: Root::Floating,
        contacts: vec![
            Contact::new("heel", 0, 0.0, 0.0),
            Contact::new("toe", 0, 0.16, 0.0),
        ],
        gravity: 9.81,
    }
}

/// The lamp's crouch, foot flat with its heel at x: q = [x, 0, 0, 1.9, −2.0, 1.2].
fn crouch(x: f64) -> Vec<f64> {
    vec![x, 0.0, 0.0, 1.9, -2.0, 1.2]
}

fn phase(name: &str, steps: usize, contacts: &[&str]) -> Phase {
    Phase {
        name: name.into(),
        steps,
        contacts: contacts.iter().map(|c| c.to_string()).collect(),
    }
}

/// The lamp hops 0.6 m from a crouch at rest to the same crouch at rest:
/// stance on heel and toe, flight, landing on both. The terminal condition
/// fixes the heel's x, the joints and their rates; the foot's height, angle
/// and rates follow from the landing, which holds both points.
fn luxo_hop() -> Problem {
    let (start, goal) = (crouch(0.0), crouch(0.6));
    let mut p = problem(
        Chain::default(),
        [start, vec![0.0; 6]].concat(),
        [goal, vec![0.0; 6]].concat(),
        1.2,
        120,
    );
    p.tree = Some(lamp());
    p.phases = vec![
        phase("stance", 40, &["heel", "toe"]),
        phase("flight", 40, &[]),
        phase("landing", 40, &["heel", "toe"]),
    ];
    p.integrator = Integrator::SemiImplicit;
    p.free_terminal = vec![1, 2, 6, 7, 8];
    p
}

/// A preset with its name, description and full problem: the form in which
/// the CLI (`presets --json`) and the page list them.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct PresetInfo {
    pub name: String,
    pub description: String,
    pub problem: Problem,
}

/// Every preset, in the order of [`PRESETS`].
pub fn catalogue() -> Vec<PresetInfo> {
    PRESETS
        .iter()
        .map(|(name, what)| PresetInfo {
            name: name.to_string(),
            description: what.to_string(),
            problem: preset(name).expect("every listed preset is defined"),
        })
        .collect()
}

/// A one-legged hopper of a small robot's proportions, 1.6 kg and 0.6 m
/// tall standing: a flat foot (the floating root, 0.12 m, 0.2 kg; heel at
/// its joint end, toe at its far end) carrying a shank (0.2 m, 0.15 kg)
/// hinged at the ankle 4 cm from the heel, a thigh (0.2 m, 0.25 kg) at the
/// knee and a torso (0.25 m, 1 kg) at the hip; three actuated hinges. The
/// foot stands on two points, so a stance holds it exactly (a point foot
/// pivots, and drifts by the integrator's error: phases.rs).
pub fn one_leg() -> Tree {
    Tree {
        bodies: vec![
            Body::rod(None, 0.2, 0.12),
            Body::rod(Some(0), 0.15, 0.2).at(0.04, 0.0),
            Body::rod(Some(1), 0.25, 0.2),
            Body::rod(Some(2), 1.0, 0.25),
        ],
        root: Root::Floating,
        contacts: vec![
            Contact::new("heel", 0, 0.0, 0.0),
            Contact::new("toe", 0, 0.12, 0.0),
        ],
        gravity: 9.81,
    }
}

/// The hopper crouching, foot flat with its heel at x: shank and thigh at
/// ±0.5 rad from the vertical (the knee forward), so that the hip is
/// straight above the ankle, and the torso upright.
fn hopper_crouch(x: f64) -> Vec<f64> {
    let (shank, thigh) = (PI / 2.0 - 0.5, PI / 2.0 + 0.5);
    vec![x, 0.0, 0.0, shank, thigh - shank, PI / 2.0 - thigh]
}

/// The hopper hops twice, 0.4 m in all, from a crouch at rest to the same
/// crouch at rest: stance, flight, stance, flight, landing, each stance on
/// heel and toe. The terminal condition fixes the heel's x, the hinges and
/// their rates (the torso upright); the foot's height, angle and rates
/// follow from the landing, which holds both points.
fn hopper() -> Problem {
    let steps = [30, 25, 30, 25, 30];
    let n = steps.iter().sum();
    let mut p = problem(
        Chain::default(),
        [hopper_crouch(0.0), vec![0.0; 6]].concat(),
        [hopper_crouch(0.4), vec![0.0; 6]].concat(),
        0.01 * n as f64,
        n,
    );
    p.tree = Some(one_leg());
    p.phases = vec![
        phase("stance", steps[0], &["heel", "toe"]),
        phase("flight", steps[1], &[]),
        phase("stance 2", steps[2], &["heel", "toe"]),
        phase("flight 2", steps[3], &[]),
        phase("landing", steps[4], &["heel", "toe"]),
    ];
    p.integrator = Integrator::SemiImplicit;
    p.free_terminal = vec![1, 2, 6, 7, 8];
    p
}

/// A planar biped of a small walking robot's proportions, 3.2 kg and
/// 0.67 m tall standing: a torso (the floating root, its joint end the hip,
/// 0.3 m, 2 kg) and two legs hinged at the hip, each a thigh (0.2 m,
/// 0.4 kg) and a shank (0.2 m, 0.2 kg) with a point foot at its tip; four
/// actuated hinges. Bodies 1–2 are the left leg, 3–4 the right, so that
/// the end effector (the last body's far end) is the right foot.
pub fn biped() -> Tree {
    Tree {
        bodies: vec![
            Body::rod(None, 2.0, 0.3),
            Body::rod(Some(0), 0.4, 0.2).at(0.0, 0.0),
            Body::rod(Some(1), 0.2, 0.2),
            Body::rod(Some(0), 0.4, 0.2).at(0.0, 0.0),
            Body::rod(Some(3), 0.2, 0.2),
        ],
        root: Root::Floating,
        contacts: vec![
            Contact::new("left foot", 2, 0.2, 0.0),
            Contact::new("right foot", 4, 0.2, 0.0),
        ],
        gravity: 9.81,
    }
}

/// A two-link leg's absolute thigh angle and relative knee angle that put
/// its tip at `foot` from `hip`, the knee bent forward (+x) of the line
/// between them: the knee's from the law of cosines, the thigh's the
/// direction to the foot less the angle the bent knee turns the tip by.
fn leg_to(hip: [f64; 2], foot: [f64; 2], thigh: f64, shank: f64) -> (f64, f64) {
    let (dx, dy) = (foot[0] - hip[0], foot[1] - hip[1]);
    let cos_knee = (dx * dx + dy * dy - thigh * thigh - shank * shank) / (2.0 * thigh * shank);
    let knee = -cos_knee.clamp(-1.0, 1.0).acos();
    let phi = dy.atan2(dx) - (shank * knee.sin()).atan2(thigh + shank * knee.cos());
    (phi, knee)
}

/// The biped standing with the hip at (x, 0.37 m), 3 cm below the legs'
/// reach, torso upright, and the left and right feet on the ground at the
/// given x.
fn biped_stand(tree: &Tree, x: f64, left: f64, right: f64) -> Vec<f64> {
    let hip = [x, 0.37];
    let torso = PI / 2.0;
    let (thigh, shank) = (tree.bodies[1].length, tree.bodies[2].length);
    let (l, lk) = leg_to(hip, [left, 0.0], thigh, shank);
    let (r, rk) = leg_to(hip, [right, 0.0], thigh, shank);
    vec![hip[0], hip[1], torso, l - torso, lk, r - torso, rk]
}

/// One walking step from rest to rest: the feet 0.15 m apart, the right
/// behind; double support, single support on the left while the right
/// foot swings 0.3 m to land 0.15 m ahead of the left, double support; the
/// hip moves 0.15 m. Mid-swing the right foot passes 3 cm above the ground
/// halfway (a keyframe, as Witkin & Kass's): without it the minimum-effort
/// swing skims the ground, its clearance row active along the swing, for
/// nothing in Σ uᵀu rewards clearance. RK4, because each point foot pivots
/// and Euler's drift of a held pivot (phases.rs) is millimetres here. The
/// terminal condition fixes the hip's x, the torso's angle and rate and the
/// right leg's angles and rates; the hip's height and velocity and the left
/// leg's pose follow from the feet the last phase holds.
fn biped_step() -> Problem {
    let tree = biped();
    let start = biped_stand(&tree, 0.075, 0.15, 0.0);
    let goal = biped_stand(&tree, 0.225, 0.15, 0.3);
    let steps = [30, 40, 30];
    let n = steps.iter().sum();
    let mut p = problem(
        Chain::default(),
        [start, vec![0.0; 7]].concat(),
        [goal, vec![0.0; 7]].concat(),
        0.01 * n as f64,
        n,
    );
    p.tree = Some(tree);
    p.phases = vec![
        phase("double support", steps[0], &["left foot", "right foot"]),
        phase("swing", steps[1], &["left foot"]),
        phase("double support 2", steps[2], &["left foot", "right foot"]),
    ];
    p.via_points = vec![ViaPoint {
        time: 0.5,
        target: ViaTarget::EndEffector { x: 0.15, y: 0.03 },
    }];
    p.integrator = Integrator::Rk4;
    p.free_terminal = vec![1, 3, 4, 7, 8, 10, 11];
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid() {
        for (name, _) in PRESETS {
            let p = preset(name).unwrap();
            let ocp = p.discretise().unwrap();
            assert!(ocp.dt() > 0.0);
        }
        assert!(preset("nope").unwrap_err().to_string().contains("seed"));
        let names: Vec<_> = catalogue().into_iter().map(|p| p.name).collect();
        assert_eq!(names, PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>());
    }
}
