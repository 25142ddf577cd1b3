//! Setup of a render, everything before the first frame: the scene's effects resolved into a
//! frame ([`downpour_dsl::frame::resolve`], from the effect files the pack carries), the
//! permutation check, meshes and textures, the frame graph of the running passes, pipelines,
//! buffers and descriptor sets, gathered in a [`Renderer`] that [`super::frame`] records frames
//! with. Every pass is one of the generic kinds: `scene` draws the objects that take part in
//! its material pass, `fullscreen` one material over its inputs.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::effect::Size;
use downpour_dsl::effect::{Fallback, PassKind, PassParam, TargetFormat, Update, View};
use downpour_dsl::effect_parse::parse_effect;
use downpour_dsl::frame::{self, Frame, ResourceDecl};
use downpour_dsl::layout::{BindingDesc, BindingKind};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{ParamOverride, Scene};
use downpour_dsl::{Diagnostics, SourceFile};

use super::{RenderError, RenderOptions};
use crate::frame_data::{self, ROTATION_TEXTURE_SIZE};
use crate::graph::{FrameGraph, GraphBuilder, PassDecl, PassId, TargetDesc, TargetId, TargetSize};
use crate::math::{Mat4, Vec3};
use crate::passes::scene::{self as scene_pass, material_info};
use crate::passes::{allocate_sets, Bound, Dispatch, Draw, Pairs, Work};
use crate::scene_gpu::{self, BlockSupport, GpuMesh, MeshData, TextureCache, TextureEncoding, VertexPacking};
use crate::shaders::{target_format, PassTargets, PipelineDesc, PipelineLibrary, SHADOW_FORMAT};
use crate::vulkan::{
    vk, Access, Buffer, BufferDesc, DescriptorPool, Device, GpuTimer, Image, PipelineCache, Sampler, SamplerDesc,
};

/// Samplers every pass shares.
struct Samplers {
    material: Sampler,
    /// RGBS lightmaps are sampled unfiltered: blending two texels whose 2-bit scales differ
    /// blends rgb and scale separately and decodes to more than either (a bright ring wherever
    /// the baked light crosses a scale step).
    lightmap: Sampler,
    target: Sampler,
    shadow: Sampler,
    rotation: Sampler,
}

/// A fullscreen pass's parameter block, rewritten each frame when its effect keyframes it.
pub(super) struct ParamUpdate {
    pub(super) buffer: usize,
    pub(super) pass: usize,
    /// Index into the pack's layouts: the material's parameter block.
    pub(super) layout: u32,
}

/// The parameter block of an object with keyframes (`[[objects.keys]]`), rewritten each frame.
pub(super) struct ObjectUpdate {
    pub(super) buffer: usize,
    pub(super) object: usize,
    /// Index into the pack's layouts: the material's parameter block.
    pub(super) layout: u32,
}

/// A scene pass drawn into the six faces of a cube, from a centre its `args` give.
pub(super) struct CubeView {
    /// One frame-globals block a face.
    pub(super) buffers: Vec<Buffer>,
    /// The frame's pass and the graph's.
    pub(super) pass: usize,
    pub(super) graph: PassId,
    /// Texels of a face's side.
    pub(super) size: u32,
    /// `update = "on_change"`: drawn only when the centre moved since it was last drawn.
    pub(super) on_change: bool,
    /// The centre it was last drawn from.
    pub(super) drawn_at: Option<[f32; 3]>,
}

/// An object whose keys move or turn it: its draw data, rewritten each frame.
pub(super) struct Motion {
    pub(super) buffer: usize,
    pub(super) object: usize,
    pub(super) packing: VertexPacking,
}

/// A pass's parameter or argument: a constant, or the value of its effect's parameter of that
/// name among `values` (its effect's values at some time).
fn pass_value(effect: &frame::ResolvedEffect, values: &[Vec<f64>], p: &PassParam) -> Option<Vec<f64>> {
    match p {
        PassParam::Const(v) => Some(v.clone()),
        PassParam::Param(name) => effect.effect.params.iter().position(|x| x.name == *name).map(|j| values[j].clone()),
    }
}

/// The numbers of pass `p`'s `args` at `time`: constants, and its effect's parameters there.
pub(super) fn pass_args(frame: &Frame, p: usize, time: f32) -> Vec<f64> {
    let fp = &frame.passes[p];
    let effect = &frame.effects[fp.effect];
    let values = effect.values_at(time);
    fp.pass.args.iter().flat_map(|a| pass_value(effect, &values, a).unwrap_or_default()).collect()
}

/// Everything a frame records with, kept alive for as long as the render runs.
pub(super) struct Renderer<'a> {
    pub(super) device: &'a Device,
    pub(super) scene: &'a Scene,
    pub(super) library: PipelineLibrary,
    pub(super) frame: Frame,
    pub(super) graph: FrameGraph,
    pub(super) extent: vk::Extent2D,
    pub(super) meshes: Vec<GpuMesh>,
    pub(super) bounds: (Vec3, Vec3),
    pub(super) camera_globals: Buffer,
    pub(super) shadow_globals: Buffer,
    pub(super) overhead_globals: Buffer,
    /// The six faces' frame globals of each pass into a cube.
    pub(super) cube_globals: Vec<CubeView>,
    /// The draw data of each object that keys move, rewritten each frame.
    pub(super) motions: Vec<Motion>,
    /// How many frames each pass of the graph ran, by name.
    pub(super) pass_runs: Vec<(PassId, String, u32)>,
    /// The frame globals of each reflection view, with its plane and stretch.
    pub(super) reflection_globals: Vec<(Buffer, [f32; 3])>,
    /// The target size of the passes drawn from overhead, when there are any.
    pub(super) overhead_size: Option<[u32; 2]>,
    /// The draws of each graph pass.
    pub(super) work: HashMap<PassId, Vec<Work>>,
    pub(super) param_updates: Vec<ParamUpdate>,
    pub(super) object_updates: Vec<ObjectUpdate>,
    pub(super) buffers: Vec<Buffer>,
    pub(super) timer: Option<GpuTimer>,
    pub(super) readback: Buffer,
    pub(super) display: TargetId,
    /// The buffers [`RenderOptions::capture`] names: name, graph resource, read-back copy.
    pub(super) captures: Vec<(String, TargetId, Buffer)>,
    /// Which image of each ping-pong pair is current, from frame to frame.
    pub(super) pairs: Pairs,
    /// Kept alive for the descriptor sets that point at them; its statistics go in the report.
    pub(super) textures: TextureCache,
    _fixed: Vec<Image>,
    _particle_draw: Buffer,
    _samplers: Samplers,
    _pool: DescriptorPool,
}

