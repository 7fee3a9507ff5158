//! Keep-out shapes, and how far a body's segment stays from them.
//!
//! An obstacle is a disc or an axis-aligned box (a hurdle is a box on the
//! ground). A body is the segment from its joint to its far end, and its
//! clearance from an obstacle is the least signed distance of the
//! segment's points to the shape: positive outside, the penetration depth
//! negated inside. A problem keeps every clearance at every step at least a
//! margin, g(x_t) = clearance − margin ≥ 0, a path constraint like Witkin &
//! Kass's (1988) hurdle.
//!
//! The signed distance to a convex set is a convex function of the point
//! (Boyd & Vandenberghe, *Convex Optimization*, §8.1), so along a segment
//! p(s) = a + s (b − a) it is convex in s ∈ [0, 1] with one minimum. For the
//! disc the minimiser has a closed form (the projection of the centre); for
//! the box it is found by golden-section search on the plain values. At the
//! minimiser s* the clearance is evaluated in the scalar type T (dual
//! numbers included). By the envelope theorem its first derivatives are
//! exact with s* held fixed wherever s* is unique, since ∂d/∂s = 0 there or
//! s* is an end of the segment, where the end's own derivatives apply.
//! Second derivatives also need how s* moves; where s* is inside the
//! segment and the distance smooth (the disc, a box corner passed outside)
//! s* is the projection of that centre or corner onto the segment, and is
//! evaluated so in T. Inside
//! a box the distance is the largest of the faces' depths, so a segment
//! right across one is deepest where two depths are equal: a kink, where
//! the derivative is one face's (a subgradient).

use super::chain::{Chain, MAX_LINKS};
use super::dynamics::joint_positions;
use crate::error::ObstacleError;
use crate::numeric::real::Real;
use serde::{Deserialize, Serialize};

/// The kind of a keep-out shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// A disc; `size` is [radius].
    Circle,
    /// An axis-aligned box; `size` is [half width, half height].
    Box,
}

/// A keep-out shape of the plane, m (the trajectory file's `obstacles`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Obstacle {
    pub kind: Kind,
    pub centre: [f64; 2],
    pub size: Vec<f64>,
}

impl Obstacle {
    pub fn circle(centre: [f64; 2], radius: f64) -> Obstacle {
        Obstacle {
            kind: Kind::Circle,
            centre,
            size: vec![radius],
        }
    }

    /// A box of half sizes `half` about `centre`.
    pub fn rect(centre: [f64; 2], half: [f64; 2]) -> Obstacle {
        Obstacle {
            kind: Kind::Box,
            centre,
            size: half.to_vec(),
        }
    }

