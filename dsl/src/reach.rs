//! Reachability: the permutations a scene can bind, and why each is there. A scene is a
//! checked input, not a promise: the compiler builds exactly this set for `build --scene`, and
//! the runtime checks the same set against the pack before its first frame.
//!
//! * Each object binds its material in every pass the scene runs that the material takes
//!   part in: one colour pass (`main`, or `transparent` for a blended material), `depth` when
//!   the scene has shadows and the object casts one, `reflection` when the scene has
//!   reflections. The runtime picks the colour pass by the same rule
//!   (`runtime/src/passes/lighting.rs`).
//! * In each of those passes, an axis the object fixes under `features` takes that value, an
//!   axis listed under `switchable` takes every value (the runtime may switch it), and any other
//!   axis takes its first value. Axes that do not apply to the pass are not part of it.
//! * The engine's own passes bind the full-screen and compute materials of [`ENGINE_PASSES`]
//!   for the effects the scene enables. Each axis takes the values the pass picks from the
//!   scene (the water passes follow `[water]`: its integrator, the phases that integrator
//!   dispatches, the state it keeps), and its first value where the pass picks none.

use std::collections::BTreeMap;

use crate::build::Library;
use crate::diagnostic::{Diagnostic, Diagnostics};
use crate::key::PermutationKey;
use crate::material::{Material, Pass};
use crate::pack::Pack;
use crate::permutation::Permutation;
use crate::scene::Scene;

/// A pass of the engine's frame graph that binds a library material, the scene settings that
/// enable it, and the axis values it binds. The runtime creates these passes from the same
/// settings.
#[derive(Debug, Clone, Copy)]
pub struct EnginePass {
    pub name: &'static str,
    pub material: &'static str,
    pub enabled: fn(&Scene) -> bool,
    /// The values the pass binds on an axis (by name); `None` binds the axis's first value.
    pub values: fn(&Scene, &str) -> Option<Vec<&'static str>>,
}

/// The ripple lattice's edge: the runtime's simulation mirrors it (`RippleDesc::toyshop`).
pub const RIPPLE_BOUNDARY: &str = "reflective";

fn first_values(_: &Scene, _: &str) -> Option<Vec<&'static str>> {
    None
}

fn ripple_seed_values(scene: &Scene, axis: &str) -> Option<Vec<&'static str>> {
    let water = scene.ripple_water()?;
    let state = if water.integrator.stores_previous_height() { "previous_height" } else { "velocity" };
    (axis == "state").then(|| vec![state])
}

fn ripple_step_values(scene: &Scene, axis: &str) -> Option<Vec<&'static str>> {
    let water = scene.ripple_water()?;
    match axis {
        "integrator" => Some(vec![water.integrator.axis_value()]),
        "phase" => Some(water.integrator.phases().to_vec()),
        "boundary" => Some(vec![RIPPLE_BOUNDARY]),
        _ => None,
    }
}

fn ripple_normal_values(_: &Scene, axis: &str) -> Option<Vec<&'static str>> {
    (axis == "boundary").then(|| vec![RIPPLE_BOUNDARY])
}

fn ripples(scene: &Scene) -> bool {
    scene.ripple_water().is_some()
}

/// The engine passes, in frame order.
pub const ENGINE_PASSES: &[EnginePass] = &[
    EnginePass { name: "ripple seed", material: "water_seed", enabled: ripples, values: ripple_seed_values },
    EnginePass { name: "ripple step", material: "water_ripples", enabled: ripples, values: ripple_step_values },
    EnginePass { name: "ripple normals", material: "water_normals", enabled: ripples, values: ripple_normal_values },
    EnginePass {
        name: "glow downsample",
        material: "glow_downsample",
        enabled: |s| s.effects.glow,
        values: first_values,
    },
    EnginePass { name: "kawase blur", material: "kawase_blur", enabled: |s| s.effects.glow, values: first_values },
    EnginePass { name: "glow combine", material: "glow_combine", enabled: |s| s.effects.glow, values: first_values },
    EnginePass { name: "tone map", material: "tonemap", enabled: |_| true, values: first_values },
];

/// Why a permutation is in the set: an object in a pass, or an engine pass.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Reason {
    Object { object: String, pass: String },
    Engine { pass: String },
}

impl Reason {
    pub fn describe(&self) -> String {
        match self {
            Reason::Object { object, pass } => format!("object `{object}` in pass {pass}"),
            Reason::Engine { pass } => format!("engine pass {pass}"),
        }
    }
}

