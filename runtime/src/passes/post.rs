//! Post-processing of chapter section 3.4: the misty glow (downsample the glow-weighted HDR
//! scene to a quarter in each dimension, four Kawase ping-pong passes with growing offsets,
//! add the result back) and the four-point spline tone map into the sRGB display target.
//!
//! Each pass is a fullscreen material from the pack; the runtime binds the frame-graph
//! targets to the material's texture parameters by name and fills its parameter block from
//! the scene (tone-map spline, exposure) or the pass (Kawase offset).

use downpour_dsl::scene::{ParamOverride, Scene};

use crate::graph::{GraphBuilder, PassDecl, PassId, TargetDesc, TargetId, TargetSize};
use crate::shaders::{DISPLAY_FORMAT, HDR_FORMAT};

/// Fullscreen materials the post passes bind, and the texture parameters they read.
pub const GLOW_DOWNSAMPLE: &str = "glow_downsample";
pub const KAWASE_BLUR: &str = "kawase_blur";
pub const GLOW_COMBINE: &str = "glow_combine";
pub const TONEMAP: &str = "tonemap";

/// The glow buffer is this many times smaller than the frame in each dimension.
pub const GLOW_DIVISOR: u32 = 4;
/// Kawase ping-pong passes (the chapter found four enough).
pub const KAWASE_PASSES: u32 = 4;

/// One fullscreen pass: its material, which targets feed which texture parameters, and its
/// parameter overrides.
#[derive(Clone, Debug)]
pub struct PostPass {
    pub pass: PassId,
    pub name: String,
    pub material: &'static str,
    pub inputs: Vec<(&'static str, TargetId)>,
    pub params: Vec<(String, ParamOverride)>,
}

pub struct PostGraph {
    pub passes: Vec<PostPass>,
    /// The tone-mapped display target.
    pub display: TargetId,
}

fn scalars(name: &str, values: &[f32]) -> (String, ParamOverride) {
    (name.to_owned(), ParamOverride::Scalars(values.iter().map(|&v| f64::from(v)).collect()))
}

/// The tone map's parameters: the scene's spline and exposure, or a straight line (the
/// chapter's advice for a first look) when the scene turns tone mapping off.
pub fn tonemap_params(scene: &Scene) -> Vec<(String, ParamOverride)> {
    let t = &scene.tonemap;
    if scene.effects.tonemap {
        vec![scalars("spline_x", &t.spline_x), scalars("spline_y", &t.spline_y), scalars("exposure", &[t.exposure])]
    } else {
        let line = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0];
        vec![scalars("spline_x", &line), scalars("spline_y", &line), scalars("exposure", &[1.0])]
    }
}

/// Declares the glow chain (when the scene enables glow) and the tone map after `hdr`. With
/// `keep_unused` a scene without glow still declares the chain, but the tone map reads `hdr`:
/// the graph culls the chain's passes and creates its targets only if it keeps unused ones.
pub fn declare(builder: &mut GraphBuilder, hdr: TargetId, scene: &Scene, keep_unused: bool) -> PostGraph {
    let mut passes = Vec::new();
    let mut add = |builder: &mut GraphBuilder,
                   name: String,
                   material: &'static str,
                   inputs: Vec<(&'static str, TargetId)>,
                   params: Vec<(String, ParamOverride)>,
                   output: TargetId| {
        let mut decl = PassDecl::new(name.clone());
        for (_, t) in &inputs {
            decl = decl.sample(*t);
        }
        // Fullscreen passes overwrite every pixel; clearing spares the previous contents a load.
        let pass = builder.pass(decl.color(output, Some([0.0; 4])));
        passes.push(PostPass { pass, name, material, inputs, params });
    };
    let mut scene_color = hdr;
    if scene.effects.glow || keep_unused {
        let quarter = TargetSize::Divided(GLOW_DIVISOR);
        let ping = builder.target(TargetDesc::new("glow a", HDR_FORMAT, quarter));
        let pong = builder.target(TargetDesc::new("glow b", HDR_FORMAT, quarter));
        add(builder, "glow_downsample".into(), GLOW_DOWNSAMPLE, vec![("scene", hdr)], Vec::new(), ping);
        let (mut src, mut dst) = (ping, pong);
        for i in 0..KAWASE_PASSES {
            add(
                builder,
                format!("kawase_{i}"),
                KAWASE_BLUR,
                vec![("source", src)],
                vec![scalars("offset", &[i as f32])],
                dst,
            );
            std::mem::swap(&mut src, &mut dst);
        }
        let combined = builder.target(TargetDesc::new("hdr with glow", HDR_FORMAT, TargetSize::Full));
        add(builder, "glow_combine".into(), GLOW_COMBINE, vec![("scene", hdr), ("glow", src)], Vec::new(), combined);
        if scene.effects.glow {
            scene_color = combined;
        }
    }
    let display = builder.target(TargetDesc::new("display", DISPLAY_FORMAT, TargetSize::Full));
    add(builder, "tonemap".into(), TONEMAP, vec![("hdr_color", scene_color)], tonemap_params(scene), display);
    PostGraph { passes, display }
}
