//! The glow's GPU time at each of its `passes`: the plane test scene
//! (`scenes/test_plane/scene.toml`, one lit plane) with the library's glow turned on, rendered
//! by the runtime at each setting, and the per-pass timestamps read back. The glow's passes are
//! fullscreen, so their cost is the output size's and not the scene's; a small scene keeps the
//! rest of the frame cheap. The scene's pack is built once (through the report's shader cache)
//! with the most passes, which reach the same materials as every other setting.

use std::path::Path;
use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{EffectUse, Scene, SceneValue};
use downpour_dsl::scene_parse::load_scene;
use downpour_runtime::render::RenderOutput;
use downpour_runtime::vulkan::Device;

use crate::reflections::render::{render, scene_pack};
use crate::report::ReportError;

/// The scene, relative to the repository.
pub const SCENE_FILE: &str = "scenes/test_plane/scene.toml";
/// The effect.
pub const EFFECT: &str = "glow";

/// The test scene with the glow on at `passes`.
pub fn glow_scene(root: &Path, passes: u32) -> Result<Scene, ReportError> {
    let mut scene = load_scene(&root.join(SCENE_FILE)).map_err(ReportError::Shader)?;
    scene.effects.retain(|e| e.name != EFFECT);
    scene.effects.push(EffectUse {
        name: EFFECT.to_owned(),
        span: 0..0,
        params: vec![("passes".to_owned(), SceneValue::Int(i64::from(passes)), 0..0)],
        keys: Vec::new(),
    });
    Ok(scene)
}

/// The glow's cost at one `passes`: GPU milliseconds a frame, each the smallest over the
/// sweeps of the median over the frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlowCost {
    pub passes: u32,
    /// The Kawase passes together.
    pub blur_ms: f64,
    /// Every pass of the effect (downsample, blur, mix, combine).
    pub effect_ms: f64,
    /// The effect's device bytes.
    pub bytes: u64,
}

fn blur_ms(o: &RenderOutput) -> Option<f64> {
    let prefix = format!("{EFFECT}.kawase_");
    let times: Vec<f64> = o.report.passes.iter().filter(|p| p.name.starts_with(&prefix)).map(|p| p.median_ms).collect();
    (!times.is_empty()).then(|| times.iter().sum())
}

/// Renders the scene at each of `settings` in each of `sweeps` sweeps, `frames` frames at
/// `size`; `None` for every setting on a device without timestamps.
pub fn glow_costs(
    device: &Device,
    root: &Path,
    settings: &[u32],
    sweeps: u32,
    frames: u32,
    size: [u32; 2],
) -> Result<Vec<Option<GlowCost>>, ReportError> {
    let most = settings.iter().copied().max().unwrap_or(4);
    let pack: Arc<Pack> = scene_pack(root, &glow_scene(root, most)?, "post-glow")?;
    let mut best: Vec<Option<GlowCost>> = vec![None; settings.len()];
    for _ in 0..sweeps.max(1) {
        for (i, &passes) in settings.iter().enumerate() {
            let output = render(device, root, &glow_scene(root, passes)?, &pack, frames, size)?;
            let effect = output.report.effects.iter().find(|e| e.name == EFFECT);
            let (Some(blur), Some(effect)) = (blur_ms(&output), effect) else { continue };
            let cost = GlowCost { passes, blur_ms: blur, effect_ms: effect.gpu_ms_median, bytes: effect.bytes };
            best[i] = Some(match best[i] {
                Some(b) => GlowCost {
                    blur_ms: b.blur_ms.min(cost.blur_ms),
                    effect_ms: b.effect_ms.min(cost.effect_ms),
                    ..cost
                },
                None => cost,
            });
        }
    }
    Ok(best)
}