    /// Refuses a non-finite centre, a size of the wrong length, or a size
    /// that is not finite and positive; `index` numbers the obstacle.
    pub fn validate(&self, index: usize) -> Result<(), ObstacleError> {
        for (axis, &value) in self.centre.iter().enumerate() {
            if !value.is_finite() {
                return Err(ObstacleError::Centre {
                    obstacle: index,
                    axis,
                    value,
                });
            }
        }
        let (kind, want) = match self.kind {
            Kind::Circle => ("circle", 1),
            Kind::Box => ("box", 2),
        };
        if self.size.len() != want {
            return Err(ObstacleError::SizeCount {
                obstacle: index,
                kind,
                want,
                got: self.size.len(),
            });
        }
        for (i, &value) in self.size.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(ObstacleError::Size {
                    obstacle: index,
                    index: i,
                    value,
                });
            }
        }
        Ok(())
    }

    /// The signed distance of the point p to the shape.
    pub fn distance<T: Real>(&self, p: [T; 2]) -> T {
        match self.kind {
            Kind::Circle => {
                let (dx, dy) = (p[0] + (-self.centre[0]), p[1] + (-self.centre[1]));
                norm(dx, dy) + (-self.size[0])
            }
            Kind::Box => box_distance(self.centre, [self.size[0], self.size[1]], p),
        }
    }

    /// The clearance of the segment from a to b: the least signed distance
    /// of its points to the shape (see the module doc for its derivatives).
    pub fn clearance<T: Real>(&self, a: [T; 2], b: [T; 2]) -> T {
        let s = self.nearest([a[0].re(), a[1].re()], [b[0].re(), b[1].re()]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let s = match self.focus(a, b, s) {
            // s*(a, b) as the projection of the nearest feature onto the
            // segment: the same value, carrying its derivatives, so that
            // second derivatives see how s* moves (the envelope theorem
            // covers the first only).
            Some(f) => {
                let len2 = d[0] * d[0] + d[1] * d[1];
                ((a[0] * -1.0 + f[0]) * d[0] + (a[1] * -1.0 + f[1]) * d[1]) / len2
            }
            None => T::cst(s),
        };
        let p = [a[0] + d[0] * s, a[1] + d[1] * s];
        self.distance(p)
    }

    /// The point whose projection onto the segment is its nearest point,
    /// where that nearest point is inside the segment and the distance
    /// smooth there: the disc's centre, or the box corner the segment passes
    /// outside. None at an end of the segment, or where a box face or the
    /// inside of a box is nearest (there s* stays fixed).
    fn focus<T: Real>(&self, a: [T; 2], b: [T; 2], s: f64) -> Option<[f64; 2]> {
        if !(s > 0.0 && s < 1.0) {
            return None;
        }
        let c = self.centre;
        match self.kind {
            Kind::Circle => Some(c),
            Kind::Box => {
                let p = [
                    a[0].re() + (b[0].re() - a[0].re()) * s,
                    a[1].re() + (b[1].re() - a[1].re()) * s,
                ];
                let (qx, qy) = (
                    (p[0] - c[0]).abs() - self.size[0],
                    (p[1] - c[1]).abs() - self.size[1],
                );
                (qx > 0.0 && qy > 0.0).then(|| {
                    [
                        c[0] + self.size[0].copysign(p[0] - c[0]),
                        c[1] + self.size[1].copysign(p[1] - c[1]),
                    ]
                })
            }
        }
    }

    /// The parameter s ∈ [0, 1] of the segment's point nearest the shape.
    fn nearest(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        if len2 == 0.0 {
            return 0.0;
        }
        match self.kind {
            Kind::Circle => {
                let s = ((self.centre[0] - a[0]) * d[0] + (self.centre[1] - a[1]) * d[1]) / len2;
                s.clamp(0.0, 1.0)
            }
            Kind::Box => {
                let at = |s: f64| self.distance([a[0] + d[0] * s, a[1] + d[1] * s]);
                golden_minimum(at)
            }
        }
    }
}

/// The clearance of every link of `chain` at joint angles q from every
/// obstacle, link-major: `out[i · obstacles.len() + k]` is link i's from
/// obstacle k. Link i is the segment from its joint to the next.
pub fn link_clearances<T: Real>(chain: &Chain, q: &[T], obstacles: &[Obstacle], out: &mut [T]) {
    let mut joints = [[T::zero(); 2]; MAX_LINKS + 1];
    joint_positions(chain, q, &mut joints);
    for i in 0..chain.n() {
        for (k, o) in obstacles.iter().enumerate() {
            out[i * obstacles.len() + k] = o.clearance(joints[i], joints[i + 1]);
        }
    }
}

/// The signed distance of the point p to the axis-aligned box of centre c
/// and half sizes h.
pub(crate) fn box_distance<T: Real>(c: [f64; 2], h: [f64; 2], p: [T; 2]) -> T {
    // q = |p − c| − h; outside the box |max(q, 0)|, inside max(q_x, q_y).
    let qx = abs(p[0] + (-c[0])) + (-h[0]);
    let qy = abs(p[1] + (-c[1])) + (-h[1]);
    match (qx.re() > 0.0, qy.re() > 0.0) {
        (true, true) => norm(qx, qy),
        (true, false) => qx,
        (false, true) => qy,
        (false, false) => {
            if qx.re() > qy.re() {
                qx
            } else {
                qy
            }
        }
    }
}

