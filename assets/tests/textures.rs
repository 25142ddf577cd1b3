//! The street textures under `materials/street/textures/` are exactly what the generator
//! writes, and each has the pattern it is for: the brick bond's period along and across the
//! courses, the cobblestones' gaps and crowns, the asphalt's speckles and seams, vertical rain
//! streaks, clustered paint chips, the granite's chisel marks, the grate's bars; every normal
//! map decodes to unit vectors about +z, and nothing shows a seam where the tile wraps.
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test textures` rewrites them; look at them
//! (and a render of the ToyShop corner) before committing.

use std::path::PathBuf;
use std::sync::OnceLock;

use downpour_assets::textures::{self, Encoding, Texture, BRICKS_PER_METRE, COURSES_PER_METRE, LUGS_PER_METRE, SIZE};

fn materials_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../materials")
}

/// Every street texture, generated once for all the tests.
fn all() -> &'static [Texture] {
    static TEXTURES: OnceLock<Vec<Texture>> = OnceLock::new();
    TEXTURES.get_or_init(textures::street_textures)
}

fn find(name: &str) -> &'static Texture {
    all().iter().find(|t| t.name == name).unwrap_or_else(|| panic!("no texture `{name}`"))
}

/// Channel `c` of every texel, 0..1.
fn channel(t: &Texture, c: usize) -> Vec<f64> {
    let n = t.encoding.channels();
    t.texels.chunks_exact(n).map(|p| f64::from(p[c]) / 255.0).collect()
}

/// Luminance of the encoded values (Rec. 709 weights), 0..1.
fn luminance(t: &Texture) -> Vec<f64> {
    let [r, g, b] = [0, 1, 2].map(|c| channel(t, c));
    (0..r.len()).map(|i| 0.2126 * r[i] + 0.7152 * g[i] + 0.0722 * b[i]).collect()
}

/// Normalised autocorrelation at the offset (dx, dy), wrapping round the tile.
fn autocorrelation(v: &[f64], dx: usize, dy: usize) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let variance: f64 = v.iter().map(|x| (x - mean).powi(2)).sum();
    let mut sum = 0.0;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let shifted = v[(y + dy) % SIZE * SIZE + (x + dx) % SIZE];
            sum += (v[y * SIZE + x] - mean) * (shifted - mean);
        }
    }
    sum / variance
}

/// The lag in `lags` with the largest autocorrelation along x (`along_x`) or y.
fn peak(v: &[f64], lags: std::ops::RangeInclusive<usize>, along_x: bool) -> (usize, f64) {
    lags.map(|l| (l, if along_x { autocorrelation(v, l, 0) } else { autocorrelation(v, 0, l) }))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
}

fn fraction(v: &[f64], keep: impl Fn(f64) -> bool) -> f64 {
    v.iter().filter(|&&x| keep(x)).count() as f64 / v.len() as f64
}

#[test]
fn the_committed_textures_are_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        textures::write_all(&materials_dir()).expect("write the street textures");
    }
    for t in all() {
        let path = materials_dir().join(t.library_path());
        let committed = std::fs::read(&path)
            .unwrap_or_else(|e| panic!("{} is committed ({e}); run with DOWNPOUR_BLESS=1", path.display()));
        eprintln!("{:<22} {:6} bytes", t.name, committed.len());
        assert!(committed == t.png().unwrap(), "{} differs from the generator's output", path.display());
    }
}

#[test]
fn every_texture_is_a_street_materials_default() {
    let materials: Vec<String> = std::fs::read_dir(materials_dir().join("street"))
        .expect("materials/street")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    for t in all() {
        let default = format!("default = \"{}\"", t.library_path());
        assert!(materials.iter().any(|m| m.contains(&default)), "no street material defaults to {}", t.library_path());
    }
}

#[test]
fn every_texture_is_square_and_tiles_without_a_seam() {
    for t in all() {
        let n = t.encoding.channels();
        assert_eq!(t.texels.len(), SIZE * SIZE * n, "{}", t.name);
        let mut worst: f64 = 0.0;
        for c in 0..n {
            let v = channel(t, c);
            // Mean absolute difference between column a and column b (or rows).
            let columns =
                |a: usize, b: usize| (0..SIZE).map(|y| (v[y * SIZE + a] - v[y * SIZE + b]).abs()).sum::<f64>();
            let rows = |a: usize, b: usize| (0..SIZE).map(|x| (v[a * SIZE + x] - v[b * SIZE + x]).abs()).sum::<f64>();
            for (what, step) in [("column", &columns as &dyn Fn(usize, usize) -> f64), ("row", &rows)] {
                let interior: Vec<f64> = (0..SIZE - 1).map(|i| step(i, i + 1)).collect();
                let seam = step(SIZE - 1, 0);
                let mean = interior.iter().sum::<f64>() / interior.len() as f64;
                let largest = interior.iter().cloned().fold(0.0, f64::max);
                // Patterns aligned with the tile (courses, grooves) put one pair of each phase
                // at the seam: it may be a little over the largest interior pair by chance.
                assert!(
                    seam <= 1.25 * largest,
                    "{} channel {c}: {what} 255 to 0 differs by {seam:.2}, interior neighbours by {mean:.2} on average, {largest:.2} at most",
                    t.name
                );
                worst = worst.max(seam / mean);
            }
        }
        eprintln!("{:<22} seam / mean interior neighbours at most {worst:.2}", t.name);
    }
}

#[test]
fn normal_maps_decode_to_unit_vectors_about_the_surface_normal() {
    for t in all().iter().filter(|t| t.encoding == Encoding::Normal) {
        let [x, y, z] = [0, 1, 2].map(|c| channel(t, c).into_iter().map(|v| 2.0 * v - 1.0).collect::<Vec<_>>());
        let mut mean = [0.0; 3];
        for i in 0..x.len() {
            let len = (x[i] * x[i] + y[i] * y[i] + z[i] * z[i]).sqrt();
            assert!((len - 1.0).abs() < 0.02, "{}: texel {i} decodes to length {len}", t.name);
            assert!(z[i] > 0.0, "{}: texel {i} points into the surface", t.name);
            mean = [mean[0] + x[i], mean[1] + y[i], mean[2] + z[i]];
        }
        let mean = mean.map(|m| m / x.len() as f64);
        eprintln!("{:<16} mean normal ({:+.3}, {:+.3}, {:.3})", t.name, mean[0], mean[1], mean[2]);
        assert!(mean[0].abs() < 0.02 && mean[1].abs() < 0.02 && mean[2] > 0.85, "{}: mean normal {mean:?}", t.name);
    }
}

/// How much `v` changes from each texel to the next along x (`along_x`) or y, wrapping: the
/// edges of a pattern, whatever the tones on either side.
fn edges(v: &[f64], along_x: bool) -> Vec<f64> {
    (0..SIZE * SIZE)
        .map(|i| {
            let (x, y) = (i % SIZE, i / SIZE);
            let next = if along_x { y * SIZE + (x + 1) % SIZE } else { (y + 1) % SIZE * SIZE + x };
            (v[next] - v[i]).abs()
        })
        .collect()
}

#[test]
fn the_brick_albedo_repeats_at_the_brick_length_and_the_course_height() {
    let lum = luminance(find("brick_albedo"));
    let length = SIZE / BRICKS_PER_METRE as usize;
    let course = SIZE as f64 / f64::from(COURSES_PER_METRE);
    // Each brick has its own tone, so the joints show in the luminance's edges: the head joints
    // in its steps along x, the bed joints in its steps along y. Their largest autocorrelation
    // between ¾ and 1¼ of a brick (of a course) is a peak there, not the falling edge at the
    // near end of the range; at half a brick the head joints of alternate courses are offset.
    let (head, bed) = (edges(&lum, true), edges(&lum, false));
    let (along, r_along) = peak(&head, 3 * length / 4..=5 * length / 4, true);
    let (across, r_across) = peak(&bed, (0.75 * course) as usize..=(1.25 * course) as usize, false);
    let half = autocorrelation(&head, length / 2, 0);
    eprintln!(
        "brick: joints repeat along x at {along} texels ({r_along:.3}; {half:.3} at half a brick), along y at {across} ({r_across:.3})"
    );
    assert_eq!(along, length, "the bond repeats along x every {along} texels");
    assert!((across as f64 - course).abs() <= 1.0, "the courses repeat every {across} texels, not {course:.1}");
    assert!(r_along > 0.3 && r_across > 0.3, "weak joints: {r_along:.3} along x, {r_across:.3} along y");
    assert!(r_along > half + 0.1, "alternate courses are not offset: {r_along:.3} at a brick, {half:.3} at half");
}

#[test]
fn the_rain_streaks_run_down_the_wall() {
    let wet = channel(find("brick_rain_streaks"), 0);
    let step = |dx: usize, dy: usize| {
        (0..SIZE * SIZE)
            .map(|i| (wet[i] - wet[(i / SIZE + dy) % SIZE * SIZE + (i % SIZE + dx) % SIZE]).abs())
            .sum::<f64>()
    };
    let (across, down) = (step(1, 0), step(0, 1));
    let (dry, soaked) = (fraction(&wet, |w| w < 0.3), fraction(&wet, |w| w > 0.7));
    eprintln!(
        "rain streaks: across/down variation {:.2}; {:.1} % sheltered, {:.1} % wet",
        across / down,
        100.0 * dry,
        100.0 * soaked
    );
    assert!(across > 3.0 * down, "streaks vary across by {across:.1}, down by {down:.1}");
    assert!(dry > 0.1 && soaked > 0.03, "{dry:.3} sheltered, {soaked:.3} wet");
}

#[test]
fn the_cobblestones_have_mortar_gaps_and_crowns() {
    let height = channel(find("cobble_height"), 0);
    let (gap, crown) = (fraction(&height, |h| h < 0.05), fraction(&height, |h| h > 0.75));
    // Stones and their tones change at the gaps: the albedo is darker there.
    let lum = luminance(find("cobble_albedo"));
    let mean_where = |keep: &dyn Fn(f64) -> bool| {
        let picked: Vec<f64> = (0..lum.len()).filter(|&i| keep(height[i])).map(|i| lum[i]).collect();
        picked.iter().sum::<f64>() / picked.len() as f64
    };
    let (dirt, stone) = (mean_where(&|h| h < 0.05), mean_where(&|h| h > 0.75));
    eprintln!(
        "cobblestones: {:.1} % gap, {:.1} % crown; albedo {dirt:.2} in the gaps, {stone:.2} on the crowns",
        100.0 * gap,
        100.0 * crown
    );
    assert!((0.05..0.35).contains(&gap), "{gap:.3} of the texels are gap");
    assert!(crown > 0.3, "{crown:.3} of the texels are crown");
    assert!(dirt < stone - 0.1, "gaps {dirt:.2}, crowns {stone:.2}");
}

#[test]
fn the_asphalt_has_light_aggregate_and_dark_seams() {
    let lum = luminance(find("asphalt_albedo"));
    let median = {
        let mut sorted = lum.clone();
        sorted.sort_by(f64::total_cmp);
        sorted[sorted.len() / 2]
    };
    let (bright, dark) = (fraction(&lum, |l| l > median + 0.15), fraction(&lum, |l| l < median - 0.2));
    eprintln!("asphalt: median {median:.2}, {:.1} % bright speckle, {:.1} % dark seam", 100.0 * bright, 100.0 * dark);
    assert!((0.01..0.15).contains(&bright), "{bright:.3} bright texels");
    assert!((0.005..0.1).contains(&dark), "{dark:.3} dark texels");
}

#[test]
fn the_paint_chips_are_small_and_clustered() {
    let bare = channel(find("paint_chipping"), 0);
    let total = fraction(&bare, |b| b > 0.5);
    // Per 32² block: a uniform scatter of chips would give every block about the same share.
    let block = 32;
    let shares: Vec<f64> = (0..(SIZE / block).pow(2))
        .map(|b| {
            let (bx, by) = (b % (SIZE / block) * block, b / (SIZE / block) * block);
            let n = (0..block * block).filter(|i| bare[(by + i / block) * SIZE + bx + i % block] > 0.5).count();
            n as f64 / (block * block) as f64
        })
        .collect();
    let mean = shares.iter().sum::<f64>() / shares.len() as f64;
    let sd = (shares.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / shares.len() as f64).sqrt();
    let empty = fraction(&shares, |s| s == 0.0);
    eprintln!(
        "paint: {:.1} % bare; block shares vary by {:.2} of their mean, {:.0} % of blocks intact",
        100.0 * total,
        sd / mean,
        100.0 * empty
    );
    assert!((0.01..0.1).contains(&total), "{total:.3} bare");
    assert!(sd > mean && empty > 0.25, "chips are not clustered: sd {sd:.3}, mean {mean:.3}, {empty:.2} empty");
}

#[test]
fn the_granite_is_speckled_and_chiselled_along_u() {
    let lum = luminance(find("granite_albedo"));
    let (dark, light) = (fraction(&lum, |l| l < 0.45), fraction(&lum, |l| l > 0.9));
    let normal = find("granite_normal");
    let slope = |c: usize| channel(normal, c).iter().map(|v| (2.0 * v - 1.0).abs()).sum::<f64>();
    let (across, along) = (slope(1), slope(0));
    eprintln!(
        "granite: {:.1} % dark and {:.1} % light crystals; chisel slopes across/along {:.1}",
        100.0 * dark,
        100.0 * light,
        across / along
    );
    assert!(dark > 0.1 && light > 0.1, "{dark:.3} dark, {light:.3} light");
    assert!(across > 2.0 * along, "the marks do not run along u: |n.y| {across:.1}, |n.x| {along:.1}");
}

#[test]
fn the_grate_repeats_its_bars() {
    let n = channel(find("grate_normal"), 0);
    let repeat = 2 * SIZE / LUGS_PER_METRE as usize;
    let (lag, r) = peak(&n, 4..=repeat + repeat / 2, true);
    eprintln!("grate: normal x repeats along x at {lag} texels ({r:.3})");
    assert_eq!(lag, repeat, "the bars repeat every {lag} texels");
    assert!(r > 0.5, "{r:.3}");
}

#[test]
fn the_toys_albedo_is_near_white() {
    let lum = luminance(find("toy_albedo"));
    let (lo, mean) = (lum.iter().cloned().fold(1.0, f64::min), lum.iter().sum::<f64>() / lum.len() as f64);
    eprintln!("toys: albedo from {lo:.2}, mean {mean:.2}");
    assert!(lo > 0.75 && mean > 0.85 && mean < 0.99, "from {lo:.2}, mean {mean:.2}");
}
