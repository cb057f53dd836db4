//! Interruption of the core's long loops, with a hook registered as the bindings register
//! Python's signal check. One test function: the hook is process-wide.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dualgf_core::baselines::{Prm, PrmConfig, SampleBounds};
use dualgf_sim::SimError;
use dualgf_sim::interrupt;
use dualgf_sim::navigation::{CollisionChecker, NavigationConfig};

static SIGNAL: AtomicBool = AtomicBool::new(false);

fn hook() -> bool {
    SIGNAL.swap(false, Ordering::Relaxed)
}

#[test]
fn an_interrupt_cuts_a_prm_roadmap_short_and_says_so() {
    interrupt::set_hook(hook);
    let nav = NavigationConfig::default();
    let checker = CollisionChecker::new(&nav, &[]);
    // The largest roadmap PRMParams admits: seconds to build.
    let config = PrmConfig {
        num_samples: 100_000,
        k_neighbours: 100,
        ..PrmConfig::default()
    };
    let bounds = SampleBounds::arena(&nav);
    let raiser = std::thread::spawn(|| {
        std::thread::sleep(Duration::from_millis(50));
        SIGNAL.store(true, Ordering::Relaxed);
    });
    let started = Instant::now();
    let result = interrupt::run_interruptible(|| {
        let prm = Prm::build(&checker, &config, bounds).unwrap();
        assert!(prm.stats().interrupted);
    });
    raiser.join().unwrap();
    assert!(matches!(result, Err(SimError::Interrupted)));
    let took = started.elapsed();
    assert!(took < Duration::from_secs(2), "{took:?}");
    // Without an interrupt the same build is whole.
    let small = PrmConfig {
        num_samples: 500,
        ..PrmConfig::default()
    };
    let prm =
        interrupt::run_interruptible(|| Prm::build(&checker, &small, bounds).unwrap()).unwrap();
    assert!(!prm.stats().interrupted);
    assert_eq!(prm.stats().num_nodes, 500);
}
