//! Trees and states the tests share: a lamp, a biped, random trees.

use super::{Body, Contact, Root, Tree};
use crate::model::chain::{Chain, Link};
use rand::{rngs::StdRng, Rng};

/// A Luxo-like lamp: a foot (the floating root) with heel and toe at its
/// ends, a leg hinged at the foot's middle and an arm at the leg's end.
pub fn lamp() -> Tree {
    Tree {
        bodies: vec![
            Body::rod(None, 1.2, 0.4),
            Body::rod(Some(0), 0.6, 0.5).at(0.2, 0.0),
            Body {
                com: 0.3,
                inertia: 0.02,
                ..Body::rod(Some(1), 0.8, 0.45)
            },
        ],
        root: Root::Floating,
        contacts: vec![
            Contact::new("heel", 0, 0.0, 0.0),
            Contact::new("toe", 0, 0.4, 0.0),
        ],
        gravity: 9.81,
    }
}

/// A branching biped: a torso (the floating root, its joint end the hip)
/// with two two-link legs hanging from that end, a point foot at each
/// shin's tip.
pub fn biped() -> Tree {
    Tree {
        bodies: vec![
            Body::rod(None, 8.0, 0.6),
            Body::rod(Some(0), 2.0, 0.45).at(0.0, 0.0),
            Body::rod(Some(1), 1.5, 0.45),
            Body {
                com: 0.2,
                ..Body::rod(Some(0), 2.1, 0.44).at(0.0, 0.0)
            },
            Body::rod(Some(3), 1.4, 0.46),
        ],
        root: Root::Floating,
        contacts: vec![
            Contact::new("left foot", 2, 0.45, 0.0),
            Contact::new("right foot", 4, 0.46, 0.0),
        ],
        gravity: 9.81,
    }
}

/// A pose of the biped standing: torso up, legs bent, hip at (0.1, 0.8).
pub fn biped_pose() -> Vec<f64> {
    vec![0.1, 0.8, 1.5, 2.9, 0.5, -2.7, -0.4]
}

pub fn random_link(rng: &mut StdRng) -> Link {
    let length = rng.gen_range(0.3..1.5);
    let mass = rng.gen_range(0.2..3.0);
    Link {
        mass,
        length,
        com: rng.gen_range(0.1..0.9) * length,
        inertia: rng.gen_range(0.2..2.0) * mass * length * length / 12.0,
    }
}

pub fn random_chain(rng: &mut StdRng, n: usize) -> Chain {
    Chain {
        links: (0..n).map(|_| random_link(rng)).collect(),
        gravity: 9.81,
    }
}

/// A tree of `n` bodies with random parents and attachment points (some
/// across the parent), and a contact point on every other body.
pub fn random_tree(rng: &mut StdRng, n: usize, root: Root) -> Tree {
    let bodies = (0..n)
        .map(|i| {
            let parent = (i > 0).then(|| rng.gen_range(0..i));
            let body = Body::from_link(parent, &random_link(rng));
            if i > 0 && rng.gen_bool(0.6) {
                body.at(rng.gen_range(-0.2..1.2), rng.gen_range(-0.3..0.3))
            } else {
                body
            }
        })
        .collect::<Vec<_>>();
    let contacts = (0..n)
        .step_by(2)
        .map(|b| {
            Contact::new(
                &format!("p{b}"),
                b,
                rng.gen_range(0.0..1.0) * bodies[b].length,
                rng.gen_range(-0.2..0.2),
            )
        })
        .collect();
    Tree {
        bodies,
        root,
        contacts,
        gravity: 9.81,
    }
}

pub fn random_vec(rng: &mut StdRng, n: usize, r: f64) -> Vec<f64> {
    (0..n).map(|_| rng.gen_range(-r..r)).collect()
}

/// Largest |a_i − b_i| over the largest |b_i| (absolute if b = 0).
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = if scale > 0.0 { scale } else { 1.0 };
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

/// The largest error of the derivatives `ad[i][k]` = ∂f_i/∂z_k against
/// central differences of `f` with steps h_k = 1e-6 · max(1, |z_k|),
/// relative to each row's largest entry, or absolute for rows whose
/// entries are all below 1 (a held foot's q̈ is zero to rounding, and its
/// differences are rounding over h, 1e-8). The truncation error is
/// O(h²) ≈ 1e-12 and the rounding error O(ε/h) ≈ 1e-10 of the values, so
/// a correct derivative stays well below 1e-6.
pub fn derivative_error(f: &dyn Fn(&[f64]) -> Vec<f64>, z: &[f64], ad: &[Vec<f64>]) -> f64 {
    let mut fd = vec![vec![0.0; z.len()]; ad.len()];
    for k in 0..z.len() {
        let h = 1e-6 * z[k].abs().max(1.0);
        let mut zp = z.to_vec();
        zp[k] += h;
        let mut zm = z.to_vec();
        zm[k] -= h;
        let (fp, fm) = (f(&zp), f(&zm));
        for i in 0..ad.len() {
            fd[i][k] = (fp[i] - fm[i]) / (zp[k] - zm[k]);
        }
    }
    ad.iter().zip(&fd).fold(0.0f64, |worst, (a, d)| {
        let scale = a.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let e = a
            .iter()
            .zip(d)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        worst.max(e / scale)
    })
}