/// Scene paths arrive resolved against the scene's folder (`load_scene` does it); scenes built
/// in code may give them relative to `root`.
fn resolve_path(root: &Path, path: &Path) -> PathBuf {
    if path.is_absolute() || path.exists() {
        path.to_owned()
    } else {
        root.join(path)
    }
}

/// What the texture bound to a material's `binding` holds, from the binding's name and, for
/// one the name leaves linear, its pixels. With [`scene_gpu::texture_format`] (the format of
/// each kind, on the device) this is the rule that stores a texture:
///
/// | binding | encoding | stored as |
/// |---|---|---|
/// | name has `normal` | `Normal` | BC5: x, y (z rebuilt by `normal_from_map`) |
/// | name has `albedo`, `color`, `colour` or `diffuse` | `Color` | BC1 sRGB; BC3 sRGB with alpha |
/// | name has `height`, `chipping`, `rain_streaks`, `puddle_depth` or `mask`; or any other name bound to a grey opaque image (r = g = b, a = 255) | `Mask` | BC4, read grey |
/// | anything else (flipbooks, rainfall streaks, friction) | `Linear` | RGBA8 |
///
/// A texture whose sides are not multiples of 4 (the 1×1 built-ins), or on a device that does
/// not sample the format, is stored uncompressed in the same encoding (RGBA8, sRGB for
/// colour). Lightmaps are bound by the scene, not by name: RGBS and linear, uncompressed.
fn texture_encoding(binding: &str, pixels: &scene_gpu::Pixels) -> TextureEncoding {
    let named = |words: &[&str]| words.iter().any(|w| binding.contains(w));
    if named(&["normal"]) {
        TextureEncoding::Normal
    } else if named(&["albedo", "color", "colour", "diffuse"]) {
        TextureEncoding::Color
    } else if named(&["height", "chipping", "rain_streaks", "puddle_depth", "mask"]) || pixels.is_grey() {
        TextureEncoding::Mask
    } else {
        TextureEncoding::Linear
    }
}

/// The effect files a pack carries, parsed (a problem is reported at the effect file's line).
pub fn pack_effects(pack: &Pack) -> Result<Vec<downpour_dsl::effect::Effect>, Diagnostics> {
    let mut diags = Diagnostics::default();
    let mut out = Vec::new();
    for e in &pack.manifest.effects {
        match parse_effect(Arc::new(SourceFile::new(e.file.as_str(), e.file.as_str(), e.text.as_str()))) {
            Ok(mut effect) => {
                // The include library's struct strides, as the build that made the pack saw them.
                let stride = |name: &str| e.strides.iter().find(|(n, _)| n == name).map(|(_, s)| *s);
                let known: Vec<&str> = e.strides.iter().map(|(n, _)| n.as_str()).collect();
                diags.extend(effect.link_elements(&stride, &known));
                out.push(effect);
            }
            Err(d) => diags.extend(d),
        }
    }
    if diags.is_empty() {
        Ok(out)
    } else {
        Err(diags)
    }
}

/// The frame `scene` renders at `output` size with `library`'s pack: its effects resolved,
/// objects drawing by the compiler's rule.
pub fn resolve_frame(scene: &Scene, library: &PipelineLibrary, output: [u32; 2]) -> Result<Frame, RenderError> {
    let effects = pack_effects(library.pack()).map_err(RenderError::Diagnostics)?;
    let has_shadow_light = scene.lights.iter().any(|l| l.casts_shadow);
    let info = |name: &str| library.material(name).map(material_info);
    let draws = |material_pass: &str, view: View, texture: Option<&str>| {
        (view != View::ShadowLight || has_shadow_light)
            && scene.objects.iter().any(|o| {
                scene_pass::draws_in(library, o, material_pass, view)
                    && texture.is_none_or(|t| {
                        library.material(&o.material).is_some_and(|m| m.textures.iter().any(|x| x == t))
                    })
            })
    };
    let mut sized = scene.clone();
    sized.resolution = output;
    frame::resolve(&sized, &effects, &info, &draws).map_err(RenderError::Diagnostics)
}

/// The graph's size of an effect file's target size.
fn graph_size(size: downpour_dsl::effect::TargetSize) -> TargetSize {
    match size {
        downpour_dsl::effect::TargetSize::Output => TargetSize::Full,
        downpour_dsl::effect::TargetSize::Divided(d) => TargetSize::Divided(d),
        downpour_dsl::effect::TargetSize::Fixed(w, h) => TargetSize::Fixed(w, h),
    }
}

/// The material, domain and material pass of a pass kind that runs one material.
fn material_pass_of(kind: &PassKind) -> Option<(&str, &'static str, &'static str)> {
    match kind {
        PassKind::Fullscreen { material } => Some((material, "fullscreen", "post")),
        PassKind::Compute { material, .. } => Some((material, "compute", "simulate")),
        PassKind::Particles { material, .. } => Some((material, "particle", "transparent")),
        _ => None,
    }
}

/// A compute pass's invocations in x and y: numbers, `int` parameters of its effect, or the
/// size of a resource (a target's texels, a buffer's elements).
fn dispatch_size(frame: &Frame, pass: usize, threads: &[Size; 2]) -> [u32; 2] {
    let resource = |name: &str| -> [u32; 2] {
        match frame.resources.iter().find(|r| r.decl.name() == name) {
            Some(r) => match &r.decl {
                ResourceDecl::Target(t) => t.size.extent(frame.output_size),
                ResourceDecl::Buffer(_) => [u32::try_from(r.elements).unwrap_or(u32::MAX), 1],
            },
            None => [0, 0],
        }
    };
    let one = |size: &Size, axis: usize| -> u32 {
        match size {
            Size::Resource(r) => resource(r)[axis],
            other => size_value(frame, pass, other),
        }
    };
    match threads {
        // A resource's name alone: its whole size.
        [Size::Resource(r), Size::Fixed(0)] => resource(r),
        [x, y] => [one(x, 0), one(y, 1)],
    }
}

/// A count of a pass: a number, or an `int` parameter of its effect (its value before keyframes).
fn size_value(frame: &Frame, pass: usize, size: &Size) -> u32 {
    let effect = &frame.effects[frame.passes[pass].effect];
    match size {
        Size::Fixed(n) => *n,
        Size::Param(p) => effect.value(p, 0.0).and_then(|v| v.first().copied()).map_or(0, |v| v.max(0.0) as u32),
        Size::Resource(_) => 0,
    }
}

/// A pass's parameter overrides at `time`: constants, and the effect's parameters it names.
fn pass_params(frame: &Frame, pass: usize, time: f32) -> Vec<(String, ParamOverride)> {
    let fp = &frame.passes[pass];
    let effect = &frame.effects[fp.effect];
    let values = effect.values_at(time);
    fp.pass
        .params
        .iter()
        .filter_map(|(name, value, _)| {
            let v = pass_value(effect, &values, value)?;
            Some((name.clone(), ParamOverride::Scalars(v)))
        })
        .collect()
}

