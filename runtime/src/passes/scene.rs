//! The `scene` pass kind: draws every scene object that takes part in the pass's material pass
//! from the pass's view. This module decides which permutation each object binds there, by the
//! rules the compiler's reachability uses ([`object_draws_in`], [`object_axis_choices`]), and
//! checks before the first frame that every permutation the object can reach (its switchable
//! axes included) is in the pack.

use downpour_dsl::frame::{object_axis_choices, object_draws_in, AxisInfo, MaterialInfo};
use downpour_dsl::pack::MaterialEntry;
use downpour_dsl::scene::SceneObject;
use downpour_dsl::PermutationKey;

use crate::render::RenderError;
use crate::shaders::PipelineLibrary;

/// What the binding rules need of a pack's material.
pub fn material_info(material: &MaterialEntry) -> MaterialInfo {
    MaterialInfo {
        domain: material.domain.clone(),
        passes: material.passes.clone(),
        blended: material.blend != "opaque",
        axes: material.axes.iter().map(|a| (a.name.clone(), a.values.clone())).collect(),
        textures: material.textures.clone(),
    }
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

/// The surface material of an object, or the error naming it.
pub fn object_material<'a>(
    library: &'a PipelineLibrary,
    object: &SceneObject,
) -> Result<&'a MaterialEntry, RenderError> {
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
    Ok(material)
}

/// Whether `object` draws in a scene pass of `material_pass` from `view`.
pub fn draws_in(
    library: &PipelineLibrary,
    object: &SceneObject,
    material_pass: &str,
    view: downpour_dsl::effect::View,
) -> bool {
    library
        .material(&object.material)
        .is_some_and(|m| object_draws_in(&material_info(m), object.casts_shadow, object.reflector, material_pass, view))
}

/// The permutation `object` binds in `material_pass`: the first of the combinations its
/// switchable axes reach, after checking that the pack has every one of them.
pub fn object_permutation(
    library: &PipelineLibrary,
    object: &SceneObject,
    material_pass: &str,
) -> Result<PermutationKey, RenderError> {
    let material = object_material(library, object)?;
    let axes: Vec<AxisInfo> = material
        .axes
        .iter()
        .map(|a| AxisInfo {
            name: &a.name,
            values: a.values.clone(),
            in_pass: a.passes.iter().any(|p| p == material_pass),
        })
        .collect();
    for (axis, _) in &object.features {
        if !material.axes.iter().any(|a| a.name == *axis) {
            return Err(RenderError::Object {
                object: object.name.clone(),
                span: object.span.clone(),
                reason: format!(
                    "material `{}` has no feature `{axis}` (it has: {})",
                    material.name,
                    material.axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")
                ),
            });
        }
    }
    let choices = object_axis_choices(&axes, object).map_err(|reason| RenderError::Object {
        object: object.name.clone(),
        span: object.span.clone(),
        reason: format!("{reason} in `{}`", material.name),
    })?;
    let mut combos: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for (a, values) in material.axes.iter().zip(&choices) {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                values.iter().map(move |&v| {
                    let mut c = c.clone();
                    c.push((a.name.clone(), a.values[v].clone()));
                    c
                })
            })
            .collect();
    }
    let mut chosen = None;
    for axes in &combos {
        let key = select_permutation(library, material, material_pass, axes).ok_or_else(|| {
            RenderError::MissingPermutation {
                material: material.name.clone(),
                pass: material_pass.to_owned(),
                axes: describe(&pass_axes(material, material_pass, axes)),
                object: object.name.clone(),
                span: object.span.clone(),
            }
        })?;
        chosen.get_or_insert(key);
    }
    chosen.ok_or_else(|| RenderError::Scene(format!("material `{}` has no permutations", material.name)))
}
