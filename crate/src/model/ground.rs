//! The ground a character stands on: the half plane y ≤ 0 and flat-topped
//! blocks standing on it (a step is a wide block), where contact points
//! land, stand and take off.
//!
//! Two measures of a point p = (x, y) against it:
//!
//! * the surface height h(x): the top of the block over x, 0 elsewhere. A
//!   point that touches down at x lands at y = h(x); h is piecewise
//!   constant, so the row y − h(x) has the derivatives of y wherever x is
//!   off a block's edge;
//! * the clearance d(p) = min(y, d_1(p), …, d_K(p)), with d_k the signed
//!   distance to block k's box (as for an obstacle box): the exact
//!   signed distance to the ground's union outside it, negative inside. A
//!   flying point keeps d(p) ≥ 0, which holds it off a block's sides as
//!   well as its top. Where two of the terms are equal the minimum has a
//!   kink, and its derivative is the smaller term's (a subgradient), as at
//!   a box's inside in [`super::obstacle`].
//!
//! As on flat ground, the contact points are what the ground holds off; a
//! body's segment is kept out of obstacles ([`super::obstacle`]), not out
//! of blocks.

use super::obstacle::box_distance;
use crate::error::ProblemError;
use crate::numeric::real::Real;
use serde::{Deserialize, Serialize};

/// Most blocks on a problem's ground.
pub const MAX_BLOCKS: usize = 4;

/// A flat-topped block on the ground, m: its top at y = `height` over
/// x ∈ [`x[0]`, `x[1]`], its sides down to y = 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Block {
    /// Left and right edges.
    pub x: [f64; 2],
    pub height: f64,
}

impl Block {
    /// d_k(p): the signed distance of p to the block's box.
    fn distance<T: Real>(&self, p: [T; 2]) -> T {
        let ([l, r], h) = (self.x, 0.5 * self.height);
        box_distance([0.5 * (l + r), h], [0.5 * (r - l), h], p)
    }
}

/// Refuses more than [`MAX_BLOCKS`] blocks, a non-finite edge or height,
/// edges out of order, a height that is not positive, or two blocks over
/// the same x (the surface would have two heights there).
pub fn validate(blocks: &[Block]) -> Result<(), ProblemError> {
    if blocks.len() > MAX_BLOCKS {
        return Err(ProblemError::Invalid {
            field: "ground".into(),
            value: blocks.len() as f64,
            expected: format!("at most {MAX_BLOCKS} blocks"),
        });
    }
    for (k, b) in blocks.iter().enumerate() {
        for (i, &v) in b.x.iter().enumerate() {
            if !v.is_finite() {
                return Err(ProblemError::NonFinite {
                    field: format!("ground[{k}].x"),
                    index: i,
                    value: v,
                });
            }
        }
        if b.x[0] >= b.x[1] {
            return Err(ProblemError::Invalid {
                field: format!("ground[{k}].x[1]"),
                value: b.x[1],
                expected: format!("a right edge above the left one, {}", b.x[0]),
            });
        }
        if !(b.height.is_finite() && b.height > 0.0) {
            return Err(ProblemError::NonPositive {
                field: format!("ground[{k}].height"),
                value: b.height,
            });
        }
        if let Some(j) = blocks[..k]
            .iter()
            .position(|o| o.x[0] < b.x[1] && b.x[0] < o.x[1])
        {
            return Err(ProblemError::Invalid {
                field: format!("ground[{k}].x[0]"),
                value: b.x[0],
                expected: format!(
                    "clear of block {j}, [{}, {}] (blocks may touch, not overlap)",
                    blocks[j].x[0], blocks[j].x[1]
                ),
            });
        }
    }
    Ok(())
}

/// h(x): the top of the block over x (the higher where two touch), 0 elsewhere.
pub fn height(blocks: &[Block], x: f64) -> f64 {
    blocks
        .iter()
        .filter(|b| b.x[0] <= x && x <= b.x[1])
        .fold(0.0, |h, b| h.max(b.height))
}

