//! Builds interrupted and builds at once. A build killed (SIGKILL, no chance to clean up) at a
//! spread of moments from its start to its end leaves at its output the pack that was there,
//! byte for byte, or the whole new one, never a torn file or one that loads wrong; the cache it
//! leaves half filled serves the next build, which writes the same bytes as an uninterrupted
//! one. Two builds sharing one cache at once, to two outputs or to the same one, both succeed
//! and write those bytes too.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::bin;
use downpour_dsl::pack::Pack;

/// What the output holds before each killed build.
const OLD: &str = "scenes/test_plane/scene.toml";
/// What each killed build writes: 19 permutations, about a second of compiling here.
const NEW: &str = "scenes/rain/scene.toml";
/// Kills at moments spread over a cold build; three more as the pack is being written, three
/// as the output changes.
const TIMED: u32 = 10;

fn build(scene: &str, out: &Path, cache: &Path) -> Command {
    let mut cmd = Command::new(bin());
    cmd.args(["build", "--scene", scene, "--jobs", "2", "--out"]).arg(out).arg("--cache").arg(cache);
    cmd.stdout(Stdio::null()).stderr(Stdio::piped());
    cmd
}

fn build_ok(scene: &str, out: &Path, cache: &Path) -> Vec<u8> {
    let output = build(scene, out, cache).output().unwrap();
    assert!(output.status.success(), "{scene}: {}", String::from_utf8_lossy(&output.stderr));
    fs::read(out).unwrap()
}

/// A fraction in [0, 1) from a counter: the moments' jitter, the same every run.
fn jitter(i: u32) -> f64 {
    let h = blake3::hash(&i.to_le_bytes());
    f64::from(u32::from_le_bytes(h.as_bytes()[..4].try_into().unwrap())) / 4_294_967_296.0
}

fn wait_ok(mut child: Child, what: &str) {
    let status = child.wait().unwrap();
    assert!(status.success(), "{what} failed: {status}");
}

/// When a killed build is killed.
#[derive(Clone, Copy, Debug)]
enum Moment {
    /// This long after it starts.
    After(Duration),
    /// As soon as a file of its own appears beside the output (its temporary pack, being
    /// written).
    Writing,
    /// As soon as the output differs from what was there (a writer that wrote in place would
    /// be caught half way).
    Changed,
}

/// Polls (every half millisecond, at most `limit`) until `ready`, then kills `child`.
fn kill_when(child: &mut Child, limit: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while start.elapsed() < limit && !ready() {
        if child.try_wait().unwrap().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    let _ = child.kill();
}

#[test]
fn a_build_killed_at_any_moment_leaves_the_old_pack_or_the_whole_new_one() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| -> PathBuf { dir.path().join(name) };
    let old = build_ok(OLD, &path("old.pack"), &path("cache-old"));
    let start = Instant::now();
    let new = build_ok(NEW, &path("new.pack"), &path("cache-new"));
    let cold = start.elapsed();
    let out = path("out.pack");
    let mut moments: Vec<Moment> =
        (0..TIMED).map(|i| Moment::After(cold.mul_f64((f64::from(i) + jitter(i)) / f64::from(TIMED) * 1.1))).collect();
    moments.extend([Moment::Writing, Moment::Changed].iter().flat_map(|m| [*m; 3]));
    let (mut kept_old, mut finished) = (0, 0);
    for (i, moment) in moments.iter().enumerate() {
        fs::write(&out, &old).unwrap();
        // A fresh cache each time, so every moment of a cold build is reachable: the start,
        // the compiles, the cache writes and the pack's.
        let cache = path(&format!("cache-{i}"));
        let before: Vec<_> = fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        let mut child = build(NEW, &out, &cache).spawn().unwrap();
        match *moment {
            Moment::After(at) => {
                std::thread::sleep(at);
                let _ = child.kill();
            }
            Moment::Writing => kill_when(&mut child, cold * 10, || {
                fs::read_dir(dir.path()).unwrap().any(|e| {
                    let name = e.unwrap().file_name();
                    name.to_string_lossy().starts_with(".out.pack") && !before.contains(&name)
                })
            }),
            Moment::Changed => {
                kill_when(&mut child, cold * 10, || fs::read(&out).map_or(true, |now| now != old));
            }
        }
        let status = child.wait().unwrap();
        let now = fs::read(&out).unwrap();
        let loaded = Pack::from_bytes(&now, "out.pack").unwrap_or_else(|e| panic!("killed {moment:?}: {e}"));
        if now == old {
            kept_old += 1;
        } else {
            assert!(now == new, "killed {moment:?} ({status}): the pack loads but is neither the old nor the new");
            finished += 1;
        }
        assert!(!loaded.modules.is_empty());
        // The cache the killed build left half written is read as it is: what it holds is
        // used, what is torn is a miss, and the pack comes out the same.
        if i % 3 == 2 {
            assert_eq!(build_ok(NEW, &out, &cache), new, "after the kill {moment:?}, its cache built other bytes");
        }
    }
    assert!(kept_old >= TIMED / 2, "only {kept_old} kills came before the pack was written");
    // A build killed while writing leaves its temporary file (hidden, named by its process)
    // beside the output, never anything under the output's name; the next build to that output
    // removes what dead builds left.
    let temporaries = || {
        fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().starts_with(".out.pack."))
            .count()
    };
    let left = temporaries();
    assert_eq!(build_ok(NEW, &out, &path("cache-new")), new);
    assert_eq!(temporaries(), 0, "a completed build left the temporary files of killed ones");
    eprintln!(
        "{} kills over a cold build of {cold:?}: {kept_old} left the old pack, {finished} the new one; \
         {left} temporary files left, removed by the next build",
        moments.len()
    );
}

#[test]
fn two_builds_on_one_cache_at_once_write_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| -> PathBuf { dir.path().join(name) };
    let reference = build_ok(NEW, &path("reference.pack"), &path("cache-reference"));
    // Two builds started together, on one cold cache: both succeed.
    let at_once = |a: &str, b: &str, cache: &Path| {
        let first = build(NEW, &path(a), cache).spawn().unwrap();
        let second = build(NEW, &path(b), cache).spawn().unwrap();
        wait_ok(first, &format!("the build to {a} beside another"));
        wait_ok(second, &format!("the build to {b} beside another"));
    };
    // Two outputs, one cache.
    at_once("a.pack", "b.pack", &path("cache-shared"));
    assert_eq!(fs::read(path("a.pack")).unwrap(), reference, "a build beside another wrote other bytes");
    assert_eq!(fs::read(path("b.pack")).unwrap(), reference, "a build beside another wrote other bytes");
    // One output, another cache.
    let shared = path("cache-same-output");
    at_once("c.pack", "c.pack", &shared);
    assert_eq!(fs::read(path("c.pack")).unwrap(), reference, "two builds to one output tore it");
    // And the caches they filled side by side build it again.
    assert_eq!(build_ok(NEW, &path("d.pack"), &shared), reference);
}
