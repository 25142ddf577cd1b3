//! The execution sweep on the validating device: every permutation of the library pack is
//! drawn or dispatched once under the street corner's lighting, every output is read back, no
//! float output holds NaN or Inf, and the validation layer reports nothing.

mod common;
mod support;

use std::sync::Arc;

use downpour_runtime::sweep::execute_all;

#[test]
fn every_permutation_of_the_library_executes_and_writes_finite_values() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let scene = support::street_scene(dir.path(), "sweep");
    let device = common::validating_device();

    let report = execute_all(&device, Arc::clone(&pack), &scene).unwrap_or_else(|e| panic!("{e}"));
    let n = pack.manifest.permutations.len();
    eprint!("{report}");
    // The report is printed above; the assertions only say which of its lines failed.
    assert!(report.failures.is_empty(), "{} failure(s)", report.failures.len());
    assert_eq!(report.executed_total(), n, "permutations executed");
    assert_eq!(report.non_finite(), 0, "NaN or Inf values");
    for pass in ["main", "depth", "reflection", "post", "simulate"] {
        assert!(report.executed.keys().any(|(_, p)| p == pass), "no {pass} permutation executed");
    }
    // The compute kernels write f32 lattices and the scene passes D32 depth: the scan saw floats.
    assert!(report.float_values > 0, "no float output was scanned");
    eprintln!("executed {} of {n} permutations", report.executed_total());

    common::finish(device);
}
