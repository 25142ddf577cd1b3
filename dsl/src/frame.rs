//! The frame a scene renders, resolved from data: the effects it enables (with their
//! parameters after the scene's overrides), their passes in declaration order, the resources
//! they touch, and which passes run, in which order, and why the others do not.
//!
//! [`resolve`] checks what one effect file cannot check alone: that each effect a scene names
//! exists, that overrides and keyframes name parameters of the right type and range, that each
//! material a pass binds exists with the right domain, that every resource read is declared and
//! written by an earlier pass, that formats suit how a pass uses them, that there is one output,
//! and that the frame's device memory fits the scene's budget. Every problem is a diagnostic at
//! the scene's or the effect file's line.
//!
//! Resources are versioned as a frame graph versions them: a pass that samples a target and
//! renders into it (the glow adding its halos onto the HDR scene) writes a new version, and the
//! passes after it read that one. [`plan`] is the one ordering and culling rule, shared by this
//! crate's reachability and the runtime's graph: backwards from the outputs, a pass runs if a
//! later running pass (or the output) reads what it writes; the running passes then run in
//! declaration order, which respects every dependency by construction.

use std::fmt::Write as _;
use std::ops::Range;

use crate::diagnostic::{Diagnostic, Diagnostics};
use crate::effect::*;
use crate::parse::closest;
use crate::scene::{EffectUse, Scene, SceneValue};

/// The chapter's device-memory budget for the whole demo, the default of a scene's.
pub const DEFAULT_MEMORY_BUDGET: u64 = 256 << 20;

/// What [`resolve`] needs to know of a material: the library's parsed form and a pack's
/// manifest both give it.
#[derive(Debug, Clone)]
pub struct MaterialInfo {
    pub domain: String,
    pub passes: Vec<String>,
    /// Not `opaque`: drawn in the transparent pass when the material has one.
    pub blended: bool,
    /// Its feature axes with their values, in declaration order.
    pub axes: Vec<(String, Vec<String>)>,
    /// Its texture parameters: what a scene pass's optional read of a resource of the same name
    /// binds (a pass reads an optional resource only when an object it draws samples it).
    pub textures: Vec<String>,
}

/// The one rule for which scene passes an object draws in: its material takes part in the
/// material pass; an object's colour is drawn once, in `refraction` when the material has that
/// pass, else in `transparent` when the material is blended and has that pass (or has no
/// `main`), in `main` otherwise; from the shadow light only objects that cast shadows draw; in
/// `reflection` only the objects the scene names reflectors. `dsl` reachability and the
/// runtime both call this.
pub fn object_draws_in(
    material: &MaterialInfo,
    casts_shadow: bool,
    reflector: bool,
    material_pass: &str,
    view: View,
) -> bool {
    let has = |p: &str| material.passes.iter().any(|x| x == p);
    if !has(material_pass) {
        return false;
    }
    if view == View::ShadowLight && !casts_shadow {
        return false;
    }
    match material_pass {
        "main" => !(has("refraction") || has("transparent") && material.blended),
        "transparent" => !has("refraction") && (material.blended || !has("main")),
        "reflection" => reflector,
        _ => true,
    }
}

/// An axis of a material as the binding rule sees it.
#[derive(Debug, Clone)]
pub struct AxisInfo<'a> {
    pub name: &'a str,
    pub values: Vec<String>,
    /// Whether the pass in question varies along it.
    pub in_pass: bool,
}

/// The one rule for which axis values an object binds in a pass: an axis the pass does not
/// vary along takes its first value; an axis listed in `switchable` every value (the first is
/// drawn, the others are reachable); an axis the object fixes under `features` that value;
/// any other axis its first value. Returns value indices per axis, or a message naming the
/// feature the material lacks.
pub fn object_axis_choices(axes: &[AxisInfo], object: &crate::scene::SceneObject) -> Result<Vec<Vec<usize>>, String> {
    let mut out = Vec::with_capacity(axes.len());
    for axis in axes {
        let values = if !axis.in_pass {
            vec![0]
        } else if object.switchable.iter().any(|s| s == axis.name) {
            (0..axis.values.len()).collect()
        } else if let Some((_, v)) = object.features.iter().find(|(a, _)| a == axis.name) {
            match axis.values.iter().position(|x| x == v) {
                Some(i) => vec![i],
                None => {
                    return Err(format!(
                        "sets axis `{}` to `{v}`, which it does not have ({})",
                        axis.name,
                        axis.values.join(", ")
                    ))
                }
            }
        } else {
            vec![0]
        };
        out.push(values);
    }
    Ok(out)
}

/// An effect the scene enables, with its parameter values.
#[derive(Debug, Clone)]
pub struct ResolvedEffect {
    pub effect: Effect,
    /// Values after the scene's overrides (before keyframes), in the effect's parameter order.
    pub values: Vec<Vec<f64>>,
    /// Keyframes per parameter index: `(time, value)` sorted by time.
    pub keys: Vec<Vec<(f32, Vec<f64>)>>,
    /// What the effect's named checks found, in the order the effect lists them.
    pub checks: Vec<crate::checks::CheckSummary>,
}

impl ResolvedEffect {
    /// Every parameter's value at `time`: keyframes interpolate linearly (ints and bools step
    /// at each key); before the first key the override (or default) holds until the first key
    /// is reached only if the first key is later, then the first key's value.
    pub fn values_at(&self, time: f32) -> Vec<Vec<f64>> {
        self.effect
            .params
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let keys = &self.keys[i];
                match keys.iter().position(|(t, _)| *t > time) {
                    _ if keys.is_empty() => self.values[i].clone(),
                    Some(0) => keys[0].1.clone(),
                    None => keys[keys.len() - 1].1.clone(),
                    Some(n) => {
                        let (t0, a) = &keys[n - 1];
                        let (t1, b) = &keys[n];
                        if !p.ty.interpolates() || t1 <= t0 {
                            return a.clone();
                        }
                        let s = f64::from((time - t0) / (t1 - t0));
                        a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
                    }
                }
            })
            .collect()
    }

    pub fn value(&self, name: &str, time: f32) -> Option<Vec<f64>> {
        let i = self.effect.params.iter().position(|p| p.name == name)?;
        Some(self.values_at(time).swap_remove(i))
    }

    /// Whether a pass's `when` holds (with the values before keyframes: passes are created once).
    pub fn enabled(&self, pass: &EffectPass) -> bool {
        match &pass.when {
            None => true,
            Some(w) => {
                let Ok(c) = PassCondition::parse(w) else { return false };
                self.effect.params.iter().position(|x| x.name == c.param).is_some_and(|i| c.holds(self.values[i][0]))
            }
        }
    }
}

