//! The composite rain's rainfall tile under `materials/rain/` is exactly what the generator
//! writes, and it is rain: sparse streaks, long down the tile and thin across it, whose slope
//! channel is the normal of their cross-section, in two independent patterns, tiling without a
//! seam.
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test rainfall` rewrites it; look at it
//! before committing.

use std::path::PathBuf;

use downpour_assets::rainfall::{self, RAINFALL_SIZE, SLOPE_SCALE, SLOPE_ZERO};

fn materials_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../materials")
}

const N: usize = RAINFALL_SIZE as usize;

/// Channel `c` of the committed encoding as floats: coverage 0..1, or the premultiplied slope.
fn channel(texels: &[[u8; 4]], c: usize) -> Vec<f64> {
    texels
        .iter()
        .map(|t| {
            let v = f64::from(t[c]);
            if c % 2 == 0 {
                v / 255.0
            } else {
                (v - f64::from(SLOPE_ZERO)) / f64::from(SLOPE_SCALE)
            }
        })
        .collect()
}

/// Normalised autocorrelation at the offset (dx, dy), wrapping round the tile.
fn autocorrelation(v: &[f64], dx: usize, dy: usize) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let variance: f64 = v.iter().map(|x| (x - mean).powi(2)).sum();
    let mut sum = 0.0;
    for y in 0..N {
        for x in 0..N {
            sum += (v[y * N + x] - mean) * (v[((y + dy) % N) * N + (x + dx) % N] - mean);
        }
    }
    sum / variance
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn the_committed_rainfall_tile_is_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        rainfall::write_rainfall(&materials_dir()).expect("write the rainfall tile");
    }
    let committed = std::fs::read(materials_dir().join("rain/rainfall.png"))
        .expect("materials/rain/rainfall.png is committed; run with DOWNPOUR_BLESS=1");
    assert!(committed == rainfall::rainfall_png().unwrap(), "rainfall.png differs from the generator's output");
}

#[test]
fn the_tile_is_sparse_streaks_down_its_length() {
    let texels = rainfall::rainfall();
    assert_eq!(texels.len(), N * N);
    for c in [0, 2] {
        let coverage = channel(&texels, c);
        let mean = coverage.iter().sum::<f64>() / coverage.len() as f64;
        let wet = coverage.iter().filter(|v| **v > 0.1).count() as f64 / coverage.len() as f64;
        let down = autocorrelation(&coverage, 0, 8);
        let across = autocorrelation(&coverage, 3, 0);
        eprintln!(
            "channel {c}: mean coverage {mean:.3}, {:.1}% of texels above 0.1, autocorrelation \
             8 texels down {down:.3}, 3 across {across:.3}",
            100.0 * wet
        );
        // Heavy rain, not a sheet of water: a few percent of the tile, streaks everywhere.
        assert!((0.02..0.15).contains(&mean), "mean coverage {mean:.3}");
        assert!((0.05..0.4).contains(&wet), "{:.1}% of the texels are wet", 100.0 * wet);
        // Streaks 20 to 80 texels long and two to four wide.
        assert!(down > 0.6, "streaks run down the tile: autocorrelation {down:.3}");
        assert!(across < 0.15, "streaks are thin across it: autocorrelation {across:.3}");
    }
    // The two patterns are different drops.
    let r = correlation(&channel(&texels, 0), &channel(&texels, 2));
    assert!(r.abs() < 0.05, "the two patterns correlate: {r:.3}");
}

#[test]
fn the_slope_channel_is_the_normal_across_each_streak() {
    let texels = rainfall::rainfall();
    for c in [0, 2] {
        let coverage = channel(&texels, c);
        let slope = channel(&texels, c + 1);
        // A flat texel where there is no water, and never more slope than water.
        for (i, (&cov, &m)) in coverage.iter().zip(&slope).enumerate() {
            assert!(m.abs() <= cov + 1.5 / f64::from(SLOPE_SCALE), "texel {i}: slope {m:.3} over coverage {cov:.3}");
        }
        // The normal of a ridge points away from its axis: to the right where the coverage
        // falls to the right, so the slope runs against the coverage's gradient across.
        let gradient: Vec<f64> = (0..N * N)
            .map(|i| coverage[(i / N) * N + (i % N + 1) % N] - coverage[(i / N) * N + (i % N + N - 1) % N])
            .collect();
        let r = correlation(&slope, &gradient);
        let mean = slope.iter().sum::<f64>() / slope.len() as f64;
        eprintln!("channel {}: slope against the coverage gradient {r:.3}, mean slope {mean:.4}", c + 1);
        assert!(r < -0.6, "slope and the coverage's gradient across: correlation {r:.3}");
        // Both sides of every streak: the slopes cancel over the tile.
        assert!(mean.abs() < 0.002, "mean slope {mean:.4}");
    }
}

/// The tile is periodic: the same streaks moved by half a tile, down and across, draw the
/// same tile rolled by half a tile. A generator that clipped streaks at the tile's edges (or
/// blurred without wrapping) would draw the moved ones cut where the originals are whole.
#[test]
fn the_tile_wraps_without_a_seam() {
    let half = N / 2;
    for p in 0..rainfall::PATTERNS {
        let original = rainfall::pattern(p);
        let moved: Vec<_> = rainfall::streaks(p)
            .into_iter()
            .map(|s| rainfall::Streak {
                x: (s.x + half as f32) % RAINFALL_SIZE as f32,
                top: (s.top + half as f32) % RAINFALL_SIZE as f32,
                ..s
            })
            .collect();
        let rolled = rainfall::draw(&moved);
        let mut worst = 0.0f32;
        for y in 0..N {
            for x in 0..N {
                let (a, b) = (original[y * N + x], rolled[((y + half) % N) * N + (x + half) % N]);
                worst = worst.max((a.0 - b.0).abs()).max((a.1 - b.1).abs());
            }
        }
        eprintln!("pattern {p}: moved by half a tile, the largest difference is {worst:.2e}");
        assert!(worst < 1e-3, "pattern {p}: the tile does not wrap (difference {worst:.4})");
    }
    // And the seam between the last row and the first is as smooth as any two neighbours.
    let v = channel(&rainfall::rainfall(), 0);
    let step = |a: usize, b: usize| (0..N).map(|x| (v[a * N + x] - v[b * N + x]).abs()).sum::<f64>() / N as f64;
    let near = (0..N - 1).map(|a| step(a, a + 1)).fold(0.0, f64::max);
    let seam = step(N - 1, 0);
    assert!(seam <= near, "the seam steps {seam:.4}, neighbouring rows at most {near:.4}");
}

#[test]
fn two_generations_are_identical() {
    assert!(rainfall::rainfall() == rainfall::rainfall());
    // Every streak lies inside the tile's coordinates (they wrap, they do not leave it).
    for s in rainfall::streaks(0).iter().chain(&rainfall::streaks(1)) {
        assert!((0.0..RAINFALL_SIZE as f32).contains(&s.x) && (0.0..RAINFALL_SIZE as f32).contains(&s.top), "{s:?}");
    }
}
