//! `stop_below_m`: a run stops, converged (not an error), once ||x_e||_T falls below the tolerance.

use nmp_ilc::{CartPoleExperiment, NoObserver};

#[test]
fn a_run_stops_converged_at_the_first_iteration_below_the_tolerance() {
    let mut e = CartPoleExperiment::paper();
    let full = e.run(&mut NoObserver).unwrap();
    let first = full.first_iteration_below(1e-3).expect("the paper run gets below 1e-3 m");
    e.simulation.stop_below_m = Some(1e-3);
    let report = e.run(&mut NoObserver).unwrap();
    let c = report.converged.expect("converged");
    assert_eq!(c.iteration, first);
    assert!(c.error_rms < 1e-3 && c.tolerance_m.to_bits() == 1e-3f64.to_bits(), "{c:?}");
    assert!(!report.diverged() && report.stop.is_none());
    assert_eq!(report.iterations.len(), first + 1);
    // The iterations it ran are the full run's, bit for bit.
    assert_eq!(report.iterations[..], full.iterations[..=first]);
    assert!(full.converged.is_none());
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        e.simulation.stop_below_m = Some(bad);
        assert!(e.run(&mut NoObserver).is_err(), "{bad}");
    }
}