/// A permutation the scene needs.
#[derive(Debug, Clone)]
pub struct Needed {
    pub material: usize,
    pub permutation: Permutation,
    pub key: PermutationKey,
    pub reasons: Vec<Reason>,
}

impl Needed {
    /// `material/pass/axis=value...`, as shown in messages.
    pub fn describe(&self, library: &Library) -> String {
        let m = &library.materials[self.material];
        let axes: Vec<String> = self.permutation.live_axes(m).iter().map(|(a, v)| format!("{a}={v}")).collect();
        let mut s = format!("{} pass {}", m.name, self.permutation.pass.name());
        if !axes.is_empty() {
            s.push_str(&format!(" with {}", axes.join(", ")));
        }
        s
    }
}

/// The passes a scene runs for an object's material: one colour pass (`transparent` for a
/// blended material that has it, or when it has no `main`; `main` otherwise), `depth` when the
/// scene has shadows and the object casts one, `reflection` when the scene has reflections.
fn object_passes(scene: &Scene, material: &Material, casts_shadow: bool) -> Vec<Pass> {
    let has = |p: Pass| material.passes.contains(&p);
    let blended = material.blend != crate::material::Blend::Opaque;
    let color = if has(Pass::Transparent) && (blended || !has(Pass::Main)) { Pass::Transparent } else { Pass::Main };
    material
        .passes
        .iter()
        .copied()
        .filter(|&p| match p {
            Pass::Main | Pass::Transparent => p == color,
            Pass::Depth => scene.effects.shadows && casts_shadow,
            Pass::Reflection => scene.effects.reflections,
            Pass::Post | Pass::Simulate => false,
        })
        .collect()
}