impl<'a> Renderer<'a> {
    pub(super) fn new(
        device: &'a Device,
        scene: &'a Scene,
        pack: Arc<Pack>,
        options: &RenderOptions,
    ) -> Result<Self, RenderError> {
        let [width, height] = options.size.unwrap_or(scene.resolution);
        if width == 0 || height == 0 {
            return Err(RenderError::Scene(format!("the output size {width}x{height} is empty")));
        }
        let extent = vk::Extent2D { width, height };
        let cache = match &options.pipeline_cache {
            Some(path) => Some(PipelineCache::load(device, path)?),
            None => None,
        };
        let mut library = PipelineLibrary::new(Arc::clone(&pack), cache);
        // The modules spirv-val passed are recorded beside the pipeline cache.
        if let Some(path) = &options.pipeline_cache {
            library = library.with_validation_record(&path.with_file_name("spirv-validated.txt"));
        }

        // Permutations first: a scene the pack cannot draw fails before anything is loaded.
        let shadow_lights = scene.lights.iter().filter(|l| l.casts_shadow).count();
        if shadow_lights > 1 {
            return Err(RenderError::Scene(format!(
                "{shadow_lights} lights cast shadows; the renderer has one shadow map (one light)"
            )));
        }
        for object in &scene.objects {
            scene_pass::object_material(&library, object)?;
        }
        let frame = resolve_frame(scene, &library, [width, height])?;
        // Which permutation each object binds in each running scene pass.
        let mut scene_keys: HashMap<(usize, usize), downpour_dsl::PermutationKey> = HashMap::new();
        for &p in &frame.order {
            if let PassKind::Scene { material_pass, view } = &frame.passes[p].pass.kind {
                for (i, object) in scene.objects.iter().enumerate() {
                    if scene_pass::draws_in(&library, object, material_pass, *view) {
                        scene_keys.insert((p, i), scene_pass::object_permutation(&library, object, material_pass)?);
                    }
                }
            }
        }
        // Fullscreen, compute and particle materials, with the axis values of the pass's
        // `features` (the first value of every other axis).
        let mut pass_keys: HashMap<usize, downpour_dsl::PermutationKey> = HashMap::new();
        for &p in &frame.order {
            let fp = &frame.passes[p];
            if let Some((material, domain, pass)) = material_pass_of(&fp.pass.kind) {
                let missing =
                    || RenderError::MissingPostMaterial { material: material.to_owned(), pass: fp.name.clone() };
                let entry = library.material(material).filter(|m| m.domain == domain).ok_or_else(missing)?;
                let axes = frame::pass_axis_values(&fp.pass, &material_info(entry).axes);
                let key = scene_pass::select_permutation(&library, entry, pass, &axes).ok_or_else(missing)?;
                pass_keys.insert(p, key);
            }
        }

        // The graph: the live resource versions as targets, the running passes in frame order.
        let mut builder = GraphBuilder::new(extent);
        if options.keep_unused {
            builder.keep_unused();
        }
        let mut targets: Vec<Option<TargetId>> = Vec::with_capacity(frame.resources.len());
        // The second image of each ping-pong pair, and the pair's index.
        let mut second: HashMap<usize, TargetId> = HashMap::new();
        let mut pair_of: HashMap<usize, usize> = HashMap::new();
        for (i, r) in frame.resources.iter().enumerate() {
            if !(frame.live(i) || options.keep_unused) {
                targets.push(None);
                continue;
            }
            targets.push(Some(builder.target(match &r.decl {
                ResourceDecl::Target(t) => {
                    let mut desc = TargetDesc::new(r.name.clone(), target_format(t.format), graph_size(t.size));
                    if t.persistent {
                        desc = desc.persistent();
                    }
                    if t.cube {
                        desc = desc.cube();
                    }
                    desc
                }
                ResourceDecl::Buffer(_) => TargetDesc::buffer(r.name.clone(), r.bytes),
            })));
            if let ResourceDecl::Target(t) = &r.decl {
                if t.history {
                    let desc =
                        TargetDesc::new(format!("{} (pair)", r.name), target_format(t.format), graph_size(t.size));
                    second.insert(i, builder.target(if t.persistent { desc.persistent() } else { desc }));
                    pair_of.insert(i, pair_of.len());
                }
            }
        }
        if options.keep_unused {
            // As if every effect of the pack were on: their other targets are created too.
            let effects = pack_effects(&pack).map_err(RenderError::Diagnostics)?;
            for e in &effects {
                for t in &e.targets {
                    if !frame.resources.iter().any(|r| r.decl.name() == t.name) {
                        let name = format!("{} (unused)", t.name);
                        // A target sized by a parameter takes the parameter's default.
                        let size = match t.size_param.as_deref().and_then(|p| e.param(p)) {
                            Some(p) => {
                                let n = p.default.first().copied().unwrap_or(1.0).clamp(1.0, 16384.0) as u32;
                                downpour_dsl::effect::TargetSize::Fixed(n, n)
                            }
                            None => t.size,
                        };
                        builder.target(TargetDesc::new(name, target_format(t.format), graph_size(size)));
                    }
                }
            }
        }
        let target = |r: usize| targets[r].ok_or_else(|| RenderError::Scene(format!("resource {r} was not declared")));
        // Both images of a resource: one, or a ping-pong pair's two.
        let images_of = |r: usize| -> Result<Vec<TargetId>, RenderError> {
            Ok(std::iter::once(target(r)?).chain(second.get(&r).copied()).collect())
        };
        let mut graph_pass: HashMap<usize, PassId> = HashMap::new();
        let mut copies: Vec<(usize, TargetId, TargetId)> = Vec::new();
        // Consecutive compute passes of one effect that loop over one parameter share a graph
        // pass: their rounds interleave. `(first pass, parameter)` of each such group.
        let mut rounds_of: HashMap<PassId, (usize, String)> = HashMap::new();
        let mut previous: Option<(usize, String, PassId)> = None;
        let mut pending: Option<(PassDecl, usize, String)> = None;
        let mut members: Vec<usize> = Vec::new();
        let flush = |builder: &mut GraphBuilder,
                     pending: &mut Option<(PassDecl, usize, String)>,
                     members: &mut Vec<usize>,
                     graph_pass: &mut HashMap<usize, PassId>,
                     rounds_of: &mut HashMap<PassId, (usize, String)>| {
            if let Some((decl, first, param)) = pending.take() {
                let id = builder.pass(decl);
                for m in members.drain(..) {
                    graph_pass.insert(m, id);
                }
                rounds_of.insert(id, (first, param));
            }
        };
        for &p in &frame.order {
            let fp = &frame.passes[p];
            let mut decl = PassDecl::new(fp.name.clone());
            if let PassKind::Scene { view: View::Cube, .. } = fp.pass.kind {
                decl = decl.cube_faces();
            }
            let compute = matches!(fp.pass.kind, PassKind::Compute { .. });
            if let PassKind::Copy = fp.pass.kind {
                // Frame resolution checked one read and one write of one format and size.
                let from = fp.reads.first().and_then(|r| r.resource);
                let to = fp.writes.first().map(|(w, _)| *w);
                if let (Some(from), Some(to)) = (from, to) {
                    decl = decl.copy_from(target(from)?).copy_to(target(to)?);
                    copies.push((p, target(from)?, target(to)?));
                }
                flush(&mut builder, &mut pending, &mut members, &mut graph_pass, &mut rounds_of);
                graph_pass.insert(p, builder.pass(decl));
                continue;
            }
            // How the pass's material binds each input (a compute kernel loads storage images).
            let storage_binding = |binding: &str| -> bool {
                pass_keys.get(&p).and_then(|k| library.permutation(*k)).is_some_and(|e| {
                    library
                        .reflection(e.layout)
                        .bindings
                        .iter()
                        .any(|b| b.name == binding && b.kind == BindingKind::StorageImage)
                })
            };
            let mut used: Vec<TargetId> = Vec::new();
            for &(r, clear) in &fp.writes {
                for t in images_of(r)? {
                    if used.contains(&t) {
                        continue;
                    }
                    used.push(t);
                    decl = match frame.resources[r].decl.format() {
                        _ if compute => decl.storage(t),
                        Some(f) if f.is_depth() => decl.depth(t, clear.map(|c| c[0])),
                        _ => decl.color(t, clear),
                    };
                }
            }
            for read in &fp.reads {
                let Some(r) = read.resource else { continue };
                let buffer = frame.resources[r].decl.buffer().is_some();
                for t in images_of(r)? {
                    if used.contains(&t) {
                        continue;
                    }
                    used.push(t);
                    decl = match (&fp.pass.kind, buffer) {
                        (PassKind::Compute { .. }, false) if storage_binding(&read.binding) => decl.storage(t),
                        (PassKind::Compute { .. }, _) => decl.read(t, Access::ComputeShaderRead),
                        (PassKind::Particles { .. }, true) => decl.read(t, Access::VertexShaderRead),
                        _ => decl.read(t, Access::FragmentShaderRead),
                    };
                }
            }
            let rounds = fp.pass.rounds.clone().filter(|_| compute);
            match (rounds, &mut pending) {
                (Some(param), Some((group, _, current)))
                    if *current == param && previous.as_ref().is_some_and(|(e, _, _)| *e == fp.effect) =>
                {
                    for u in decl.reads.into_iter() {
                        if !group.reads.iter().chain(&group.writes).any(|g| g.target == u.target) {
                            group.reads.push(u);
                        }
                    }
                    for u in decl.writes.into_iter() {
                        if !group.writes.iter().any(|g| g.target == u.target) {
                            group.reads.retain(|g| g.target != u.target);
                            group.writes.push(u);
                        }
                    }
                    members.push(p);
                }
                (Some(param), _) => {
                    flush(&mut builder, &mut pending, &mut members, &mut graph_pass, &mut rounds_of);
                    let effect = &frame.effects[fp.effect].effect.name;
                    decl.name = format!("{effect}.{param}");
                    pending = Some((decl, p, param.clone()));
                    members.push(p);
                    previous = Some((fp.effect, param, PassId(usize::MAX)));
                }
                (None, _) => {
                    flush(&mut builder, &mut pending, &mut members, &mut graph_pass, &mut rounds_of);
                    previous = None;
                    graph_pass.insert(p, builder.pass(decl));
                }
            }
        }
        flush(&mut builder, &mut pending, &mut members, &mut graph_pass, &mut rounds_of);
        let display = target(frame.output)?;
        builder.output(display, Access::TransferRead);
        let graph = builder.build(device)?;
        let pass_runs = graph.order().iter().map(|&id| (id, graph.pass_name(id).to_owned(), 0)).collect();
        let mut captures = Vec::new();
        for name in &options.capture {
            let found = frame
                .resources
                .iter()
                .position(|r| &r.name == name && matches!(r.decl, ResourceDecl::Buffer(_)))
                .and_then(|r| targets[r])
                .and_then(|id| graph.buffer(id).map(|b| (id, b.size())));
            let Some((id, bytes)) = found else {
                let buffers: Vec<&str> = frame
                    .resources
                    .iter()
                    .enumerate()
                    .filter(|(r, res)| matches!(res.decl, ResourceDecl::Buffer(_)) && targets[*r].is_some())
                    .map(|(_, res)| res.name.as_str())
                    .collect();
                return Err(RenderError::Scene(format!(
                    "no storage buffer `{name}` to capture: the frame's are [{}]",
                    buffers.join(", ")
                )));
            };
            captures.push((
                name.clone(),
                id,
                Buffer::new(device, &format!("{name} capture"), BufferDesc::readback(bytes))?,
            ));
        }

        // Meshes of the objects that draw, once per file.
        let drawn: Vec<usize> = {
            let mut d: Vec<usize> = scene_keys.keys().map(|(_, o)| *o).collect();
            d.sort_unstable();
            d.dedup();
            d
        };
        let mut meshes: Vec<GpuMesh> = Vec::new();
        let mut mesh_index: HashMap<PathBuf, usize> = HashMap::new();
        let mut object_mesh: HashMap<usize, usize> = HashMap::new();
        let mut models: HashMap<usize, Mat4> = HashMap::new();
        for &o in &drawn {
            let object = &scene.objects[o];
            let path = resolve_path(&scene.root, &object.mesh);
            let index = match mesh_index.get(&path) {
                Some(&i) => i,
                None => {
                    let data = MeshData::load_obj(&path)?;
                    meshes.push(GpuMesh::upload(device, &object.name, &data)?);
                    mesh_index.insert(path, meshes.len() - 1);
                    meshes.len() - 1
                }
            };
            object_mesh.insert(o, index);
            models.insert(o, Mat4::model(object.position, object.rotation, object.scale));
        }
        let mut lo = Vec3::new(f32::MAX, f32::MAX, f32::MAX);
        let mut hi = Vec3::new(f32::MIN, f32::MIN, f32::MIN);
        for &o in &drawn {
            let (a, b) = meshes[object_mesh[&o]].bounds;
            let object = &scene.objects[o];
            // A moving object's bounds are those of every place its keys take it.
            let mut placed = vec![models[&o]];
            placed.extend(object.keys.iter().filter(|_| object.moves()).map(|k| {
                let (position, rotation) = object.transform_at(k.time);
                Mat4::model(position, rotation, object.scale)
            }));
            for corner in (0..8).flat_map(|c| placed.iter().map(move |m| (c, m))) {
                let (corner, model) = corner;
                let p = Vec3::new(
                    if corner & 1 == 0 { a.0[0] } else { b.0[0] },
                    if corner & 2 == 0 { a.0[1] } else { b.0[1] },
                    if corner & 4 == 0 { a.0[2] } else { b.0[2] },
                );
                let w = model.transform_point(p);
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        if drawn.is_empty() {
            (lo, hi) = (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0));
        }

        let samplers = Samplers {
            material: Sampler::new(device, SamplerDesc::linear_repeat())?,
            lightmap: Sampler::new(device, SamplerDesc::nearest_clamp())?,
            target: Sampler::new(device, SamplerDesc::linear_clamp())?,
            shadow: Sampler::new(device, SamplerDesc::shadow_compare())?,
            rotation: Sampler::new(
                device,
                SamplerDesc { address: vk::SamplerAddressMode::REPEAT, ..SamplerDesc::nearest_clamp() },
            )?,
        };
        let rotation = scene_gpu::upload_texture(
            device,
            "pcf rotations",
            &scene_gpu::rotation_pixels(ROTATION_TEXTURE_SIZE),
            TextureEncoding::Linear,
        )?;
        // The fallback of a depth map a disabled pass would have written: the far plane.
        let no_shadow = scene_gpu::unshadowed_map(device, SHADOW_FORMAT)?;
        // Cube bindings no cube target feeds: their built-in defaults are black.
        let black_cube = scene_gpu::solid_cube(device, "black cube map", [0.0, 0.0, 0.0, 1.0])?;
        let ubo = |name: &str, size: u32| Buffer::new(device, name, BufferDesc::upload(u64::from(size)));
        let camera_globals = ubo("frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;
        let shadow_globals = ubo("shadow frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;
        let overhead_globals = ubo("overhead frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;
        // One globals block per reflection pass: its `args` are the plane and the stretch.
        let mut reflection_of: HashMap<usize, usize> = HashMap::new();
        let mut reflection_globals: Vec<(Buffer, [f32; 3])> = Vec::new();
        for &p in &frame.order {
            let fp = &frame.passes[p];
            if let PassKind::Scene { view: View::Reflection, .. } = fp.pass.kind {
                let effect = &frame.effects[fp.effect];
                let values = effect.values_at(0.0);
                let arg = |i: usize, default: f32| -> f32 {
                    match fp.pass.args.get(i) {
                        Some(PassParam::Const(v)) => v.first().copied().unwrap_or(f64::from(default)) as f32,
                        Some(PassParam::Param(name)) => effect
                            .effect
                            .params
                            .iter()
                            .position(|x| x.name == *name)
                            .and_then(|j| values[j].first().copied())
                            .unwrap_or(f64::from(default))
                            as f32,
                        None => default,
                    }
                };
                reflection_of.insert(p, reflection_globals.len());
                let buffer = ubo(&format!("{} frame globals", fp.name), downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;
                reflection_globals.push((buffer, [arg(0, 0.0), arg(1, 1.0), arg(2, 0.0)]));
            }
        }
        // Six globals blocks per pass into a cube: its `args` are the cube's centre, at each
        // frame's time.
        let mut cube_of: HashMap<usize, usize> = HashMap::new();
        let mut cube_globals: Vec<CubeView> = Vec::new();
        for &p in &frame.order {
            let fp = &frame.passes[p];
            if let PassKind::Scene { view: View::Cube, .. } = fp.pass.kind {
                let size = fp
                    .writes
                    .first()
                    .and_then(|(r, _)| frame.resources[*r].decl.target())
                    .map_or(1, |t| t.size.extent(frame.output_size)[0]);
                let buffers = (0..6)
                    .map(|f| {
                        ubo(&format!("{} face {f} frame globals", fp.name), downpour_dsl::layout::FRAME_GLOBALS_SIZE)
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                cube_of.insert(p, cube_globals.len());
                let on_change = fp.pass.update == Update::OnChange;
                cube_globals.push(CubeView {
                    buffers,
                    pass: p,
                    graph: graph_pass[&p],
                    size,
                    on_change,
                    drawn_at: None,
                });
            }
        }
        let overhead_size = frame.order.iter().find_map(|&p| {
            let fp = &frame.passes[p];
            matches!(fp.pass.kind, PassKind::Scene { view: View::Overhead, .. })
                .then(|| fp.writes.first().and_then(|(r, _)| frame.resources[*r].decl.target()))
                .flatten()
                .map(|t| t.size.extent(frame.output_size))
        });

        // Encoded textures are kept beside the pipeline cache (the CLI's `target/downpour/`),
        // in `textures/`; a render without a pipeline cache file encodes in memory only.
        let texture_cache = options.pipeline_cache.as_deref().and_then(Path::parent).map(|dir| dir.join("textures"));
        let mut textures = TextureCache::new(BlockSupport::of(device), texture_cache);
        // Where a texture is looked for, and the root it must stay inside there.
        let mut search = vec![(scene.root.clone(), scene.files_root.clone())];
        search.extend(options.texture_dirs.iter().map(|d| (d.clone(), d.clone())));
        let black = textures.load(device, "black", &|_| TextureEncoding::Linear, &search)?;
        let white = textures.load(device, "white", &|_| TextureEncoding::Linear, &search)?;
        let mut buffers: Vec<Buffer> = Vec::new();

        // Per object that draws: its parameter block and draw data, shared by its passes.
        let mut object_buffers: HashMap<usize, (usize, usize)> = HashMap::new();
        let mut object_updates = Vec::new();
        let mut motions = Vec::new();
        for &o in &drawn {
            let object = &scene.objects[o];
            // The parameter block is the material's: any of the object's permutations has it.
            let Some(key) = frame.order.iter().find_map(|&p| scene_keys.get(&(p, o)).copied()) else { continue };
            let entry = library
                .permutation(key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
            let block = &library.reflection(entry.layout).params;
            let params =
                frame_data::param_block(block, &object.params).map_err(|(param, reason)| RenderError::Object {
                    object: object.name.clone(),
                    span: object.span.clone(),
                    reason: format!("parameter `{param}` of `{}` {reason}", object.material),
                })?;
            let mut param_buffer = ubo(&format!("{} params", object.name), params.len() as u32)?;
            param_buffer.write(0, &params)?;
            if object.keys.iter().any(|k| !k.params.is_empty()) {
                object_updates.push(ObjectUpdate { buffer: buffers.len(), object: o, layout: entry.layout });
            }
            let mut draw_buffer = ubo(&format!("{} draw data", object.name), downpour_dsl::layout::DRAW_DATA_SIZE)?;
            let packing = meshes[object_mesh[&o]].packing;
            if object.moves() {
                motions.push(Motion { buffer: buffers.len() + 1, object: o, packing });
            }
            draw_buffer.write(0, &frame_data::draw_data(&models[&o], object.lightning_mix, &packing))?;
            object_buffers.insert(o, (buffers.len(), buffers.len() + 1));
            buffers.push(param_buffer);
            buffers.push(draw_buffer);
        }

        // Pipelines and textures of every draw.
        struct Planned {
            pass: usize,
            desc: PipelineDesc,
            object: Option<usize>,
            textures: HashMap<String, usize>,
            params_at: usize,
        }
        let attachments = |p: usize| {
            let mut color = None;
            let mut depth = None;
            for &(r, _) in &frame.passes[p].writes {
                let Some(f) = frame.resources[r].decl.format() else { continue };
                if f.is_depth() {
                    depth = Some(target_format(f));
                } else {
                    color.get_or_insert(target_format(f));
                }
            }
            (color, depth)
        };
        let mut planned: Vec<Planned> = Vec::new();
        let mut param_updates = Vec::new();
        for &p in &frame.order {
            let fp = &frame.passes[p];
            let (color, depth) = attachments(p);
            match &fp.pass.kind {
                PassKind::Scene { material_pass, .. } => {
                    let mut objects: Vec<usize> = scene_keys.keys().filter(|(q, _)| *q == p).map(|(_, o)| *o).collect();
                    objects.sort_unstable();
                    for o in objects {
                        let object = &scene.objects[o];
                        let key = scene_keys[&(p, o)];
                        let entry = library
                            .permutation(key)
                            .cloned()
                            .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
                        let material = scene_pass::object_material(&library, object)?.clone();
                        let desc = PipelineDesc {
                            key,
                            targets: PassTargets::with_formats(material_pass, &material, color, depth)?,
                        };
                        library.pipeline(device, desc)?;
                        let reflection = library.reflection(entry.layout).clone();
                        let mut bound = HashMap::new();
                        for b in reflection.bindings.iter().filter(|b| b.kind == BindingKind::CombinedImageSampler) {
                            // The encoding a binding fixes; `None`: the rule of `texture_encoding`.
                            let (name, fixed) = match (b.set, b.name.as_str()) {
                                (1, name) => {
                                    let given = object.params.iter().find(|(p, _)| p == name).map(|(_, v)| v);
                                    let texture = match given {
                                        Some(ParamOverride::Texture(t)) => t.clone(),
                                        Some(ParamOverride::Scalars(_)) => {
                                            return Err(RenderError::Object {
                                                object: object.name.clone(),
                                                span: object.span.clone(),
                                                reason: format!(
                                                    "parameter `{name}` is a texture, the scene gives numbers"
                                                ),
                                            })
                                        }
                                        None => b.default.clone().unwrap_or_else(|| "black".to_owned()),
                                    };
                                    (texture, None)
                                }
                                (2, "lightmap") => (
                                    object.lightmap.as_ref().map_or("black".to_owned(), |p| {
                                        resolve_path(&scene.root, p).to_string_lossy().into_owned()
                                    }),
                                    Some(TextureEncoding::Rgbs),
                                ),
                                (2, "lightning_lightmap") => (
                                    object.lightning_lightmap.as_ref().map_or("black".to_owned(), |p| {
                                        resolve_path(&scene.root, p).to_string_lossy().into_owned()
                                    }),
                                    Some(TextureEncoding::Linear),
                                ),
                                _ => continue,
                            };
                            let encoding =
                                |p: &scene_gpu::Pixels| fixed.unwrap_or_else(|| texture_encoding(&b.name, p));
                            let index = textures.load(device, &name, &encoding, &search)?;
                            bound.insert(b.name.clone(), index);
                        }
                        planned.push(Planned { pass: p, desc, object: Some(o), textures: bound, params_at: 0 });
                    }
                }
                kind @ (PassKind::Fullscreen { .. } | PassKind::Compute { .. } | PassKind::Particles { .. }) => {
                    let key = pass_keys[&p];
                    let entry = library
                        .permutation(key)
                        .cloned()
                        .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
                    let material = library
                        .material(&entry.material)
                        .cloned()
                        .ok_or_else(|| RenderError::Scene(format!("material of {key} vanished")))?;
                    let targets = match kind {
                        PassKind::Compute { .. } => PassTargets::Compute,
                        _ => {
                            let color =
                                color.ok_or_else(|| RenderError::Scene(format!("`{}` writes no colour", fp.name)))?;
                            let depth = if matches!(kind, PassKind::Particles { .. }) { depth } else { None };
                            PassTargets::with_formats(&entry.pass, &material, Some(color), depth)?
                        }
                    };
                    let desc = PipelineDesc { key, targets };
                    library.pipeline(device, desc)?;
                    let reflection = library.reflection(entry.layout).clone();
                    let params = frame_data::param_block(&reflection.params, &pass_params(&frame, p, 0.0)).map_err(
                        |(param, reason)| {
                            RenderError::Scene(format!("pass `{}`: parameter `{param}` {reason}", fp.name))
                        },
                    )?;
                    let mut buffer = ubo(&format!("{} params", fp.name), params.len() as u32)?;
                    buffer.write(0, &params)?;
                    if frame.effects[fp.effect].keys.iter().any(|k| !k.is_empty()) {
                        param_updates.push(ParamUpdate { buffer: buffers.len(), pass: p, layout: entry.layout });
                    }
                    // Texture parameters no input feeds are bound to their defaults.
                    let mut bound = HashMap::new();
                    for b in
                        reflection.bindings.iter().filter(|b| b.set == 1 && b.kind == BindingKind::CombinedImageSampler)
                    {
                        if !fp.reads.iter().any(|r| r.binding == b.name) {
                            let name = b.default.as_deref().unwrap_or("black");
                            bound.insert(
                                b.name.clone(),
                                textures.load(device, name, &|p| texture_encoding(&b.name, p), &search)?,
                            );
                        }
                    }
                    planned.push(Planned { pass: p, desc, object: None, textures: bound, params_at: buffers.len() });
                    buffers.push(buffer);
                }
                // Recorded from the graph's images: no pipeline, no sets.
                PassKind::Copy => {}
            }
        }

        // Descriptor sets: per draw, and per dispatch one for each combination of the current
        // images of the ping-pong pairs it binds.
        let variants_of = |p: usize| -> Vec<usize> {
            let fp = &frame.passes[p];
            let mut pairs: Vec<usize> = fp
                .reads
                .iter()
                .filter_map(|r| r.resource)
                .chain(fp.writes.iter().map(|(w, _)| *w))
                .filter(|r| pair_of.contains_key(r))
                .collect();
            pairs.sort_unstable();
            pairs.dedup();
            pairs
        };
        let set_count: u32 = planned.iter().map(|pl| 3 << variants_of(pl.pass).len()).sum::<u32>() + 4;
        let mut pool = DescriptorPool::new(device, set_count, set_count * 8)?;
        let image_of = |r: Option<usize>| -> Option<&Image> { r.and_then(|r| targets[r]).and_then(|t| graph.image(t)) };
        let mut work: HashMap<PassId, Vec<Work>> = HashMap::new();
        for &(p, from, to) in &copies {
            work.entry(graph_pass[&p]).or_default().push(Work::Copy { from, to });
        }
        let mut particle_draw = ubo("particle draw data", downpour_dsl::layout::DRAW_DATA_SIZE)?;
        particle_draw.write(0, &frame_data::draw_data(&Mat4::IDENTITY, [0.0, 0.0], &VertexPacking::IDENTITY))?;
        for pl in &planned {
            let fp = &frame.passes[pl.pass];
            let owner = pl.object.map_or(fp.name.clone(), |o| scene.objects[o].name.clone());
            let pipeline = library.get(&pl.desc).ok_or_else(|| RenderError::Scene("pipeline missing".to_owned()))?;
            let entry = library
                .permutation(pl.desc.key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {} vanished from the pack", pl.desc.key)))?;
            let reflection = library.reflection(entry.layout).clone();
            let view_globals = match fp.pass.kind {
                PassKind::Scene { view: View::ShadowLight, .. } => &shadow_globals,
                PassKind::Scene { view: View::Overhead, .. } => &overhead_globals,
                PassKind::Scene { view: View::Reflection, .. } => &reflection_globals[reflection_of[&pl.pass]].0,
                _ => &camera_globals,
            };
            let pairs = variants_of(pl.pass);
            // A pass into a cube has one set of descriptor sets per face (its globals differ).
            let cube = cube_of.get(&pl.pass).copied();
            let count = if cube.is_some() { 6 } else { 1usize << pairs.len() };
            let mut variants = Vec::with_capacity(count);
            for variant in 0..count {
                let globals = match cube {
                    Some(c) => &cube_globals[c].buffers[variant],
                    None => view_globals,
                };
                // The image of resource `r` a binding gets: a pair's current one for a read, the
                // other for a write.
                let image_for = |r: usize, write: bool| -> Option<TargetId> {
                    match pairs.iter().position(|&x| x == r) {
                        Some(j) => {
                            let current = (variant >> j) & 1;
                            let ids = [targets[r]?, *second.get(&r)?];
                            Some(ids[if write { 1 - current } else { current }])
                        }
                        None => targets[r],
                    }
                };
                // What a pass read feeds a binding: the target's current version, or its fallback.
                let read = |b: &BindingDesc| -> Option<Bound> {
                    // Storage is bound by name: what the pass reads under it, else what it writes.
                    if matches!(b.kind, BindingKind::StorageBuffer | BindingKind::StorageImage) {
                        let read = fp.reads.iter().find(|r| r.binding == b.name).and_then(|r| r.resource);
                        let written = fp.write_bindings.iter().position(|w| *w == b.name).map(|i| fp.writes[i].0);
                        let t = match (read, written) {
                            (Some(r), _) => image_for(r, false),
                            (None, Some(w)) => image_for(w, true),
                            _ => None,
                        }?;
                        return match b.kind {
                            BindingKind::StorageBuffer => graph.buffer(t).map(Bound::Storage),
                            _ => graph.image(t).map(Bound::StorageImage),
                        };
                    }
                    let r = fp.reads.iter().find(|r| r.binding == b.name)?;
                    // Depth formats need not support linear filtering (lavapipe's do not).
                    let sampler = if r.repeat {
                        &samplers.material
                    } else if r.format.is_some_and(TargetFormat::is_depth) {
                        &samplers.lightmap
                    } else {
                        &samplers.target
                    };
                    Some(match (image_of(r.resource), b.kind) {
                        (Some(image), BindingKind::ShadowSampler) => Bound::Texture(image, &samplers.shadow),
                        (Some(image), _) => Bound::Texture(image, sampler),
                        (None, BindingKind::ShadowSampler) => Bound::Texture(&no_shadow, &samplers.shadow),
                        (None, _) if b.dimension == "cube" => Bound::Texture(&black_cube, &samplers.target),
                        (None, _) => {
                            let t = if r.fallback == Fallback::White { white } else { black };
                            Bound::Texture(textures.image(t), &samplers.target)
                        }
                    })
                };
                let sets = allocate_sets(device, &mut pool, pipeline, &reflection, |b: &BindingDesc| {
                    if let Some(bound) = read(b) {
                        if b.kind == BindingKind::ShadowSampler
                            && fp
                                .reads
                                .iter()
                                .any(|r| r.binding == b.name && !r.format.is_some_and(TargetFormat::is_depth))
                        {
                            return Err(RenderError::Scene(format!(
                                "pass `{}` feeds `{}`, a depth-compare binding, with a colour target",
                                fp.name, b.name
                            )));
                        }
                        return Ok(bound);
                    }
                    let params_at = pl.object.map_or(pl.params_at, |o| object_buffers[&o].0);
                    Ok::<_, RenderError>(match (b.set, b.kind, b.name.as_str()) {
                        (0, BindingKind::UniformBuffer, _) => Bound::Uniform(globals),
                        // A shadow map no pass read feeds: nothing is shadowed.
                        (0, BindingKind::ShadowSampler, _) => Bound::Texture(&no_shadow, &samplers.shadow),
                        (0, _, "shadow_rotation") => Bound::Texture(&rotation, &samplers.rotation),
                        (0, BindingKind::CombinedImageSampler, _) => {
                            Bound::Texture(textures.image(black), &samplers.target)
                        }
                        (1, BindingKind::UniformBuffer, _) => Bound::Uniform(&buffers[params_at]),
                        (2, BindingKind::UniformBuffer, _) => match (pl.object, &fp.pass.kind) {
                            (Some(o), _) => Bound::Uniform(&buffers[object_buffers[&o].1]),
                            // Particles are in world space already.
                            (None, PassKind::Particles { .. }) => Bound::Uniform(&particle_draw),
                            _ => return Err(unsupported(&owner, b)),
                        },
                        (2, BindingKind::CombinedImageSampler, "lightmap") => match pl.textures.get("lightmap") {
                            Some(&t) => Bound::Texture(textures.image(t), &samplers.lightmap),
                            None => return Err(unsupported(&owner, b)),
                        },
                        // A cube parameter's default (a built-in colour) where no pass feeds it.
                        (_, BindingKind::CombinedImageSampler, _) if b.dimension == "cube" => {
                            Bound::Texture(&black_cube, &samplers.material)
                        }
                        (_, BindingKind::CombinedImageSampler, name) => match pl.textures.get(name) {
                            Some(&t) => Bound::Texture(textures.image(t), &samplers.material),
                            None => return Err(unsupported(&owner, b)),
                        },
                        _ => return Err(unsupported(&owner, b)),
                    })
                })?;
                variants.push(sets);
            }
            let sets = variants[0].clone();
            let draw = match pl.object {
                Some(o) if cube.is_some() => {
                    let mesh = object_mesh[&o];
                    let per_face = variants
                        .iter()
                        .map(|sets| {
                            vec![Work::Draw(Draw {
                                pipeline: pl.desc,
                                sets: sets.clone(),
                                mesh: Some(mesh),
                                vertex_count: meshes[mesh].vertex_count,
                            })]
                        })
                        .collect();
                    Work::Faces(per_face)
                }
                Some(o) => {
                    let mesh = object_mesh[&o];
                    Work::Draw(Draw {
                        pipeline: pl.desc,
                        sets,
                        mesh: Some(mesh),
                        vertex_count: meshes[mesh].vertex_count,
                    })
                }
                None => match &fp.pass.kind {
                    PassKind::Compute { threads, .. } => {
                        let effect = &frame.effects[fp.effect];
                        let values = effect.values_at(0.0);
                        let value = |p: &PassParam| -> f32 {
                            match p {
                                PassParam::Const(v) => v.first().copied().unwrap_or(0.0) as f32,
                                PassParam::Param(name) => effect
                                    .effect
                                    .params
                                    .iter()
                                    .position(|x| x.name == *name)
                                    .and_then(|i| values[i].first().copied())
                                    .unwrap_or(0.0) as f32,
                            }
                        };
                        let args = (!fp.pass.args.is_empty()).then(|| {
                            let mut a = [0.0f32; 4];
                            for (slot, p) in a.iter_mut().zip(&fp.pass.args) {
                                *slot = value(p);
                            }
                            a
                        });
                        let repeat = match &fp.pass.repeat {
                            None => 1,
                            Some(size) => size_value(&frame, pl.pass, size),
                        };
                        let pair_index = |r: &usize| pair_of.get(r).copied();
                        let swaps = fp
                            .pass
                            .swap
                            .iter()
                            .filter_map(|name| {
                                fp.writes.iter().map(|(w, _)| *w).find(|&w| frame.resources[w].decl.name() == name)
                            })
                            .filter_map(|r| pair_index(&r))
                            .collect();
                        Work::Dispatch(Dispatch {
                            pipeline: pl.desc,
                            variants: std::mem::take(&mut variants),
                            histories: pairs.iter().filter_map(pair_index).collect(),
                            swaps,
                            repeat,
                            threads: dispatch_size(&frame, pl.pass, threads),
                            local_size: reflection.local_size.unwrap_or([1, 1, 1]),
                            push_bytes: reflection.push_constants.as_ref().map_or(0, |p| p.size),
                            args,
                        })
                    }
                    PassKind::Particles { buffer, .. } => {
                        let elements =
                            frame.resources.iter().find(|r| r.decl.name() == buffer).map_or(0, |r| r.elements);
                        // Six corners per particle; the count a pass draws fits in 32 bits.
                        let vertex_count = u32::try_from(elements.saturating_mul(6)).map_err(|_| {
                            RenderError::Scene(format!(
                                "pass `{}` draws {elements} particles, more than 715827882",
                                fp.name
                            ))
                        })?;
                        Work::Draw(Draw { pipeline: pl.desc, sets, mesh: None, vertex_count })
                    }
                    _ => Work::Draw(Draw { pipeline: pl.desc, sets, mesh: None, vertex_count: 3 }),
                },
            };
            work.entry(graph_pass[&pl.pass]).or_default().push(draw);
        }
        // A group of looping passes records its passes' work as rounds.
        for (id, (first, param)) in &rounds_of {
            let count = size_value(&frame, *first, &Size::Param(param.clone()));
            let body = work.remove(id).unwrap_or_default();
            work.insert(*id, vec![Work::Rounds { count, body }]);
        }
        let pairs = Pairs((0..pair_of.len()).map(|_| std::cell::Cell::new(0)).collect());

        // Timestamps are optional: a device without them renders without timings.
        let timer = GpuTimer::new(device, graph.order().len().max(1)).ok();
        let readback = Buffer::new(
            device,
            "display read-back",
            BufferDesc::readback(u64::from(extent.width) * u64::from(extent.height) * 4),
        )?;
        Ok(Self {
            device,
            scene,
            library,
            frame,
            graph,
            extent,
            meshes,
            bounds: (lo, hi),
            camera_globals,
            shadow_globals,
            overhead_globals,
            reflection_globals,
            cube_globals,
            motions,
            pass_runs,
            overhead_size,
            work,
            param_updates,
            object_updates,
            buffers,
            timer,
            readback,
            display,
            captures,
            pairs,
            textures,
            _fixed: vec![rotation, no_shadow, black_cube],
            _particle_draw: particle_draw,
            _samplers: samplers,
            _pool: pool,
        })
    }

    /// Rewrites the parameter blocks of keyframed fullscreen passes and objects, and the draw
    /// data of moving objects, for `time`.
    pub(super) fn update_params(&mut self, time: f32) -> Result<(), RenderError> {
        for m in &self.motions {
            let object = &self.scene.objects[m.object];
            let (position, rotation) = object.transform_at(time);
            let model = Mat4::model(position, rotation, object.scale);
            self.buffers[m.buffer].write(0, &frame_data::draw_data(&model, object.lightning_mix, &m.packing))?;
        }
        for u in &self.object_updates {
            let object = &self.scene.objects[u.object];
            let block = &self.library.reflection(u.layout).params;
            let bytes = frame_data::param_block(block, &object.params_at(time)).map_err(|(param, reason)| {
                RenderError::Object {
                    object: object.name.clone(),
                    span: object.span.clone(),
                    reason: format!("keyframed parameter `{param}` of `{}` {reason}", object.material),
                }
            })?;
            self.buffers[u.buffer].write(0, &bytes)?;
        }
        for u in &self.param_updates {
            let overrides = pass_params(&self.frame, u.pass, time);
            let block = &self.library.reflection(u.layout).params;
            let bytes = frame_data::param_block(block, &overrides).map_err(|(param, reason)| {
                RenderError::Scene(format!("pass `{}`: parameter `{param}` {reason}", self.frame.passes[u.pass].name))
            })?;
            self.buffers[u.buffer].write(0, &bytes)?;
        }
        Ok(())
    }
}

fn unsupported(owner: &str, b: &BindingDesc) -> RenderError {
    RenderError::Scene(format!(
        "`{owner}`: the renderer cannot bind `{}` (set {}, binding {}, {:?}) yet",
        b.name, b.set, b.binding, b.kind
    ))
}
