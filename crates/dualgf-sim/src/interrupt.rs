//! Cooperative interruption of long loops: Ctrl-C reaching Rust work.
//!
//! The crates know nothing of Python. The bindings register a hook that asks the
//! interpreter whether a signal is pending ([`set_hook`]); a loop that can run for seconds
//! calls [`check`] once per iteration, which calls the hook at most every [`POLL_INTERVAL`]
//! per thread and turns a pending signal into [`SimError::Interrupted`]. With no hook (the
//! crates on their own, `cargo bench`) [`check`] never interrupts.

use std::cell::Cell;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use crate::error::{SimError, SimResult};

/// The longest time between two calls of the hook on one thread (ours: well under the
/// half second a person waits for Ctrl-C; a call re-takes the interpreter's lock, which
/// costs microseconds, so 20 ms keeps it far below a percent of any loop).
pub const POLL_INTERVAL: Duration = Duration::from_millis(20);

static HOOK: OnceLock<fn() -> bool> = OnceLock::new();

thread_local! {
    static LAST_POLL: Cell<Option<Instant>> = const { Cell::new(None) };
}

/// Registers `hook`, which returns whether the running work should stop (the first
/// registration wins; the bindings make it once, when the module loads).
pub fn set_hook(hook: fn() -> bool) {
    let _ = HOOK.set(hook);
}

/// `Err(SimError::Interrupted)` when the hook, asked at most every [`POLL_INTERVAL`] on
/// this thread, says to stop.
pub fn check() -> SimResult<()> {
    let Some(hook) = HOOK.get() else {
        return Ok(());
    };
    let now = Instant::now();
    let due = LAST_POLL.with(|last| match last.get() {
        Some(t) if now.duration_since(t) < POLL_INTERVAL => false,
        _ => {
            last.set(Some(now));
            true
        }
    });
    if due && hook() {
        return Err(SimError::Interrupted);
    }
    Ok(())
}