/// What an effect declares a resource as.
#[derive(Debug, Clone)]
pub enum ResourceDecl {
    Target(TargetDecl),
    Buffer(BufferDecl),
}

impl ResourceDecl {
    pub fn name(&self) -> &str {
        match self {
            Self::Target(t) => &t.name,
            Self::Buffer(b) => &b.name,
        }
    }

    pub fn span(&self) -> Range<usize> {
        match self {
            Self::Target(t) => t.span.clone(),
            Self::Buffer(b) => b.span.clone(),
        }
    }

    pub fn persistent(&self) -> bool {
        match self {
            Self::Target(t) => t.persistent,
            Self::Buffer(b) => b.persistent,
        }
    }

    pub fn target(&self) -> Option<&TargetDecl> {
        match self {
            Self::Target(t) => Some(t),
            Self::Buffer(_) => None,
        }
    }

    pub fn buffer(&self) -> Option<&BufferDecl> {
        match self {
            Self::Buffer(b) => Some(b),
            Self::Target(_) => None,
        }
    }

    /// A target's format, `None` for a buffer.
    pub fn format(&self) -> Option<TargetFormat> {
        self.target().map(|t| t.format)
    }
}

/// One version of a declared target, or a storage buffer (buffers have one version: passes
/// update them in place, in frame order).
#[derive(Debug, Clone)]
pub struct FrameResource {
    /// `hdr`, or `hdr#2` for the second version.
    pub name: String,
    pub decl: ResourceDecl,
    pub effect: usize,
    pub version: u32,
    /// Device bytes at the frame's output size and the effect's parameters.
    pub bytes: u64,
    /// A buffer's elements (its largest count over the scene's keyframes); 0 for a target.
    pub elements: u64,
}

/// Why a pass does not run.
#[derive(Debug, Clone, PartialEq)]
pub enum Culled {
    /// Its `when` parameter is false.
    Disabled(String),
    /// A scene pass no object draws in.
    NothingToDraw,
    /// Nothing that reaches the output reads what it writes.
    Unused,
}

impl Culled {
    pub fn describe(&self) -> String {
        match self {
            Self::Disabled(p) => format!("`{p}` is false"),
            Self::NothingToDraw => "no object draws in it".to_owned(),
            Self::Unused => "nothing reads what it writes".to_owned(),
        }
    }
}

/// A read of a frame pass: the binding it feeds and the resource version, or `None` where the
/// pass that writes it does not run (the target's fallback is bound).
#[derive(Debug, Clone)]
pub struct FrameRead {
    pub binding: String,
    pub resource: Option<usize>,
    pub fallback: Fallback,
    /// `None` for a buffer.
    pub format: Option<TargetFormat>,
    /// Sampled with wrapping coordinates.
    pub repeat: bool,
}

#[derive(Debug, Clone)]
pub struct FramePass {
    pub effect: usize,
    /// `effect.pass`.
    pub name: String,
    pub pass: EffectPass,
    pub reads: Vec<FrameRead>,
    /// `(resource version, clear)`.
    pub writes: Vec<(usize, Option<[f32; 4]>)>,
    /// The material binding each write feeds (a compute pass's storage), beside `writes`.
    pub write_bindings: Vec<String>,
    pub culled: Option<Culled>,
}

/// A scene's frame, resolved.
#[derive(Debug, Clone)]
pub struct Frame {
    pub output_size: [u32; 2],
    pub effects: Vec<ResolvedEffect>,
    pub resources: Vec<FrameResource>,
    /// Every pass of every enabled effect, in declaration order.
    pub passes: Vec<FramePass>,
    /// Indices into `passes` of those that run, in order.
    pub order: Vec<usize>,
    pub output: usize,
    pub budget: u64,
}

impl Frame {
    /// Whether any running pass touches the resource (only those are created).
    pub fn live(&self, resource: usize) -> bool {
        self.order.iter().any(|&p| {
            let pass = &self.passes[p];
            pass.writes.iter().any(|(r, _)| *r == resource) || pass.reads.iter().any(|r| r.resource == Some(resource))
        })
    }

    /// Device bytes of the live resources of each effect, by effect name.
    pub fn memory_by_effect(&self) -> Vec<(String, u64)> {
        let mut out: Vec<(String, u64)> = self.effects.iter().map(|e| (e.effect.name.clone(), 0)).collect();
        for (i, r) in self.resources.iter().enumerate() {
            if self.live(i) {
                out[r.effect].1 += r.bytes;
            }
        }
        out
    }

