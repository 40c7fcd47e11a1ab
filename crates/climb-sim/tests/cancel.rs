//! A run stops at the next trace sample once its cancel flag is set, with `Interrupted` and the
//! simulated time it reached.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use climb_sim::SimError;

#[test]
fn a_set_cancel_flag_stops_the_run_with_interrupted() {
    let (_world, _robot, sim_model, start) = common::setup("scenes/hang.toml");
    let flag = Arc::new(AtomicBool::new(false));
    let options = climb_sim::RunOptions {
        duration_s: Some(5.0),
        cancel: Some(Arc::clone(&flag)),
        ..Default::default()
    };
    // Set the flag from the progress callback once 0.5 s are simulated.
    let mut set_at = None;
    let err = climb_sim::run(&sim_model, &start, None, &options, "hang", &mut |t, _| {
        if t >= 0.5 && set_at.is_none() {
            set_at = Some(t);
            flag.store(true, Ordering::Relaxed);
        }
    })
    .unwrap_err();
    let set_at = set_at.expect("progress reported past 0.5 s");
    match err {
        SimError::Interrupted { t_s } => {
            // It stops at the first trace sample after the flag (100 Hz trace: within 0.01 s).
            assert!(t_s >= set_at && t_s <= set_at + 0.011, "{t_s} vs {set_at}");
            assert!(t_s < 5.0);
        }
        other => panic!("expected Interrupted, got {other}"),
    }
}
