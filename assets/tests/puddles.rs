//! The road's puddle depth map under `scenes/toyshop/textures/` is exactly what the generator
//! writes, and it has puddles where they are placed and dry road elsewhere.
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test puddles` rewrites it; look at it
//! before committing.

use std::path::PathBuf;

use downpour_assets::puddles::{self, depth_at, PUDDLE_MAP_SIZE};

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

#[test]
fn the_committed_puddle_map_is_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        puddles::write_road_puddles(&scenes_dir()).expect("write the puddle map");
    }
    let committed = std::fs::read(scenes_dir().join("toyshop/textures/road_puddles.png"))
        .expect("scenes/toyshop/textures/road_puddles.png is committed; run with DOWNPOUR_BLESS=1");
    assert!(committed == puddles::road_puddles_png().unwrap(), "road_puddles.png differs from the generator's output");
}

#[test]
fn the_map_has_deep_puddles_and_dry_road() {
    let road = downpour_assets::toyshop::toyshop_meshes().into_iter().find(|m| m.name == "road").unwrap();
    let map = puddles::depth_map(&road, PUDDLE_MAP_SIZE);
    let deep = map.iter().filter(|&&v| v > 200).count();
    let dry = map.iter().filter(|&&v| v == 0).count();
    assert!(deep > 50, "{deep} deep texels");
    assert!(dry > map.len() / 2, "{dry} dry texels of {}", map.len());
    assert!(depth_at(0.5, -1.2) > 0.99 && depth_at(12.0, 3.5) == 0.0);
}