/// d(p): the signed clearance of the point p from the ground (module doc).
pub fn clearance<T: Real>(blocks: &[Block], p: [T; 2]) -> T {
    let mut d = p[1];
    for b in blocks {
        let e = b.distance(p);
        if e.re() < d.re() {
            d = e;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::dual::Dual;

    fn step() -> Vec<Block> {
        vec![
            Block {
                x: [0.4, 0.8],
                height: 0.05,
            },
            Block {
                x: [0.8, 1.0],
                height: 0.1,
            },
        ]
    }

    #[test]
    fn height_is_the_top_over_x_and_zero_beside() {
        let g = step();
        assert_eq!(height(&g, 0.0), 0.0);
        assert_eq!(height(&g, 0.5), 0.05);
        assert_eq!(height(&g, 0.8), 0.1, "the higher of two touching tops");
        assert_eq!(height(&g, 0.9), 0.1);
        assert_eq!(height(&g, 1.2), 0.0);
        assert_eq!(height(&[], 0.5), 0.0);
    }

    /// Above a top, beside a side, over a corner and inside, against the
    /// distances worked by hand.
    #[test]
    fn clearance_is_the_distance_to_the_nearest_surface() {
        let g = step();
        let d = |x: f64, y: f64| clearance(&g, [x, y]);
        assert!((d(0.6, 0.08) - 0.03).abs() < 1e-15, "above the first top");
        assert!(
            (d(0.3, 0.02) - 0.02).abs() < 1e-15,
            "the floor is nearer than the side"
        );
        assert!(
            (d(0.39, 0.04) - 0.01).abs() < 1e-15,
            "beside the first block's side"
        );
        let corner = (0.03f64).hypot(0.04);
        assert!(
            (d(0.37, 0.09) - corner).abs() < 1e-15,
            "over its top left corner"
        );
        assert!(
            (d(0.6, 0.03) + 0.02).abs() < 1e-15,
            "inside, 2 cm below the top"
        );
        assert!((d(2.0, 0.3) - 0.3).abs() < 1e-15, "far away: the floor");
        assert!(d(0.5, -0.01) < 0.0);
    }

    /// The derivative through duals is the nearest surface's: against
    /// central differences away from the kinks.
    #[test]
    fn clearance_derivatives_match_central_differences() {
        let g = step();
        let h = 1e-7;
        for p in [
            [0.6, 0.08],
            [0.39, 0.04],
            [0.37, 0.09],
            [0.3, 0.02],
            [0.95, 0.07],
        ] {
            let dual = clearance(&g, [Dual::<f64, 2>::var(p[0], 0), Dual::var(p[1], 1)]);
            for i in 0..2 {
                let (mut a, mut b) = (p, p);
                a[i] += h;
                b[i] -= h;
                let fd = (clearance(&g, a) - clearance(&g, b)) / (2.0 * h);
                assert!(
                    (dual.eps[i] - fd).abs() < 1e-7,
                    "{p:?} axis {i}: dual {} fd {fd}",
                    dual.eps[i]
                );
            }
        }
    }

    #[test]
    fn bad_blocks_are_errors_naming_the_field() {
        let field = |b: Vec<Block>| validate(&b).unwrap_err().field();
        let ok = step();
        assert_eq!(validate(&ok), Ok(()));
        let mut nan = ok.clone();
        nan[1].x[1] = f64::NAN;
        assert_eq!(field(nan), "ground[1].x[1]");
        let mut flat = ok.clone();
        flat[0].height = 0.0;
        assert_eq!(field(flat), "ground[0].height");
        let mut reversed = ok.clone();
        reversed[0].x = [0.8, 0.4];
        assert_eq!(field(reversed), "ground[0].x[1]");
        let mut overlap = ok.clone();
        overlap[1].x[0] = 0.7;
        assert_eq!(field(overlap), "ground[1].x[0]");
        assert_eq!(field(vec![ok[0]; MAX_BLOCKS + 1]), "ground");
    }
}
