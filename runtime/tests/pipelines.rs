//! Every shader runs: each permutation of the full material library (plus the fixture
//! post-processing materials) becomes a pipeline on the validating device, with the pass's
//! attachment formats, and the Khronos validation layer reports nothing.

mod common;
mod support;

use std::sync::Arc;

use downpour_runtime::shaders::{PassTargets, PipelineDesc, PipelineLibrary, HDR_FORMAT};
use downpour_runtime::vulkan::{CacheOrigin, PipelineCache};

#[test]
fn every_permutation_of_the_library_creates_a_pipeline() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let device = common::validating_device();
    let cache_path = dir.path().join("pipelines.bin");
    let cache = PipelineCache::load(&device, &cache_path).expect("pipeline cache");
    assert_eq!(cache.origin(), &CacheOrigin::Empty);
    let mut library = PipelineLibrary::new(Arc::clone(&pack), Some(cache));

    let mut passes = std::collections::BTreeMap::<String, usize>::new();
    for entry in &pack.manifest.permutations {
        let targets = library.default_targets(entry).expect("targets");
        if entry.pass == "post" {
            let PassTargets::Graphics { color, .. } = targets else { panic!("post is graphics") };
            // Post permutations default to the HDR target; a frame pass names its own format.
            assert_eq!(color, Some(HDR_FORMAT), "{}", entry.material);
        }
        library
            .pipeline(&device, PipelineDesc { key: entry.key, targets })
            .unwrap_or_else(|e| panic!("{}/{} {:?}: {e}", entry.material, entry.pass, entry.axes));
        *passes.entry(entry.pass.clone()).or_default() += 1;
    }
    assert_eq!(library.pipeline_count(), pack.manifest.permutations.len());
    for pass in ["main", "depth", "reflection", "post"] {
        assert!(passes.get(pass).copied().unwrap_or(0) > 0, "no {pass} permutations: {passes:?}");
    }

    // The persistent cache round-trips: a second device sees a cache for itself.
    library.cache().expect("cache").save(&cache_path).expect("save cache");
    let reloaded = PipelineCache::load(&device, &cache_path).expect("reload");
    assert!(matches!(reloaded.origin(), CacheOrigin::Loaded { .. }), "{:?}", reloaded.origin());

    drop((library, reloaded));
    common::finish(device);
}
