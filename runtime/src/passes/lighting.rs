//! The lighting passes of chapter section 3.3: the 1024² 16-bit shadow map from the single
//! shadowing light, the main pass into the 10-10-10-2 HDR target (glow in alpha, fog applied
//! by the materials, Listings 1–2), and the transparent pass blended over it.
//!
//! This module decides which permutation each scene object binds in each of these passes
//! (from the object's `features`, the material's axes and the pack), checks before the first
//! frame that every permutation the scene can reach is in the pack, and declares the passes
//! and their targets in the frame graph.

use downpour_dsl::pack::MaterialEntry;
use downpour_dsl::scene::{Scene, SceneObject};
use downpour_dsl::PermutationKey;

use crate::frame_data::SHADOW_MAP_SIZE;
use crate::graph::{GraphBuilder, PassDecl, PassId, TargetDesc, TargetId, TargetSize};
use crate::render::RenderError;
use crate::shaders::{PipelineLibrary, HDR_FORMAT, SCENE_DEPTH_FORMAT, SHADOW_FORMAT};

/// A pass that draws scene objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ScenePass {
    Shadow,
    Main,
    Transparent,
}

impl ScenePass {
    /// The material pass whose permutations this pass binds.
    pub fn material_pass(self) -> &'static str {
        match self {
            Self::Shadow => "depth",
            Self::Main => "main",
            Self::Transparent => "transparent",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Shadow => "shadow",
            Self::Main => "main",
            Self::Transparent => "transparent",
        }
    }
}

/// The permutations one object binds.
#[derive(Clone, Debug)]
pub struct ObjectPermutations {
    pub object: usize,
    /// The pass that draws its colour (main or transparent) and the permutation there.
    pub color: (ScenePass, PermutationKey),
    /// Its permutation in the shadow map, if it casts a shadow and the scene has shadows.
    pub shadow: Option<PermutationKey>,
}

