//! The one wall clock of the crate, in milliseconds from an arbitrary origin.
//!
//! Natively a monotonic `Instant`; in wasm `performance.now()` of the window
//! or the worker the module runs in, through web-sys: sub-millisecond, where
//! `Date.now()` counts whole milliseconds and a live-mode tick takes about
//! one. Other hosts (Node) fall back to `Date.now()`.

/// Milliseconds since an arbitrary, fixed origin.
pub fn now_ms() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        use wasm_bindgen::JsCast;
        thread_local! {
            static PERFORMANCE: Option<web_sys::Performance> = {
                let global = js_sys::global();
                if let Some(w) = global.dyn_ref::<web_sys::Window>() {
                    w.performance()
                } else if let Some(w) = global.dyn_ref::<web_sys::WorkerGlobalScope>() {
                    w.performance()
                } else {
                    None
                }
            };
        }
        PERFORMANCE.with(|p| p.as_ref().map_or_else(js_sys::Date::now, |p| p.now()))
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        use std::time::Instant;
        static T0: OnceLock<Instant> = OnceLock::new();
        T0.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e3
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_clock_is_monotonic() {
        let a = super::now_ms();
        let b = super::now_ms();
        assert!(a.is_finite() && b >= a);
    }
}