fn norm<T: Real>(x: T, y: T) -> T {
    (x * x + y * y).sqrt()
}

fn abs<T: Real>(x: T) -> T {
    if x.re() < 0.0 {
        -x
    } else {
        x
    }
}

/// The minimiser on [0, 1] of a convex function, by golden-section search
/// to 1e-12 (58 steps), or an end of the interval if the minimum is there.
fn golden_minimum(f: impl Fn(f64) -> f64) -> f64 {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    while hi - lo > 1e-12 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - INV_PHI * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + INV_PHI * (hi - lo);
            f2 = f(x2);
        }
    }
    let mid = 0.5 * (lo + hi);
    [0.0, mid, 1.0]
        .into_iter()
        .min_by(|&s, &t| f(s).total_cmp(&f(t)))
        .expect("three candidates")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::dual::Dual;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn a_discs_clearance_is_the_segments_distance_less_the_radius() {
        let c = Obstacle::circle([1.0, 2.0], 0.2);
        // Beside the disc, its nearest point inside the segment.
        assert!(close(c.clearance([0.0, 2.5], [2.0, 2.5]), 0.3));
        // Past the segment's end: the end is nearest.
        assert!(close(c.clearance([2.0, 2.0], [3.0, 2.0]), 0.8));
        // Through the centre: the depth, negated.
        assert!(close(c.clearance([0.0, 2.0], [2.0, 2.0]), -0.2));
        // A point segment is its point.
        assert!(close(c.clearance([1.0, 3.0], [1.0, 3.0]), 0.8));
    }

    #[test]
    fn a_boxs_clearance_outside_across_and_inside() {
        let b = Obstacle::rect([0.0, 0.0], [1.0, 0.5]);
        assert!(close(b.distance([2.0, 0.0]), 1.0));
        assert!(close(b.distance([4.0, 4.5]), 5.0), "corner: 3-4-5");
        assert!(close(b.distance([0.2, 0.1]), -0.4));
        // A segment across the box: the depth at its middle.
        assert!(close(b.clearance([-3.0, 0.0], [3.0, 0.0]), -0.5));
        // A vertical segment beside it, and one over a corner.
        assert!(close(b.clearance([2.0, -3.0], [2.0, 3.0]), 1.0));
        assert!(close(
            b.clearance([1.0, 3.5], [4.0, 0.5]),
            1.5 * std::f64::consts::SQRT_2
        ));
        // A segment whose nearest point is its end.
        assert!(close(b.clearance([1.5, 0.0], [3.0, 0.0]), 0.5));
    }

    /// The dual-number derivatives of the clearance by the endpoints match
    /// central differences, for both shapes, with the nearest point inside
    /// the segment and at its end, outside and inside a box. (A segment
    /// right across a box has its deepest point where two faces' depths
    /// are equal, a kink: there the derivative is one face's, a
    /// subgradient, and differences straddle the two.)
    #[test]
    fn clearance_derivatives_match_central_differences() {
        let cases = [
            (Obstacle::circle([0.3, 0.9], 0.25), [-0.4, 0.2, 1.1, 0.5]),
            (Obstacle::circle([0.3, 0.9], 0.25), [0.9, 1.4, 1.6, 2.0]),
            (
                Obstacle::rect([0.6, 0.1], [0.02, 0.05]),
                [-0.2, 0.35, 1.3, 0.28],
            ),
            (
                Obstacle::rect([0.6, 0.1], [0.3, 0.2]),
                [0.55, 0.12, 1.5, 0.6],
            ),
            (Obstacle::rect([0.6, 0.1], [0.3, 0.2]), [1.2, 0.6, 1.5, 0.9]),
        ];
        for (o, z) in cases {
            let f = |z: &[f64]| o.clearance([z[0], z[1]], [z[2], z[3]]);
            let d: Vec<Dual<f64, 4>> = z
                .iter()
                .enumerate()
                .map(|(i, &v)| Dual::var(v, i))
                .collect();
            let ad = o.clearance([d[0], d[1]], [d[2], d[3]]);
            for k in 0..4 {
                let h = 1e-6;
                let (mut zp, mut zm) = (z, z);
                zp[k] += h;
                zm[k] -= h;
                let fd = (f(&zp) - f(&zm)) / (2.0 * h);
                assert!(
                    (ad.eps[k] - fd).abs() < 1e-6,
                    "{o:?} {z:?}: ∂/∂z{k} {} against {fd}",
                    ad.eps[k]
                );
            }
        }
    }

    /// The seed arm's links against a disc its optimal path crosses
    /// (the end effector passes (−0.62, 1.13) at t = T/2) and a box: each
    /// link's clearance is its segment's, and the clearances' derivatives
    /// by q match central differences.
    #[test]
    fn a_chains_links_are_its_segments() {
        let chain = Chain::uniform(2, 1.0, 1.0);
        let obstacles = [
            Obstacle::circle([-0.6, 1.1], 0.1),
            Obstacle::rect([1.2, 0.6], [0.1, 0.3]),
        ];
        let q = [2.0, -1.2];
        let mut out = [0.0; 4];
        link_clearances(&chain, &q, &obstacles, &mut out);
        let elbow = [q[0].cos(), q[0].sin()];
        let tip = [
            elbow[0] + (q[0] + q[1]).cos(),
            elbow[1] + (q[0] + q[1]).sin(),
        ];
        let want = [
            obstacles[0].clearance([0.0, 0.0], elbow),
            obstacles[1].clearance([0.0, 0.0], elbow),
            obstacles[0].clearance(elbow, tip),
            obstacles[1].clearance(elbow, tip),
        ];
        for i in 0..4 {
            assert!((out[i] - want[i]).abs() < 1e-12, "{out:?} against {want:?}");
        }
        // The goal pose [3π/4, −π/2] is clear of the disc.
        link_clearances(
            &chain,
            &[
                3.0 * std::f64::consts::FRAC_PI_4,
                -std::f64::consts::FRAC_PI_2,
            ],
            &obstacles[..1],
            &mut out[..2],
        );
        assert!(out[0] > 0.0 && out[1] > 0.1, "{out:?}");
        let d: Vec<Dual<f64, 2>> = q
            .iter()
            .enumerate()
            .map(|(i, &v)| Dual::var(v, i))
            .collect();
        let mut ad = [Dual::<f64, 2>::constant(0.0); 4];
        link_clearances(&chain, &d, &obstacles, &mut ad);
        for k in 0..2 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let (mut fp, mut fm) = ([0.0; 4], [0.0; 4]);
            link_clearances(&chain, &qp, &obstacles, &mut fp);
            link_clearances(&chain, &qm, &obstacles, &mut fm);
            for i in 0..4 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (ad[i].eps[k] - fd).abs() < 1e-6,
                    "clearance {i}, ∂/∂q{k}: {} against {fd}",
                    ad[i].eps[k]
                );
            }
        }
    }

    #[test]
    fn a_shape_that_is_not_one_is_refused_at_its_field() {
        let field = |o: Obstacle| o.validate(2).unwrap_err().field();
        assert_eq!(
            field(Obstacle::circle([0.0, f64::NAN], 1.0)),
            "obstacles[2].centre[1]"
        );
        assert_eq!(
            field(Obstacle::circle([0.0, 0.0], f64::NAN)),
            "obstacles[2].size[0]"
        );
        assert_eq!(
            field(Obstacle::circle([0.0, 0.0], -0.1)),
            "obstacles[2].size[0]"
        );
        assert_eq!(
            field(Obstacle::rect([0.0, 0.0], [0.1, 0.0])),
            "obstacles[2].size[1]"
        );
        let mut short = Obstacle::rect([0.0, 0.0], [0.1, 0.2]);
        short.size.pop();
        assert_eq!(field(short), "obstacles[2].size");
        assert_eq!(
            Obstacle::rect([0.6, 0.05], [0.02, 0.05]).validate(0),
            Ok(())
        );
    }
}
