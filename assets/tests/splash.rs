//! The splash flipbook under `materials/rain/` is exactly what the generator writes, and it plays
//! a splash: it stands on the cell's bottom row, grows, reaches its widest and highest in the
//! middle frames and fades out by the last, inside a transparent border.
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test splash` rewrites it; look at it before
//! committing.

use std::path::PathBuf;

use downpour_assets::splash::{self, atlas_size, BORDER, CELL, COLUMNS, FRAMES};

fn materials_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../materials")
}

#[test]
fn the_committed_flipbook_is_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        splash::write_flipbook(&materials_dir()).expect("write the flipbook");
    }
    let committed = std::fs::read(materials_dir().join("rain/splash_flipbook.png"))
        .expect("materials/rain/splash_flipbook.png is committed; run with DOWNPOUR_BLESS=1");
    assert!(committed == splash::flipbook_png().unwrap(), "splash_flipbook.png differs from the generator's output");
}

/// Per frame: total coverage, the highest covered row (texels above the surface) and whether
/// anything touches the border.
fn frames() -> Vec<(f64, u32, bool)> {
    let texels = splash::flipbook();
    let (w, _) = atlas_size();
    (0..FRAMES)
        .map(|f| {
            let (cx, cy) = ((f % COLUMNS) * CELL, (f / COLUMNS) * CELL);
            let (mut sum, mut top, mut border) = (0.0, 0, false);
            for y in 0..CELL {
                for x in 0..CELL {
                    let a = texels[((cy + y) * w + cx + x) as usize][1];
                    if a == 0 {
                        continue;
                    }
                    sum += f64::from(a) / 255.0;
                    top = top.max(CELL - 1 - y);
                    border |= x < BORDER || y < BORDER || x >= CELL - BORDER || y >= CELL - BORDER;
                }
            }
            (sum, top, border)
        })
        .collect()
}

#[test]
fn the_flipbook_plays_a_splash_that_rises_and_fades_on_the_surface() {
    let frames = frames();
    for (f, (sum, top, border)) in frames.iter().enumerate() {
        eprintln!("frame {f:2}: coverage {sum:7.1} texels, top {top:2} texels above the surface");
        assert!(!border, "frame {f} draws into its transparent border");
    }
    let coverage: Vec<f64> = frames.iter().map(|f| f.0).collect();
    let widest = (0..FRAMES as usize).max_by(|&a, &b| coverage[a].total_cmp(&coverage[b])).unwrap();
    assert!((3..12).contains(&widest), "the splash is largest in frame {widest}: {coverage:?}");
    assert!(coverage[0] > 0.0, "the first frame is empty");
    assert!(coverage[0] < 0.6 * coverage[widest], "the splash does not grow: {coverage:?}");
    let last = coverage[FRAMES as usize - 1];
    assert!(last < 0.25 * coverage[widest], "the splash does not fade out: {coverage:?}");
    // It rises well above the surface in the middle, and while the crown stands (the first ten
    // frames) it stands on the surface: water within a few texels of the impact row (8 % of the
    // frame's height up, to leave room below for the near side of the base ring).
    let highest = frames.iter().map(|f| f.1).max().unwrap();
    assert!(highest > CELL / 3, "the splash never rises above {highest} texels");
    let texels = splash::flipbook();
    let (w, _) = atlas_size();
    let inner = CELL - 2 * BORDER;
    for f in 0..10 {
        let (cx, cy) = ((f % COLUMNS) * CELL, (f / COLUMNS) * CELL);
        let impact = cy + BORDER + inner - 1 - (0.08 * inner as f32) as u32;
        let on_surface =
            (impact - 3..=impact + 3).any(|row| (cx..cx + CELL).any(|x| texels[(row * w + x) as usize][1] > 32));
        assert!(on_surface, "frame {f} does not stand on the surface");
    }
}