/// Every permutation the scene can bind, sorted by material, pass and key, each with its
/// reasons. The scene must already have been checked against the library.
pub fn reachable(scene: &Scene, library: &Library) -> Result<Vec<Needed>, Diagnostics> {
    let mut diags = Diagnostics::default();
    let mut needed: BTreeMap<(usize, PermutationKey), Needed> = BTreeMap::new();
    let mut add = |mi: usize, perm: Permutation, reason: Reason| {
        let key = perm.key(&library.materials[mi]);
        let entry = needed.entry((mi, key)).or_insert_with(|| Needed {
            material: mi,
            permutation: perm,
            key,
            reasons: Vec::new(),
        });
        if !entry.reasons.contains(&reason) {
            entry.reasons.push(reason);
        }
    };
    let find = |name: &str| library.materials.iter().position(|m| m.name == name);
    for object in &scene.objects {
        let Some(mi) = find(&object.material) else {
            diags.push(Diagnostic::at(
                &scene.file,
                object.span.clone(),
                format!(
                    "object `{}` uses material `{}`, which the library does not have",
                    object.name, object.material
                ),
            ));
            continue;
        };
        let m = &library.materials[mi];
        for pass in object_passes(scene, m, object.casts_shadow) {
            // The values each axis takes for this object in this pass.
            let mut choices: Vec<Vec<usize>> = Vec::with_capacity(m.axes.len());
            for axis in &m.axes {
                let values = if !axis.applies_to(pass) {
                    vec![0]
                } else if object.switchable.contains(&axis.name) {
                    (0..axis.values.len()).collect()
                } else if let Some((_, v)) = object.features.iter().find(|(a, _)| *a == axis.name) {
                    match axis.values.iter().position(|x| x.as_text() == *v) {
                        Some(i) => vec![i],
                        None => {
                            diags.push(Diagnostic::at(
                                &scene.file,
                                object.span.clone(),
                                format!(
                                    "object `{}` sets axis `{}` of `{}` to `{v}`, which it does not have",
                                    object.name, axis.name, m.name
                                ),
                            ));
                            vec![0]
                        }
                    }
                } else {
                    vec![0]
                };
                choices.push(values);
            }
            for values in product(&choices) {
                let perm = Permutation { pass, values };
                if excluded(m, &perm) {
                    let axes: Vec<String> = perm.live_axes(m).iter().map(|(a, v)| format!("{a}={v}")).collect();
                    diags.push(
                        Diagnostic::at(&scene.file, object.span.clone(), format!(
                            "object `{}` needs `{}` in pass {} with {}, which the material's [[exclude]] rules leave out",
                            object.name,
                            m.name,
                            pass.name(),
                            axes.join(", ")
                        ))
                        .with_hint("fix the axis values in `features`, or take the axis out of `switchable`"),
                    );
                    continue;
                }
                add(mi, perm, Reason::Object { object: object.name.clone(), pass: pass.name().into() });
            }
        }
    }
    for ep in ENGINE_PASSES.iter().filter(|p| (p.enabled)(scene)) {
        let Some(mi) = find(ep.material) else {
            diags.push(
                Diagnostic::at(
                    &scene.file,
                    0..0,
                    format!(
                        "the scene enables the {} pass, whose material `{}` is not in the library",
                        ep.name, ep.material
                    ),
                )
                .with_hint("add the material to the library, or turn the effect off under [effects]"),
            );
            continue;
        };
        let m = &library.materials[mi];
        let mut choices: Vec<Vec<usize>> = Vec::with_capacity(m.axes.len());
        for axis in &m.axes {
            let wanted = (ep.values)(scene, &axis.name).unwrap_or_default();
            let mut values: Vec<usize> = Vec::new();
            for v in &wanted {
                match axis.values.iter().position(|x| x.as_text() == *v) {
                    Some(i) => values.push(i),
                    None => diags.push(
                        Diagnostic::at(
                            &scene.file,
                            scene.water.as_ref().map_or(0..0, |w| w.span.clone()),
                            format!(
                                "the {} pass binds `{}` with {} = {v}, a value the material does not have",
                                ep.name, m.name, axis.name
                            ),
                        )
                        .with_hint("add the value to the material's axis, or change the scene's settings"),
                    ),
                }
            }
            choices.push(if values.is_empty() { vec![0] } else { values });
        }
        for &pass in &m.passes {
            for values in product(&choices) {
                let perm = Permutation { pass, values };
                // The engine binds what the material builds: excluded combinations (a phase of
                // another integrator) are not dispatched.
                if !excluded(m, &perm) {
                    add(mi, perm, Reason::Engine { pass: ep.name.into() });
                }
            }
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let mut out: Vec<Needed> = needed.into_values().collect();
    out.sort_by(|a, b| {
        let (ma, mb) = (&library.materials[a.material].name, &library.materials[b.material].name);
        ma.cmp(mb).then(a.permutation.pass.cmp(&b.permutation.pass)).then(a.key.cmp(&b.key))
    });
    Ok(out)
}

fn excluded(m: &Material, perm: &Permutation) -> bool {
    m.exclusions.iter().any(|r| {
        r.passes.as_ref().is_none_or(|ps| ps.contains(&perm.pass))
            && r.constraints
                .iter()
                .all(|(axis, vals)| m.axes[*axis].applies_to(perm.pass) && vals.contains(&perm.values[*axis]))
    })
}

/// The cartesian product of per-axis choices, last axis fastest.
fn product(choices: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::with_capacity(choices.len())];
    for c in choices {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                c.iter().map(move |&v| {
                    let mut p = prefix.clone();
                    p.push(v);
                    p
                })
            })
            .collect();
    }
    out
}

/// Check, before the first frame, that a pack holds every permutation the scene may bind.
/// Each missing one is reported once, naming the material, the axis values, and every object
/// and pass that needs it.
pub fn check_pack(scene: &Scene, library: &Library, pack: &Pack, pack_name: &str) -> Result<(), Diagnostics> {
    let needed = reachable(scene, library)?;
    let have: std::collections::HashSet<PermutationKey> = pack.manifest.permutations.iter().map(|p| p.key).collect();
    let mut diags = Diagnostics::default();
    for n in needed.iter().filter(|n| !have.contains(&n.key)) {
        let who: Vec<String> = n.reasons.iter().map(Reason::describe).collect();
        let span = n
            .reasons
            .iter()
            .find_map(|r| match r {
                Reason::Object { object, .. } => {
                    scene.objects.iter().find(|o| o.name == *object).map(|o| o.span.clone())
                }
                Reason::Engine { .. } => None,
            })
            .unwrap_or(0..0);
        diags.push(
            Diagnostic::at(
                &scene.file,
                span,
                format!(
                    "pack {pack_name} has no permutation {} (key {}), needed by {}",
                    n.describe(library),
                    n.key,
                    who.join(", ")
                ),
            )
            .with_hint(format!("rebuild the pack for this scene: downpour build --scene {}", scene.file.name)),
        );
    }
    if diags.is_empty() {
        Ok(())
    } else {
        Err(diags)
    }
}
