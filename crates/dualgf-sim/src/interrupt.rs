//! Cooperative interruption of long work: Ctrl-C reaching Rust loops.
//!
//! The crates know nothing of Python. The bindings register a hook that asks the
//! interpreter whether a signal is pending ([`set_hook`]) and run long work through
//! [`run_interruptible`]: the work goes to a helper thread while the calling thread asks
//! the hook every [`POLL_INTERVAL`] (Python runs signal handlers on its main thread only,
//! and that thread would otherwise sit blocked in the work). A pending signal advances a
//! process-wide interrupt count; every loop that can run for seconds holds a [`Watch`]
//! and stops at its next check once the count has moved (one relaxed atomic load, so loops
//! check every iteration, on any thread, rayon's included).
//!
//! A watch counts from the start of the oldest work in flight ([`Watch::start`]), so a
//! loop that begins after the signal was heard still stops, and a loop that stops early (a
//! roadmap cut short, a lookahead that weighed fewer steps) is always seen by the watch of
//! the work around it; [`run_interruptible`] drops the result of work during which a signal
//! arrived, so nothing cut short is returned as a result. With no hook (the crates on
//! their own, `cargo bench`) nothing is ever interrupted. A signal is the process's: it
//! stops every piece of work in flight, from whichever thread it was called.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock, mpsc};
use std::time::Duration;

use crate::error::{SimError, SimResult};

/// The longest time between two calls of the hook while work runs (ours: well under the
/// half second a person waits for Ctrl-C; a call takes the interpreter's lock, which costs
/// microseconds).
pub const POLL_INTERVAL: Duration = Duration::from_millis(20);

static HOOK: OnceLock<fn() -> bool> = OnceLock::new();

/// How many interrupts the hook has reported since the process started.
static INTERRUPTS: AtomicU64 = AtomicU64::new(0);

/// The interrupt count at the start of each piece of work in flight (count → how many
/// started at it).
static IN_FLIGHT: Mutex<BTreeMap<u64, usize>> = Mutex::new(BTreeMap::new());

fn in_flight() -> std::sync::MutexGuard<'static, BTreeMap<u64, usize>> {
    // The map stays consistent whatever panicked while it was held.
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

thread_local! {
    /// Whether this thread runs work for [`run_interruptible`] (a nested call runs inline).
    static IN_WORK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Registers `hook`, which returns whether the running work should stop (the first
/// registration wins; the bindings make it once, when the module loads).
pub fn set_hook(hook: fn() -> bool) {
    let _ = HOOK.set(hook);
}

/// Whether an interrupt arrived since a point in time: take one when a loop starts, check
/// it in every iteration.
#[derive(Debug, Clone, Copy)]
pub struct Watch {
    seen: u64,
}

impl Watch {
    /// A watch from the start of the oldest work of [`run_interruptible`] in flight (from
    /// now when there is none): an interrupt heard before this loop began, while its work
    /// was setting up, stops it too.
    pub fn start() -> Self {
        let now = INTERRUPTS.load(Ordering::Relaxed);
        let oldest = in_flight().keys().next().copied();
        Watch {
            seen: oldest.map_or(now, |s| s.min(now)),
        }
    }

    /// Whether an interrupt arrived since this watch started.
    #[inline]
    pub fn interrupted(&self) -> bool {
        INTERRUPTS.load(Ordering::Relaxed) != self.seen
    }

    /// `Err(SimError::Interrupted)` when an interrupt arrived since this watch started.
    #[inline]
    pub fn check(&self) -> SimResult<()> {
        if self.interrupted() {
            Err(SimError::Interrupted)
        } else {
            Ok(())
        }
    }
}

/// Runs `work`, asking the hook every [`POLL_INTERVAL`] meanwhile: `Err(Interrupted)` (and
/// `work`'s result dropped) when an interrupt arrived before `work` returned (heard here
/// or by other work in flight).
///
/// Without a hook, and inside other work of this function, `work` runs on the calling
/// thread; otherwise on a helper thread, so that the calling thread is free to poll.
pub fn run_interruptible<R: Send>(work: impl FnOnce() -> R + Send) -> SimResult<R> {
    let Some(&hook) = HOOK.get() else {
        return Ok(work());
    };
    if IN_WORK.with(|w| w.get()) {
        return Ok(work());
    }
    let started = INTERRUPTS.load(Ordering::Relaxed);
    *in_flight().entry(started).or_default() += 1;
    let outcome = std::thread::scope(|scope| {
        let (done, finished) = mpsc::channel();
        let helper = scope.spawn(move || {
            IN_WORK.with(|w| w.set(true));
            let result = work();
            // The receiver outlives the helper (the scope joins it); a send cannot fail.
            let _ = done.send(());
            result
        });
        let mut signalled = false;
        // A disconnect (the helper panicked) ends the wait too; join re-raises the panic.
        while let Err(mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(POLL_INTERVAL) {
            if !signalled && hook() {
                signalled = true;
                INTERRUPTS.fetch_add(1, Ordering::Relaxed);
            }
        }
        helper.join()
    });
    {
        let mut map = in_flight();
        if let Some(n) = map.get_mut(&started) {
            *n -= 1;
            if *n == 0 {
                map.remove(&started);
            }
        }
    }
    let result = match outcome {
        Ok(result) => result,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    if INTERRUPTS.load(Ordering::Relaxed) != started {
        Err(SimError::Interrupted)
    } else {
        Ok(result)
    }
}
