//! Reachability: the permutations a scene can bind, and why each is there. A scene is a
//! checked input, not a promise: the compiler builds exactly this set for `build --scene`, and
//! the runtime checks the same set against the pack before its first frame.
//!
//! It follows the data: the scene's effects are resolved into a frame ([`crate::frame`]), and
//! * each running `scene` pass binds, for every object that draws in it
//!   ([`frame::object_draws_in`]), the object's material in the pass's material pass, with the
//!   axis values [`frame::object_axis_choices`] gives (the runtime binds by the same two rules);
//! * each running `fullscreen`, `compute` or `particles` pass binds its material with the axis
//!   values of its `features`, each other axis at its first value (the water effect's passes
//!   pick the integrator the scene's `[water]` names through the `when` parameters its
//!   `wave_equation` check sets).

use std::collections::BTreeMap;

use crate::build::Library;
use crate::diagnostic::{Diagnostic, Diagnostics};
use crate::effect::{PassKind, View};
use crate::frame::{self, object_axis_choices, object_draws_in, AxisInfo, Frame};
use crate::key::PermutationKey;
use crate::material::{Material, Pass};
use crate::pack::Pack;
use crate::permutation::Permutation;
use crate::scene::Scene;

/// Why a permutation is in the set: an object in a pass, or a pass of an effect.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Reason {
    Object {
        object: String,
        pass: String,
    },
    /// A fullscreen or compute pass of an effect (`glow.kawase_0`).
    Effect {
        pass: String,
    },
}

impl Reason {
    pub fn describe(&self) -> String {
        match self {
            Reason::Object { object, pass } => format!("object `{object}` in pass {pass}"),
            Reason::Effect { pass } => format!("effect pass {pass}"),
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

/// The frame a scene's effects make with this library, objects drawing by the one rule.
pub fn resolve_frame(scene: &Scene, library: &Library) -> Result<Frame, Diagnostics> {
    let info = |name: &str| library.material_info(name);
    let has_shadow_light = scene.lights.iter().any(|l| l.casts_shadow);
    let draws = |material_pass: &str, view: View, texture: Option<&str>| {
        (view != View::ShadowLight || has_shadow_light)
            && scene.objects.iter().any(|o| {
                info(&o.material).is_some_and(|m| {
                    object_draws_in(&m, o.casts_shadow, o.reflector, material_pass, view)
                        && texture.is_none_or(|t| m.textures.iter().any(|x| x == t))
                })
            })
    };
    frame::resolve(scene, &library.effects, &info, &draws)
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
        if find(&object.material).is_none() {
            diags.push(Diagnostic::at(
                &scene.file,
                object.span.clone(),
                format!(
                    "object `{}` uses material `{}`, which the library does not have",
                    object.name, object.material
                ),
            ));
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let frame = resolve_frame(scene, library)?;
    for &p in &frame.order {
        let fp = &frame.passes[p];
        match &fp.pass.kind {
            PassKind::Scene { material_pass, view } => {
                let Some(pass) = Pass::parse(material_pass) else { continue };
                for object in &scene.objects {
                    let Some(mi) = find(&object.material) else { continue };
                    let m = &library.materials[mi];
                    let Some(info) = library.material_info(&m.name) else { continue };
                    if !object_draws_in(&info, object.casts_shadow, object.reflector, material_pass, *view) {
                        continue;
                    }
                    let axes: Vec<AxisInfo> = m
                        .axes
                        .iter()
                        .map(|a| AxisInfo {
                            name: &a.name,
                            values: a.values.iter().map(|v| v.as_text()).collect(),
                            in_pass: a.applies_to(pass),
                        })
                        .collect();
                    let choices = match object_axis_choices(&axes, object) {
                        Ok(c) => c,
                        Err(reason) => {
                            diags.push(Diagnostic::at(
                                &scene.file,
                                object.span.clone(),
                                format!("object `{}` {reason} in `{}`", object.name, m.name),
                            ));
                            continue;
                        }
                    };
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
                        add(mi, perm, Reason::Object { object: object.name.clone(), pass: fp.name.clone() });
                    }
                }
            }
            kind => {
                let Some(mi) = kind.material().and_then(find) else { continue };
                let m = &library.materials[mi];
                // A particles pass draws its material's transparent pass; other kinds run every pass.
                let particles = matches!(kind, PassKind::Particles { .. });
                // The pass's `features` (checked when the frame was resolved), first values otherwise.
                let values: Vec<usize> = m
                    .axes
                    .iter()
                    .map(|a| {
                        let chosen = fp.pass.features.iter().find(|(x, _, _)| *x == a.name);
                        chosen.and_then(|(_, v, _)| a.values.iter().position(|x| x.as_text() == *v)).unwrap_or(0)
                    })
                    .collect();
                for &pass in m.passes.iter().filter(|&&p| !particles || p == Pass::Transparent) {
                    let perm = Permutation { pass, values: values.clone() };
                    if !excluded(m, &perm) {
                        add(mi, perm, Reason::Effect { pass: fp.name.clone() });
                    }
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
                Reason::Effect { .. } => None,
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
