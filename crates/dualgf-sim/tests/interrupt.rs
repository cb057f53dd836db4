//! Interruption with a hook registered, as the bindings register Python's signal check.
//! One test function: the hook is process-wide, and an interrupt reaches every watch.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dualgf_sim::interrupt::{self, Watch};
use dualgf_sim::{ExampleKind, SimError, sample_examples};

static SIGNAL: AtomicBool = AtomicBool::new(false);

fn hook() -> bool {
    SIGNAL.swap(false, Ordering::Relaxed)
}

/// Raises the signal after `delay`, from another thread (as a person pressing Ctrl-C).
fn signal_after(delay: Duration) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        std::thread::sleep(delay);
        SIGNAL.store(true, Ordering::Relaxed);
    })
}

#[test]
fn a_signal_stops_long_work_promptly_and_drops_its_result() {
    interrupt::set_hook(hook);

    // Work that finishes is returned as it is.
    assert_eq!(interrupt::run_interruptible(|| 7).unwrap(), 7);

    // A loop that runs until its watch sees an interrupt: stopped within a poll or two.
    let started = Instant::now();
    let raiser = signal_after(Duration::from_millis(100));
    let result = interrupt::run_interruptible(|| {
        let watch = Watch::start();
        while !watch.interrupted() && started.elapsed() < Duration::from_secs(10) {
            std::hint::spin_loop();
        }
        "cut short"
    });
    raiser.join().unwrap();
    assert!(matches!(result, Err(SimError::Interrupted)), "{result:?}");
    let took = started.elapsed();
    assert!(took < Duration::from_secs(5), "{took:?}");

    // A watch started before the interrupt sees it; one started after does not.
    let old = Watch::start();
    let raiser = signal_after(Duration::ZERO);
    let _ = interrupt::run_interruptible(|| std::thread::sleep(Duration::from_millis(100)));
    raiser.join().unwrap();
    assert!(old.interrupted());
    assert!(!Watch::start().interrupted());

    // Sampling: a set that takes seconds (about 9 s here) stops within a poll or two and
    // is refused with Interrupted, not returned cut short.
    let raiser = signal_after(Duration::from_millis(50));
    let started = Instant::now();
    let sampled = interrupt::run_interruptible(|| {
        sample_examples("clustering", ExampleKind::Target, 100_000, 0).map(|set| set.count())
    });
    raiser.join().unwrap();
    assert!(matches!(sampled, Err(SimError::Interrupted)), "{sampled:?}");
    let took = started.elapsed();
    assert!(took < Duration::from_secs(2), "{took:?}");
}
