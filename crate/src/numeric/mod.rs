//! The numeric ground floor: the scalar trait and its forward-mode duals,
//! the two-lane vector, sin and cos with one argument reduction, the small
//! dense kernels, NaN-propagating maxima for measures, and the one map from
//! a run-time link count to the compile-time sizes of every fixed-size
//! kernel. Nothing here imports anything else of the crate.

pub mod dense;
pub mod dual;
pub mod lanes;
pub mod maxima;
pub mod real;
pub mod trig;

/// The largest link count the fixed-size kernels are instantiated for (the
/// crate's `model::MAX_LINKS`, which is checked to equal it).
pub const MAX_LINKS: usize = 8;

/// The one dispatch from a run-time link count n ∈ 1 … [`MAX_LINKS`] to
/// compile-time sizes: `links!(n, |N, NX, K, NX2| body)` evaluates `body`
/// with the constants N = n, NX = 2n (the state), K = 3n (state and
/// control) and NX2 = 4n (a state with one multiplier per state entry) in
/// scope, so that `body` can instantiate `f::<N, NX>` and its loops have
/// constant trip counts. Every fixed-size kernel of the crate is chosen
/// here, for every link count alike.
#[macro_export]
#[doc(hidden)]
macro_rules! links {
    ($n:expr, |$N:ident, $NX:ident, $K:ident, $NX2:ident| $body:expr) => {
        match $n {
            1 => $crate::links!(@at 1, $N, $NX, $K, $NX2, $body),
            2 => $crate::links!(@at 2, $N, $NX, $K, $NX2, $body),
            3 => $crate::links!(@at 3, $N, $NX, $K, $NX2, $body),
            4 => $crate::links!(@at 4, $N, $NX, $K, $NX2, $body),
            5 => $crate::links!(@at 5, $N, $NX, $K, $NX2, $body),
            6 => $crate::links!(@at 6, $N, $NX, $K, $NX2, $body),
            7 => $crate::links!(@at 7, $N, $NX, $K, $NX2, $body),
            8 => $crate::links!(@at 8, $N, $NX, $K, $NX2, $body),
            n => unreachable!("link count {n} outside 1 ..= {}", $crate::numeric::MAX_LINKS),
        }
    };
    (@at $v:literal, $N:ident, $NX:ident, $K:ident, $NX2:ident, $body:expr) => {{
        #[allow(dead_code)]
        const $N: usize = $v;
        #[allow(dead_code)]
        const $NX: usize = 2 * $v;
        #[allow(dead_code)]
        const $K: usize = 3 * $v;
        #[allow(dead_code)]
        const $NX2: usize = 4 * $v;
        $body
    }};
}
pub use crate::links;
