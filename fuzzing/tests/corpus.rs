//! The fuzz corpus, replayed on stable: every input `scripts/fuzz.sh` kept (the minimised
//! corpus, `fuzz/corpus/TARGET.tar.gz`, and the crashes it found, fixed since, under
//! `fuzz/regressions/TARGET/`) runs through its target's body, so what the fuzzer once found
//! stays found without a nightly toolchain.

use std::path::Path;

use downpour_fuzzing::{read_corpus, repository, TARGETS};

fn regressions(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect();
    files.sort();
    files.into_iter().map(|p| (p.display().to_string(), std::fs::read(&p).unwrap())).collect()
}

#[test]
fn every_corpus_input_runs_through_its_target_without_a_panic() {
    let fuzz = repository().join("fuzz");
    for (name, target) in TARGETS {
        let archive = fuzz.join("corpus").join(format!("{name}.tar.gz"));
        let corpus =
            read_corpus(&archive).unwrap_or_else(|e| panic!("{}: {e}; run scripts/fuzz.sh", archive.display()));
        assert!(corpus.len() >= 20, "target `{name}` has {} corpus inputs; run scripts/fuzz.sh", corpus.len());
        eprintln!("{name}: {} corpus inputs", corpus.len());
        for (input, data) in corpus.iter().chain(&regressions(&fuzz.join("regressions").join(name))) {
            if let Err(panic) = std::panic::catch_unwind(|| target(data)) {
                let why = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
                panic!("{name}: {input} panics: {}", why.unwrap_or_default());
            }
        }
    }
}

/// The forging helpers forge: a pack resealed after a module changed loads past the checksum
/// to the module hash check, and a PNG resealed after a byte of its header changed decodes to
/// the new header.
#[test]
fn resealing_gets_altered_inputs_past_their_checksums() {
    let png = std::fs::read(repository().join("materials/street/textures/asphalt_albedo.png")).unwrap();
    let mut altered = png.clone();
    altered[16 + 3] = 64; // the width's low byte: 256 becomes 320
    assert!(downpour_runtime::scene_gpu::decode_png(Path::new("a.png"), &altered).is_err(), "the CRC catches it");
    let resealed = downpour_fuzzing::reseal_png(&altered).unwrap();
    match downpour_runtime::scene_gpu::decode_png(Path::new("a.png"), &resealed) {
        Ok(p) => assert_eq!(p.width, 320),
        Err(e) => assert!(!e.to_string().contains("CRC"), "resealed, the CRC passes: {e}"),
    }
    assert_eq!(downpour_fuzzing::reseal_png(&png).unwrap(), png, "resealing a sound PNG changes nothing");
}
