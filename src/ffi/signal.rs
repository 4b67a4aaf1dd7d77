//! A signal handler that records the signal in atomics, the only work that is
//! async-signal-safe here.
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// On `signal`, store its number in `received` and, if given, `true` in `also`.
pub fn record_signal(
    signal: i32,
    received: Arc<AtomicUsize>,
    also: Option<Arc<AtomicBool>>,
) -> std::io::Result<signal_hook::SigId> {
    // SAFETY: the handler only stores to atomics, which is async-signal-safe.
    unsafe {
        signal_hook::low_level::register(signal, move || {
            received.store(signal as usize, Ordering::SeqCst);
            if let Some(flag) = &also {
                flag.store(true, Ordering::SeqCst);
            }
        })
    }
}