    /// The resolved graph as text: passes in order with what they read and write, resources
    /// with format, size and memory, and what was culled and why (committed as snapshots).
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "output {}x{}", self.output_size[0], self.output_size[1]);
        let _ = writeln!(s, "\npasses, in order:");
        let name = |r: Option<usize>| r.map_or("(fallback)".to_owned(), |r| self.resources[r].name.clone());
        for (n, &p) in self.order.iter().enumerate() {
            let pass = &self.passes[p];
            let what = match &pass.pass.kind {
                PassKind::Scene { material_pass, view } => format!("scene {material_pass} from {}", view.name()),
                PassKind::Fullscreen { material } => format!("fullscreen {material}"),
                PassKind::Compute { material, .. } => {
                    let mut w = format!("compute {material}");
                    if let Some(r) = &pass.pass.rounds {
                        w.push_str(&format!(" loop {r}"));
                    }
                    match &pass.pass.repeat {
                        Some(Size::Fixed(n)) => w.push_str(&format!(" x{n}")),
                        Some(Size::Param(p) | Size::Resource(p)) => w.push_str(&format!(" x{p}")),
                        None => {}
                    }
                    w
                }
                PassKind::Particles { material, buffer } => format!("particles {material} of {buffer}"),
                PassKind::Copy => "copy".to_owned(),
            };
            let reads: Vec<String> = pass
                .reads
                .iter()
                .map(|r| {
                    if r.binding == name(r.resource) {
                        r.binding.clone()
                    } else {
                        format!("{}={}", r.binding, name(r.resource))
                    }
                })
                .collect();
            let writes: Vec<String> = pass
                .writes
                .iter()
                .map(|(r, c)| format!("{}{}", self.resources[*r].name, if c.is_some() { " (clear)" } else { "" }))
                .collect();
            let _ = writeln!(
                s,
                "  {:>2}. {:<28} {:<40} reads [{}] writes [{}]",
                n + 1,
                pass.name,
                what,
                reads.join(", "),
                writes.join(", ")
            );
        }
        let culled: Vec<&FramePass> = self.passes.iter().filter(|p| p.culled.is_some()).collect();
        if !culled.is_empty() {
            let _ = writeln!(s, "\nculled:");
            for p in culled {
                let _ = writeln!(s, "  {:<28} {}", p.name, p.culled.as_ref().map(Culled::describe).unwrap_or_default());
            }
        }
        let _ = writeln!(s, "\nresources:");
        let mut total = 0;
        for (i, r) in self.resources.iter().enumerate() {
            let live = self.live(i);
            let bytes = r.bytes;
            if live {
                total += bytes;
            }
            let (format, size) = match &r.decl {
                ResourceDecl::Target(t) => {
                    let [w, h] = t.size.extent(self.output_size);
                    (t.format.name().to_owned(), format!("{w:>5}x{h:<5}"))
                }
                ResourceDecl::Buffer(b) => (format!("[{}]", b.element), format!("{:>11}", r.elements)),
            };
            let _ = writeln!(
                s,
                "  {:<20} {:<11} {} {:>10} bytes  {}{}",
                r.name,
                format,
                size,
                bytes,
                self.effects[r.effect].effect.name,
                if live { "" } else { "  (not created: no running pass uses it)" }
            );
        }
        let _ = writeln!(s, "\nmemory by effect:");
        for (effect, bytes) in self.memory_by_effect() {
            let _ = writeln!(s, "  {effect:<20} {bytes:>10} bytes");
        }
        let _ = writeln!(s, "  {:<20} {total:>10} bytes of a budget of {}", "total", self.budget);
        s
    }

    /// The graph in Graphviz's dot language: passes as boxes, resource versions as ellipses.
    pub fn to_dot(&self) -> String {
        let mut s = String::from("digraph frame {\n  rankdir=LR;\n");
        for (i, r) in self.resources.iter().enumerate() {
            if self.live(i) {
                let what = r.decl.format().map_or("buffer", TargetFormat::name);
                let _ = writeln!(s, "  r{i} [label=\"{}\\n{}\" shape=ellipse];", r.name, what);
            }
        }
        for &p in &self.order {
            let pass = &self.passes[p];
            let _ = writeln!(s, "  p{p} [label=\"{}\" shape=box];", pass.name);
            for r in pass.reads.iter().filter_map(|r| r.resource) {
                let _ = writeln!(s, "  r{r} -> p{p};");
            }
            for (r, _) in &pass.writes {
                let _ = writeln!(s, "  p{p} -> r{r};");
            }
        }
        s.push_str("}\n");
        s
    }
}

/// A pass as [`plan`] sees it: resource indices it reads, and those it writes with whether the
/// write loads the previous contents.
#[derive(Debug, Clone, Default)]
pub struct PlanPass {
    pub reads: Vec<usize>,
    pub writes: Vec<(usize, bool)>,
    /// Passes that may not run whatever reads them.
    pub excluded: bool,
}

/// Which passes run: backwards from `outputs`, a pass is needed if it writes a resource a later
/// needed pass (or the output) wants; what it writes is then satisfied for earlier passes,
/// unless it loads it. Returns the needed passes in declaration order.
pub fn plan(passes: &[PlanPass], resource_count: usize, outputs: &[usize]) -> Vec<usize> {
    let mut needed = vec![false; passes.len()];
    let mut wanted = vec![false; resource_count];
    for &o in outputs {
        if o < resource_count {
            wanted[o] = true;
        }
    }
    for (i, pass) in passes.iter().enumerate().rev() {
        if pass.excluded || !pass.writes.iter().any(|(w, _)| wanted.get(*w).copied().unwrap_or(false)) {
            continue;
        }
        needed[i] = true;
        for &(w, loads) in &pass.writes {
            let reads_it = pass.reads.contains(&w);
            if let Some(x) = wanted.get_mut(w) {
                *x = loads || reads_it;
            }
        }
        for &r in &pass.reads {
            if let Some(x) = wanted.get_mut(r) {
                *x = true;
            }
        }
    }
    (0..passes.len()).filter(|&i| needed[i]).collect()
}