/// `(axis, value)` of every axis of `material` as `object` fixes it (the first value where
/// it does not), and every combination reachable through its switchable axes.
fn object_axes(material: &MaterialEntry, object: &SceneObject) -> Result<Vec<Vec<(String, String)>>, RenderError> {
    for (axis, value) in &object.features {
        let Some(a) = material.axes.iter().find(|a| a.name == *axis) else {
            return Err(RenderError::Object {
                object: object.name.clone(),
                span: object.span.clone(),
                reason: format!(
                    "material `{}` has no feature `{axis}` (it has: {})",
                    material.name,
                    material.axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")
                ),
            });
        };
        if !a.values.contains(value) {
            return Err(RenderError::Object {
                object: object.name.clone(),
                span: object.span.clone(),
                reason: format!(
                    "feature `{axis}` of `{}` has no value `{value}` ({})",
                    material.name,
                    a.values.join(", ")
                ),
            });
        }
    }
    let mut combos: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for a in &material.axes {
        let fixed = object.features.iter().find(|(n, _)| *n == a.name).map(|(_, v)| v.clone());
        let values: Vec<String> = if object.switchable.contains(&a.name) {
            a.values.clone()
        } else {
            vec![fixed.unwrap_or_else(|| a.values.first().cloned().unwrap_or_default())]
        };
        combos = combos
            .into_iter()
            .flat_map(|c| {
                values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((a.name.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    Ok(combos)
}

/// The key of `material` in `pass` with `axes` (every axis of the material, in its order), if
/// the pack has it. An axis is part of the key only in the passes the pack lists for it: the
/// depth pass, which runs no fragment code, does not vary with `shadows` or `fog`.
pub fn select_permutation(
    library: &PipelineLibrary,
    material: &MaterialEntry,
    pass: &str,
    axes: &[(String, String)],
) -> Option<PermutationKey> {
    let in_key = pass_axes(material, pass, axes);
    let key = PermutationKey::new(&material.name, pass, in_key.iter().map(|(a, v)| (a.as_str(), v.as_str())));
    library.permutation(key).map(|p| p.key)
}

/// The `(axis, value)` pairs of `axes` that `pass` varies along.
pub fn pass_axes(material: &MaterialEntry, pass: &str, axes: &[(String, String)]) -> Vec<(String, String)> {
    axes.iter()
        .filter(|(name, _)| material.axes.iter().any(|a| a.name == *name && a.passes.iter().any(|p| p == pass)))
        .cloned()
        .collect()
}

fn describe(axes: &[(String, String)]) -> String {
    if axes.is_empty() {
        "no feature axes".to_owned()
    } else {
        axes.iter().map(|(a, v)| format!("{a} = {v}")).collect::<Vec<_>>().join(", ")
    }
}

/// Which permutations every object binds; fails on the first one the pack lacks, naming the
/// material, the axis values, the object and the pass.
pub fn resolve_objects(
    library: &PipelineLibrary,
    scene: &Scene,
    shadows: bool,
) -> Result<Vec<ObjectPermutations>, RenderError> {
    let mut out = Vec::with_capacity(scene.objects.len());
    for (index, object) in scene.objects.iter().enumerate() {
        let material = library.material(&object.material).ok_or_else(|| RenderError::UnknownMaterial {
            object: object.name.clone(),
            material: object.material.clone(),
            span: object.span.clone(),
        })?;
        if material.domain != "surface" {
            return Err(RenderError::Object {
                object: object.name.clone(),
                span: object.span.clone(),
                reason: format!(
                    "material `{}` is a {} material; scene objects need surface materials",
                    material.name, material.domain
                ),
            });
        }
        let has = |p: &str| material.passes.iter().any(|x| x == p);
        let color_pass = if material.blend != "opaque" && has("transparent") || !has("main") && has("transparent") {
            ScenePass::Transparent
        } else {
            ScenePass::Main
        };
        let casts = shadows && object.casts_shadow && has("depth");
        let combos = object_axes(material, object)?;
        let mut chosen = None;
        for (i, axes) in combos.iter().enumerate() {
            let mut passes = vec![color_pass];
            if casts {
                passes.push(ScenePass::Shadow);
            }
            let mut keys = Vec::new();
            for pass in passes {
                let name = pass.material_pass();
                let key = select_permutation(library, material, name, axes).ok_or_else(|| {
                    RenderError::MissingPermutation {
                        material: material.name.clone(),
                        pass: name.to_owned(),
                        axes: describe(&pass_axes(material, name, axes)),
                        object: object.name.clone(),
                        span: object.span.clone(),
                    }
                })?;
                keys.push(key);
            }
            // The first combination is the one drawn; the others are reachable by switching.
            if i == 0 {
                chosen = Some(ObjectPermutations {
                    object: index,
                    color: (color_pass, keys[0]),
                    shadow: keys.get(1).copied(),
                });
            }
        }
        out.extend(chosen);
    }
    Ok(out)
}

/// The targets and passes of the lighting family in a frame graph.
pub struct LightingGraph {
    pub shadow_map: Option<TargetId>,
    pub hdr: TargetId,
    pub depth: TargetId,
    pub shadow: Option<PassId>,
    pub main: PassId,
    pub transparent: Option<PassId>,
}

/// Declares the shadow pass (when `shadow_pass`), the main pass and (when `transparent`) the
/// transparent pass. The HDR target clears to black with no glow; depth to the far plane.
/// With `keep_unused` and no shadow pass, the shadow map and a pass into it are declared that
/// nothing samples: the graph culls the pass, and creates the map only if it keeps unused
/// targets.
pub fn declare(builder: &mut GraphBuilder, shadow_pass: bool, transparent: bool, keep_unused: bool) -> LightingGraph {
    let hdr = builder.target(TargetDesc::new("hdr", HDR_FORMAT, TargetSize::Full));
    let depth = builder.target(TargetDesc::new("scene depth", SCENE_DEPTH_FORMAT, TargetSize::Full));
    let shadow_map = shadow_pass.then(|| {
        builder.target(TargetDesc::new(
            "shadow map",
            SHADOW_FORMAT,
            TargetSize::Fixed(SHADOW_MAP_SIZE, SHADOW_MAP_SIZE),
        ))
    });
    let shadow = shadow_map.map(|map| builder.pass(PassDecl::new(ScenePass::Shadow.name()).depth(map, Some(1.0))));
    if keep_unused && !shadow_pass {
        let size = TargetSize::Fixed(SHADOW_MAP_SIZE, SHADOW_MAP_SIZE);
        let unused = builder.target(TargetDesc::new("shadow map (unused)", SHADOW_FORMAT, size));
        builder.pass(PassDecl::new("shadow (unused)").depth(unused, Some(1.0)));
    }
    let with_shadow = |decl: PassDecl| match shadow_map {
        Some(map) => decl.sample(map),
        None => decl,
    };
    let main = builder
        .pass(with_shadow(PassDecl::new(ScenePass::Main.name())).color(hdr, Some([0.0; 4])).depth(depth, Some(1.0)));
    let transparent = transparent.then(|| {
        builder.pass(with_shadow(PassDecl::new(ScenePass::Transparent.name())).color(hdr, None).depth(depth, None))
    });
    LightingGraph { shadow_map, hdr, depth, shadow, main, transparent }
}
