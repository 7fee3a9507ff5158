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
/// with the constants N, NX = 2N (the state), K = 3N (state and control)
/// and NX2 = 4N (a state with one multiplier per state entry) in scope, so
/// that `body` can instantiate `f::<N, NX>`. Every fixed-size kernel of
/// the crate is chosen here, for every link count alike, and runs its
/// loops to [`trip`]`::<N>(n)`:
///
/// * natively N = n: each link count has its own instance, whose loops have
///   constant trip counts;
/// * in wasm N is the capacity 1, 2, 4 or 8 that holds n: eight instances
///   of every kernel would not fit the page's budget of 400 KB gzipped,
///   where four do. Capacities 1 and 2 hold one link count each and keep
///   constant trip counts; 4 and 8 run their loops to n.
///
/// The operations, and so the bits, are the same either way (the parity
/// test compares the two builds).
#[cfg(not(target_arch = "wasm32"))]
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
    (@at $v:literal, $N:ident, $NX:ident, $K:ident, $NX2:ident, $body:expr) => {
        $crate::links_at!($v, $N, $NX, $K, $NX2, $body)
    };
}

/// [`links!`] in wasm: the capacities 1, 2, 4 and 8.
#[cfg(target_arch = "wasm32")]
#[macro_export]
#[doc(hidden)]
macro_rules! links {
    ($n:expr, |$N:ident, $NX:ident, $K:ident, $NX2:ident| $body:expr) => {
        match $n {
            1 => $crate::links_at!(1, $N, $NX, $K, $NX2, $body),
            2 => $crate::links_at!(2, $N, $NX, $K, $NX2, $body),
            3 | 4 => $crate::links_at!(4, $N, $NX, $K, $NX2, $body),
            5..=8 => $crate::links_at!(8, $N, $NX, $K, $NX2, $body),
            n => unreachable!(
                "link count {n} outside 1 ..= {}",
                $crate::numeric::MAX_LINKS
            ),
        }
    };
}

/// Whether a problem's sizes are an arm's, n_x = 2 n_u, which [`links!`]'s
/// fixed-size kernels are instantiated for (by n_u); a character's
/// (n_x = 2 · dof, n_u the hinges) run the generic loops.
#[inline]
pub fn arm_sizes(nx: usize, nu: usize) -> bool {
    nx == 2 * nu
}

/// The trip count of a kernel instantiated by [`links!`] with capacity `N`
/// for n links: the constant N where the capacity holds one link count
/// (every native one; 1 and 2 in wasm), else n.
#[inline(always)]
pub fn trip<const N: usize>(n: usize) -> usize {
    if cfg!(target_arch = "wasm32") && N > 2 {
        debug_assert!(n <= N);
        n
    } else {
        debug_assert_eq!(n, N);
        N
    }
}

/// The constants of one arm of [`links!`].
#[macro_export]
#[doc(hidden)]
macro_rules! links_at {
    ($v:literal, $N:ident, $NX:ident, $K:ident, $NX2:ident, $body:expr) => {{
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