/// Resolves the effects `scene` enables against the library's `effects` and materials.
/// `draws(material_pass, view, texture)` says whether any object of the scene draws in a scene
/// pass (with `Some(texture)`: any whose material has that texture parameter).
pub fn resolve(
    scene: &Scene,
    effects: &[Effect],
    material: &dyn Fn(&str) -> Option<MaterialInfo>,
    draws: &dyn Fn(&str, View, Option<&str>) -> bool,
) -> Result<Frame, Diagnostics> {
    let mut diags = Diagnostics::default();
    let names: Vec<&str> = effects.iter().map(|e| e.name.as_str()).collect();
    let mut resolved: Vec<(usize, ResolvedEffect)> = Vec::new();
    for (order, u) in scene.effects.iter().enumerate() {
        let Some(effect) = effects.iter().find(|e| e.name == u.name) else {
            let hint = match closest(&u.name, &names) {
                Some(b) => format!("did you mean `{b}`?"),
                None => format!("the library's effects: {}", names.join(", ")),
            };
            diags.push(
                Diagnostic::at(&scene.file, u.span.clone(), format!("unknown effect `{}`", u.name))
                    .with_label("no effect file of this name")
                    .with_hint(hint),
            );
            continue;
        };
        if let Some(mut r) = resolve_use(scene, effect, u, &mut diags) {
            run_checks(scene, u, &mut r, &mut diags);
            resolved.push((order, r));
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    // Stage first, then the scene's order.
    resolved.sort_by_key(|(order, r)| (r.effect.stage, *order));
    let effects: Vec<ResolvedEffect> = resolved.into_iter().map(|(_, r)| r).collect();

    // Declared targets and buffers, each declared once.
    struct Declared {
        decl: ResourceDecl,
        effect: usize,
        current: Option<usize>,
        versions: u32,
        /// An earlier pass that would write it does not run: readers get the fallback.
        skipped_writer: bool,
    }
    let mut declared: Vec<Declared> = Vec::new();
    for (ei, e) in effects.iter().enumerate() {
        let targets = e.effect.targets.iter().cloned().map(ResourceDecl::Target);
        let buffers = e.effect.buffers.iter().cloned().map(ResourceDecl::Buffer);
        for t in targets.chain(buffers) {
            if let Some(prev) = declared.iter().find(|d| d.decl.name() == t.name()) {
                let other = &effects[prev.effect].effect;
                let (line, _) = other.file.line_col(prev.decl.span().start);
                let what = if t.buffer().is_some() { "buffer" } else { "target" };
                diags.push(
                    Diagnostic::at(
                        &e.effect.file,
                        t.span(),
                        format!("{what} `{}` is also declared by effect `{}`", t.name(), other.name),
                    )
                    .with_hint(format!(
                        "{}:{line} declares it first; a resource has one owner, other effects read or write it by name",
                        other.file.name
                    )),
                );
                continue;
            }
            // A target sized by a parameter: a square of that many texels.
            let mut t = t;
            if let ResourceDecl::Target(target) = &mut t {
                if let Some(p) = &target.size_param {
                    let n = e.effect.params.iter().position(|x| x.name == *p).map_or(1.0, |i| e.values[i][0]);
                    let n = n.clamp(1.0, 16384.0) as u32;
                    target.size = TargetSize::Fixed(n, n);
                }
            }
            declared.push(Declared { decl: t, effect: ei, current: None, versions: 0, skipped_writer: false });
        }
    }
    // A resource's bytes, and a buffer's elements: its largest count over the keyframes.
    let sized = |d: &Declared| -> (u64, u64) {
        match &d.decl {
            ResourceDecl::Target(t) => (t.bytes(scene.resolution), 0),
            ResourceDecl::Buffer(b) => {
                let e = &effects[d.effect];
                // Each parameter at its largest over the keyframes.
                let largest = |p: &str| {
                    let i = e.effect.params.iter().position(|x| x.name == p)?;
                    let now = e.values.get(i).and_then(|v| v.first().copied());
                    e.keys[i].iter().filter_map(|(_, v)| v.first().copied()).chain(now).reduce(f64::max)
                };
                let n = b.count.with(&largest);
                (n.saturating_mul(b.stride), n)
            }
        }
    };
    let mut resources: Vec<FrameResource> = Vec::new();
    let mut passes: Vec<FramePass> = Vec::new();
    let declared_names: Vec<String> = declared.iter().map(|d| d.decl.name().to_owned()).collect();
    let declared_refs: Vec<&str> = declared_names.iter().map(String::as_str).collect();
    let unknown = |e: &Effect, u: &ResourceUse| {
        let hint = match closest(&u.resource, &declared_refs) {
            Some(b) => format!("did you mean `{b}`?"),
            None => format!("the enabled effects declare: {}", declared_refs.join(", ")),
        };
        Diagnostic::at(
            &e.file,
            u.span.clone(),
            format!("`{}` is not a target or buffer of any enabled effect", u.resource),
        )
        .with_label("no such resource")
        .with_hint(hint)
    };
    // Which pass writes each target at all (for "read before written" messages).
    let writers_of = |name: &str| -> Vec<String> {
        effects
            .iter()
            .flat_map(|e| e.effect.passes.iter().map(move |p| (e, p)))
            .filter(|(_, p)| p.writes.iter().any(|w| w.resource == name))
            .map(|(e, p)| format!("{}.{}", e.effect.name, p.name))
            .collect()
    };
    for (ei, e) in effects.iter().enumerate() {
        let effect = &e.effect;
        for pass in &effect.passes {
            let runs = e.enabled(pass);
            let mut reads = Vec::new();
            // A particles pass reads its buffer, bound as the particle domain's `Particles`.
            let drawn = match &pass.kind {
                PassKind::Particles { buffer, .. } => {
                    let span = pass_value_span(effect, pass, "buffer");
                    Some(ResourceUse { resource: buffer.clone(), binding: "Particles".to_owned(), clear: None, span })
                }
                _ => None,
            };
            for r in pass.reads.iter().chain(&drawn) {
                // An optional read of a scene pass none of whose objects samples it: their
                // materials keep their defaults, and nothing need make it for this pass.
                if let PassKind::Scene { material_pass, view } = &pass.kind {
                    if pass.optional.contains(&r.resource) && !draws(material_pass, *view, Some(&r.resource)) {
                        continue;
                    }
                }
                let Some(di) = declared.iter().position(|d| d.decl.name() == r.resource) else {
                    // An optional read of what no enabled effect declares: the material's default.
                    if !pass.optional.contains(&r.resource) {
                        diags.push(unknown(effect, r));
                    }
                    continue;
                };
                if let (false, Some(t)) =
                    (matches!(pass.kind, PassKind::Compute { .. }), declared[di].decl.target().filter(|t| t.history))
                {
                    diags.push(
                        Diagnostic::at(
                            &effect.file,
                            r.span.clone(),
                            format!(
                                "pass `{}` samples `{}`, a history target: only compute passes bind its current image",
                                pass.name, t.name
                            ),
                        )
                        .with_label("a ping-pong pair")
                        .with_hint(
                            "have a compute pass write what the other passes sample into a target without `history`",
                        ),
                    );
                    continue;
                }
                // A buffer is one resource from its first use on; a persistent one holds last
                // frame's contents until a pass rewrites it, and one whose writer is disabled
                // holds zeros.
                let d = &declared[di];
                let in_place = d.decl.buffer().is_some() || d.decl.target().is_some_and(|t| t.history);
                if d.current.is_none() && (d.decl.persistent() || (in_place && d.skipped_writer)) {
                    let (bytes, elements) = sized(&declared[di]);
                    let d = &mut declared[di];
                    d.versions = 1;
                    resources.push(FrameResource {
                        name: d.decl.name().to_owned(),
                        decl: d.decl.clone(),
                        effect: d.effect,
                        version: 1,
                        bytes,
                        elements,
                    });
                    d.current = Some(resources.len() - 1);
                }
                let d = &declared[di];
                if let (PassKind::Particles { buffer, .. }, ResourceDecl::Target(_)) = (&pass.kind, &d.decl) {
                    if *buffer == r.resource {
                        diags.push(
                            Diagnostic::at(
                                &effect.file,
                                r.span.clone(),
                                format!("`{buffer}` is a target; a particles pass draws a buffer"),
                            )
                            .with_label("not a buffer"),
                        );
                        continue;
                    }
                }
                if let (PassKind::Particles { .. }, ResourceDecl::Buffer(b)) = (&pass.kind, &d.decl) {
                    if r.binding == "Particles" && b.stride != PARTICLE_STRIDE {
                        diags.push(
                            Diagnostic::at(&effect.file, r.span.clone(), format!(
                                "pass `{}` draws `{}`, whose element `{}` is {} bytes; a particles pass draws elements of {PARTICLE_STRIDE} bytes",
                                pass.name, b.name, b.element, b.stride
                            ))
                            .with_label("not a particle buffer")
                            .with_hint("use the include library's `Particle` (module `particles`): position and size, then velocity and life"),
                        );
                    }
                }
                if d.current.is_none() && !d.decl.persistent() && !d.skipped_writer {
                    let writers = writers_of(&r.resource);
                    let d2 = if writers.is_empty() {
                        Diagnostic::at(&effect.file, r.span.clone(), format!("pass `{}` reads `{}`, which no pass writes", pass.name, r.resource))
                            .with_label("never written")
                            .with_hint("add a pass that writes it, enable the effect that does, or mark it `persistent` to read last frame's")
                    } else {
                        Diagnostic::at(&effect.file, r.span.clone(), format!(
                            "pass `{}` reads `{}` before it is written (by {}): the passes form a cycle",
                            pass.name, r.resource, writers.join(", ")
                        ))
                        .with_label("read here, written later in the frame")
                        .with_hint("a pass reads what earlier passes wrote; to read last frame's contents mark the target `persistent`")
                    };
                    // A pass that is disabled may read what nothing writes: it never runs.
                    if runs {
                        diags.push(d2);
                    }
                }
                reads.push(FrameRead {
                    binding: r.binding.clone(),
                    resource: d.current,
                    fallback: d.decl.target().map_or(Fallback::Black, |t| t.fallback),
                    format: d.decl.format(),
                    repeat: d.decl.target().is_some_and(|t| t.repeat),
                });
            }
            let mut writes = Vec::new();
            let mut write_bindings = Vec::new();
            for w in &pass.writes {
                let Some(di) = declared.iter().position(|d| d.decl.name() == w.resource) else {
                    diags.push(unknown(effect, w));
                    continue;
                };
                let cube_view = matches!(pass.kind, PassKind::Scene { view: View::Cube, .. });
                let problem = match &declared[di].decl {
                    ResourceDecl::Target(t) if t.cube && !cube_view => Some((
                        "a cube target",
                        "only a scene pass drawn from the `cube` view renders into a cube's faces",
                        "a cube target",
                    )),
                    ResourceDecl::Target(t) if !t.cube && cube_view => Some((
                        t.format.name(),
                        "a pass drawn from the `cube` view renders into cube targets only",
                        "not a cube target",
                    )),
                    ResourceDecl::Target(t) => format_problem(&pass.kind, t.format)
                        .map(|m| (t.format.name(), m, "format does not suit the pass")),
                    ResourceDecl::Buffer(_) => (!matches!(pass.kind, PassKind::Compute { .. })).then_some((
                        "a buffer",
                        "only compute passes write buffers",
                        "not written by this kind of pass",
                    )),
                };
                if let Some((what, m, label)) = problem {
                    diags.push(
                        Diagnostic::at(
                            &effect.file,
                            w.span.clone(),
                            format!("pass `{}` writes `{}` ({what}): {m}", pass.name, w.resource),
                        )
                        .with_label(label),
                    );
                }
                if !runs {
                    declared[di].skipped_writer = true;
                    continue;
                }
                let (bytes, elements) = sized(&declared[di]);
                let d = &mut declared[di];
                let sampled = pass.reads.iter().any(|r| r.resource == w.resource);
                // Buffers, history pairs and persistent targets are updated in place.
                let in_place =
                    d.decl.buffer().is_some() || d.decl.persistent() || d.decl.target().is_some_and(|t| t.history);
                let new_version = d.current.is_none() || (sampled && !in_place);
                if new_version {
                    d.versions += 1;
                    let base = d.decl.name();
                    let name = if d.versions == 1 { base.to_owned() } else { format!("{base}#{}", d.versions) };
                    // A later version belongs to the effect whose pass made it (the glow's `hdr#2`).
                    let owner = if d.versions == 1 { d.effect } else { ei };
                    resources.push(FrameResource {
                        name,
                        decl: d.decl.clone(),
                        effect: owner,
                        version: d.versions,
                        bytes,
                        elements,
                    });
                    d.current = Some(resources.len() - 1);
                }
                writes.push((d.current.unwrap_or(0), w.clear));
                write_bindings.push(w.binding.clone());
            }
            if let PassKind::Copy = pass.kind {
                if let (Some(r), Some(w)) = (pass.reads.first(), pass.writes.first()) {
                    let (a, b) = (
                        declared.iter().find(|d| d.decl.name() == r.resource).and_then(|d| d.decl.target()),
                        declared.iter().find(|d| d.decl.name() == w.resource).and_then(|d| d.decl.target()),
                    );
                    if let (Some(a), Some(b)) = (a, b) {
                        if a.format != b.format || a.size != b.size {
                            diags.push(Diagnostic::at(&effect.file, w.span.clone(), format!(
                                "copy pass `{}` copies `{}` ({}, {}) into `{}` ({}, {}): formats and sizes must match",
                                pass.name, a.name, a.format.name(), a.size.describe(), b.name, b.format.name(), b.size.describe()
                            )).with_label("not the format and size of what it copies"));
                        }
                    }
                }
            }
            let culled = if !runs {
                Some(Culled::Disabled(pass.when.clone().unwrap_or_default()))
            } else if let PassKind::Scene { material_pass, view } = &pass.kind {
                (!draws(material_pass, *view, None)).then_some(Culled::NothingToDraw)
            } else {
                None
            };
            passes.push(FramePass {
                effect: ei,
                name: format!("{}.{}", effect.name, pass.name),
                pass: pass.clone(),
                reads,
                writes,
                write_bindings,
                culled,
            });
        }
    }
    // The output: the last version of the one target marked `output`.
    let outputs: Vec<(&Declared, &TargetDecl)> =
        declared.iter().filter_map(|d| d.decl.target().filter(|t| t.output).map(|t| (d, t))).collect();
    let output = match outputs.as_slice() {
        [(d, t)] => match d.current {
            Some(v) => Some(v),
            None => {
                let e = &effects[d.effect].effect;
                diags.push(Diagnostic::at(
                    &e.file,
                    t.span.clone(),
                    format!("the output `{}` is never written", t.name),
                ));
                None
            }
        },
        [] => {
            let span = scene.effects.first().map_or(0..0, |u| u.span.clone());
            diags.push(
                Diagnostic::at(&scene.file, span, "none of the scene's effects declares an output target")
                    .with_hint("enable an effect with a target marked `output = true` (the library's `tonemap`)"),
            );
            None
        }
        [(first, ft), (second, st), ..] => {
            let e = &effects[second.effect].effect;
            diags.push(
                Diagnostic::at(
                    &e.file,
                    st.span.clone(),
                    format!(
                        "a second output target `{}`; `{}` of effect `{}` is the frame's output already",
                        st.name, ft.name, effects[first.effect].effect.name
                    ),
                )
                .with_hint({
                    let first_file = &effects[first.effect].effect.file;
                    let (line, _) = first_file.line_col(ft.span.start);
                    format!(
                        "{}:{line} declares `{}`; a frame has one output: other effects write into it or before it",
                        first_file.name, ft.name
                    )
                }),
            );
            None
        }
    };
    if !diags.is_empty() {
        return Err(diags);
    }
    let output = output.unwrap_or(0);
    let plan_passes: Vec<PlanPass> = passes
        .iter()
        .map(|p| PlanPass {
            reads: p.reads.iter().filter_map(|r| r.resource).collect(),
            writes: p.writes.iter().map(|(r, c)| (*r, c.is_none())).collect(),
            excluded: p.culled.is_some(),
        })
        .collect();
    let order = plan(&plan_passes, resources.len(), &[output]);
    // The materials of the passes that run (a scene's pack holds only those; the library's
    // every effect file is checked whole when it is loaded, `check_effect_materials`).
    for &p in &order {
        let pass = &passes[p];
        if let Some(m) = pass.pass.kind.material() {
            check_material(&mut diags, &effects[pass.effect].effect, &pass.pass, m, material);
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    for (i, p) in passes.iter_mut().enumerate() {
        if p.culled.is_none() && !order.contains(&i) {
            p.culled = Some(Culled::Unused);
        }
    }
    // Reads of a version whose writer does not run get the fallback.
    let running_writes: Vec<usize> = order.iter().flat_map(|&p| passes[p].writes.iter().map(|(r, _)| *r)).collect();
    for p in &mut passes {
        for r in &mut p.reads {
            let buffer = r.resource.is_some_and(|v| resources[v].decl.buffer().is_some());
            if !buffer && r.resource.is_some_and(|v| !running_writes.contains(&v)) {
                r.resource = None;
            }
        }
    }
    let frame =
        Frame { output_size: scene.resolution, effects, resources, passes, order, output, budget: scene.memory_budget };
    check_budget(scene, &frame)?;
    Ok(frame)
}

/// The bytes of one element a particles pass draws: `Particle` of the `particles` module.
pub const PARTICLE_STRIDE: u64 = 32;

fn format_problem(kind: &PassKind, format: TargetFormat) -> Option<&'static str> {
    match kind {
        PassKind::Fullscreen { .. } if format.is_depth() => Some("a fullscreen pass renders colour, not depth"),
        PassKind::Compute { .. } if format.is_depth() => Some("a compute pass cannot write a depth target"),
        PassKind::Compute { .. } if matches!(format, TargetFormat::Rgba8Srgb) => {
            Some("a compute pass cannot store to an sRGB target")
        }
        _ => None,
    }
}

/// Every pass of `effect` that runs a material: the library has it, of the pass's domain, with
/// the axis values its `features` name.
pub fn check_effect_materials(effect: &Effect, material: &dyn Fn(&str) -> Option<MaterialInfo>) -> Diagnostics {
    let mut diags = Diagnostics::default();
    for pass in &effect.passes {
        if let Some(m) = pass.kind.material() {
            check_material(&mut diags, effect, pass, m, material);
        }
    }
    diags
}

fn check_material(
    diags: &mut Diagnostics,
    effect: &Effect,
    pass: &EffectPass,
    name: &str,
    material: &dyn Fn(&str) -> Option<MaterialInfo>,
) {
    let wanted = match pass.kind {
        PassKind::Compute { .. } => "compute",
        PassKind::Particles { .. } => "particle",
        _ => "fullscreen",
    };
    let span = pass_value_span(effect, pass, "material");
    match material(name) {
        None => diags.push(
            Diagnostic::at(
                &effect.file,
                span,
                format!("pass `{}` runs material `{name}`, which the library does not have", pass.name),
            )
            .with_hint("put the material beside the effect file, or fix the name"),
        ),
        Some(m) if m.domain != wanted => diags.push(
            Diagnostic::at(
                &effect.file,
                span,
                format!("pass `{}` is a {} pass, but `{name}` is a {} material", pass.name, pass.kind.name(), m.domain),
            )
            .with_label(format!("not a {wanted} material"))
            .with_hint(format!("a {} pass runs a material of domain \"{wanted}\"", pass.kind.name())),
        ),
        Some(m) => {
            for (axis, value, span) in &pass.features {
                let names: Vec<&str> = m.axes.iter().map(|(a, _)| a.as_str()).collect();
                match m.axes.iter().find(|(a, _)| a == axis) {
                    None => {
                        let hint = match closest(axis, &names) {
                            Some(b) => format!("did you mean `{b}`? `{name}` has: {}", names.join(", ")),
                            None if names.is_empty() => format!("`{name}` has no feature axes"),
                            None => format!("`{name}` has: {}", names.join(", ")),
                        };
                        diags.push(
                            Diagnostic::at(
                                &effect.file,
                                span.clone(),
                                format!("material `{name}` has no axis `{axis}`"),
                            )
                            .with_label("unknown axis")
                            .with_hint(hint),
                        );
                    }
                    Some((_, values)) if !values.contains(value) => diags.push(
                        Diagnostic::at(
                            &effect.file,
                            span.clone(),
                            format!("axis `{axis}` of `{name}` has no value `{value}`"),
                        )
                        .with_label("unknown value")
                        .with_hint(format!("its values: {}", values.join(", "))),
                    ),
                    Some(_) => {}
                }
            }
        }
    }
}

/// The axis values a pass binds its material with: those its `features` name, the first value
/// of every other axis. `axes` are the material's, in order.
pub fn pass_axis_values(pass: &EffectPass, axes: &[(String, Vec<String>)]) -> Vec<(String, String)> {
    axes.iter()
        .map(|(a, values)| {
            let chosen = pass.features.iter().find(|(x, _, _)| x == a).map(|(_, v, _)| v.clone());
            (a.clone(), chosen.unwrap_or_else(|| values.first().cloned().unwrap_or_default()))
        })
        .collect()
}

/// The span of `key`'s value in a pass's table of its effect file (the effect keeps only the
/// pass's span), or the pass's span where it cannot be found.
fn pass_value_span(effect: &Effect, pass: &EffectPass, key: &str) -> Range<usize> {
    let doc = toml::de::DeTable::parse(&effect.file.text).ok();
    let found = doc.as_ref().and_then(|doc| {
        let toml::de::DeValue::Array(items) = doc.get_ref().get("passes")?.get_ref() else { return None };
        let item = items.iter().find(|i| i.span() == pass.span)?;
        let toml::de::DeValue::Table(t) = item.get_ref() else { return None };
        t.get(key).map(|v| v.span())
    });
    found.unwrap_or_else(|| pass.span.clone())
}

fn check_budget(scene: &Scene, frame: &Frame) -> Result<(), Diagnostics> {
    let total: u64 = frame.memory_by_effect().iter().map(|(_, b)| b).sum();
    if total <= frame.budget {
        return Ok(());
    }
    let (mut worst, mut worst_bytes) = (0, 0);
    for (i, r) in frame.resources.iter().enumerate() {
        let b = r.bytes;
        if frame.live(i) && b > worst_bytes {
            (worst, worst_bytes) = (i, b);
        }
    }
    let r = &frame.resources[worst];
    let e = &frame.effects[r.effect].effect;
    Err(Diagnostic::at(
        &e.file,
        r.decl.span(),
        format!(
            "the frame needs {} of render targets and buffers, over the scene's budget of {}; the largest is `{}` of effect `{}`, {}",
            bytes_and_mib(total),
            bytes_and_mib(frame.budget),
            r.name,
            e.name,
            bytes_and_mib(worst_bytes)
        ),
    )
    .with_hint(format!("lower the output size, shrink the target, or raise `memory_budget_mb` in {}", scene.file.name))
    .into())
}

/// `268435456 bytes (256.0 MiB)`: the scene's budget is given in MiB.
fn bytes_and_mib(bytes: u64) -> String {
    format!("{bytes} bytes ({:.1} MiB)", bytes as f64 / f64::from(1 << 20))
}

/// The effect's named checks: each sets the parameters it provides (a scene may not override
/// them), or refuses the scene.
fn run_checks(scene: &Scene, u: &EffectUse, r: &mut ResolvedEffect, diags: &mut Diagnostics) {
    for check in r.effect.checks.clone() {
        let provided = crate::checks::outputs(&check);
        let scene_sets = u
            .params
            .iter()
            .map(|(n, _, s)| (n, s))
            .chain(u.keys.iter().flat_map(|k| k.values.iter().map(|(n, _, s)| (n, s))));
        for (name, span) in scene_sets {
            if provided.contains(&name.as_str()) {
                diags.push(
                    Diagnostic::at(
                        &scene.file,
                        span.clone(),
                        format!("`{}.{name}` is set by the effect's `{check}` check", r.effect.name),
                    )
                    .with_label("not the scene's to set")
                    .with_hint(
                        "the check derives it from the scene's settings (the [water] table for `wave_equation`)",
                    ),
                );
            }
        }
        match crate::checks::run(&check, scene) {
            Ok(outcome) => {
                for (name, value) in outcome.values {
                    if let Some(i) = r.effect.params.iter().position(|p| p.name == name) {
                        r.values[i] = vec![value];
                    }
                }
                r.checks.push(outcome.summary);
            }
            Err(d) => diags.push(d),
        }
    }
}

/// One scene use of an effect: overrides and keyframes checked against its parameters.
fn resolve_use(scene: &Scene, effect: &Effect, u: &EffectUse, diags: &mut Diagnostics) -> Option<ResolvedEffect> {
    let before = diags.len();
    let mut values: Vec<Vec<f64>> = effect.params.iter().map(|p| p.default.clone()).collect();
    let names: Vec<&str> = effect.params.iter().map(|p| p.name.as_str()).collect();
    let lookup = |name: &str,
                  value: &SceneValue,
                  span: &Range<usize>,
                  diags: &mut Diagnostics|
     -> Option<(usize, Vec<f64>)> {
        let Some(i) = effect.params.iter().position(|p| p.name == name) else {
            let hint = match closest(name, &names) {
                Some(b) => format!("did you mean `{b}`? `{}` has: {}", effect.name, names.join(", ")),
                None if names.is_empty() => format!("effect `{}` has no parameters", effect.name),
                None => format!("`{}` has: {}", effect.name, names.join(", ")),
            };
            diags.push(
                Diagnostic::at(
                    &scene.file,
                    span.clone(),
                    format!("effect `{}` has no parameter `{name}`", effect.name),
                )
                .with_label("unknown parameter")
                .with_hint(hint),
            );
            return None;
        };
        let p = &effect.params[i];
        match value.as_type(p.ty) {
            Some(v) => {
                if let Some(problem) = v.iter().find_map(|x| crate::narrow::f32_narrowing_problem(*x)) {
                    diags.push(
                        Diagnostic::at(&scene.file, span.clone(), format!("`{}.{name}`: {problem}", effect.name))
                            .with_label("not a 32-bit float")
                            .with_hint(crate::narrow::NARROWING_HINT),
                    );
                    return None;
                }
                if let Some((lo, hi)) = p.range {
                    if let Some(x) = v.iter().find(|x| **x < lo || **x > hi) {
                        diags.push(
                            Diagnostic::at(
                                &scene.file,
                                span.clone(),
                                format!("`{}.{name}` is {x}, outside its range [{lo}, {hi}]", effect.name),
                            )
                            .with_label("out of range")
                            .with_hint(p.doc.clone().map_or_else(
                                || format!("declared in {}", effect.file.name),
                                |d| format!("{name}: {d}"),
                            )),
                        );
                        return None;
                    }
                }
                Some((i, v))
            }
            None => {
                diags.push(
                    Diagnostic::at(
                        &scene.file,
                        span.clone(),
                        format!("`{}.{name}` is a {}, the scene gives {}", effect.name, p.ty.name(), value.describe()),
                    )
                    .with_label("wrong type")
                    .with_hint(format!("a {} is {}", p.ty.name(), type_example(p.ty))),
                );
                None
            }
        }
    };
    let mut keys: Vec<Vec<(f32, Vec<f64>)>> = vec![Vec::new(); effect.params.len()];
    for (name, value, span) in &u.params {
        if let SceneValue::Follow { object, offset } = value {
            if let Some(Followed { index: i, position, moves }) = follow(scene, effect, name, object, span, diags) {
                let at = |p: [f32; 3]| (0..3).map(|c| f64::from(p[c]) + offset[c]).collect::<Vec<f64>>();
                values[i] = at(position);
                keys[i] = moves.into_iter().map(|(t, p)| (t, at(p))).collect();
                if let Some(key) = u.keys.iter().find(|k| k.values.iter().any(|(n, _, _)| n == name)) {
                    let (line, _) =
                        scene.file.line_col(key.values.iter().find(|(n, _, _)| n == name).expect("found").2.start);
                    diags.push(
                        Diagnostic::at(
                            &scene.file,
                            span.clone(),
                            format!("`{}.{name}` follows `{object}` and is keyframed too (line {line})", effect.name),
                        )
                        .with_label("follows an object")
                        .with_hint("it moves with the object's keys; remove its own keys or the `follow`"),
                    );
                }
            }
        } else if let Some((i, v)) = lookup(name, value, span, diags) {
            values[i] = v;
        }
    }
    for key in &u.keys {
        for (name, value, span) in &key.values {
            if let Some((i, v)) = lookup(name, value, span, diags) {
                keys[i].push((key.time, v));
            }
            // Passes are created once for the whole render, so a keyframe of a pass's `when`
            // would silently change nothing.
            if let Some(pass) = effect.passes.iter().find(|p| p.when_param() == Some(name.as_str())) {
                diags.push(
                    Diagnostic::at(
                        &scene.file,
                        span.clone(),
                        format!(
                            "`{}.{name}` decides whether pass `{}` runs, which is settled once for the whole render",
                            effect.name, pass.name
                        ),
                    )
                    .with_label("cannot be keyframed")
                    .with_hint(format!(
                        "set it under [effects.{}] for the whole scene; to fade the effect out over time, keyframe a \
                         parameter its material reads",
                        effect.name
                    )),
                );
            }
        }
    }
    (diags.len() == before).then_some(ResolvedEffect { effect: effect.clone(), values, keys, checks: Vec::new() })
}

/// What a parameter that follows an object takes from it.
struct Followed {
    /// The parameter's index.
    index: usize,
    /// The object's own position, and its position keys.
    position: [f32; 3],
    moves: Vec<(f32, [f32; 3])>,
}

/// A `vec3` parameter `name` of `effect` following scene object `object`.
fn follow(
    scene: &Scene,
    effect: &Effect,
    name: &str,
    object: &str,
    span: &Range<usize>,
    diags: &mut Diagnostics,
) -> Option<Followed> {
    let at = |message: String| Diagnostic::at(&scene.file, span.clone(), message);
    let Some(i) = effect.params.iter().position(|p| p.name == name) else {
        diags.push(at(format!("effect `{}` has no parameter `{name}`", effect.name)).with_label("unknown parameter"));
        return None;
    };
    if effect.params[i].ty != EffectParamType::Vec3 {
        diags.push(
            at(format!(
                "`{}.{name}` is a {}; only a vec3 can follow an object",
                effect.name,
                effect.params[i].ty.name()
            ))
            .with_label("follows an object"),
        );
        return None;
    }
    let Some(o) = scene.objects.iter().find(|o| o.name == object) else {
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        let d = at(format!("`{}.{name}` follows `{object}`, which is not an object of the scene", effect.name))
            .with_label("no such object");
        diags.push(match closest(object, &names) {
            Some(b) => d.with_hint(format!("did you mean `{b}`?")),
            None => d,
        });
        return None;
    };
    let moves = o.keys.iter().filter_map(|k| Some((k.time, k.position?))).collect();
    Some(Followed { index: i, position: o.position, moves })
}

fn type_example(ty: EffectParamType) -> &'static str {
    match ty {
        EffectParamType::Float => "a number, like 0.5",
        EffectParamType::Int => "an integer, like 4",
        EffectParamType::Bool => "true or false",
        EffectParamType::Vec2 => "two numbers, like [0.5, 1.0]",
        EffectParamType::Vec3 => "three numbers, like [0.0, 1.0, 0.0]",
        EffectParamType::Vec4 => "four numbers, like [0.0, 0.25, 1.0, 16.0]",
        EffectParamType::Color => "three numbers of linear RGB, like [1.0, 0.8, 0.6]",
    }
}
