//! Setup of a render, everything before the first frame: the permutation check, meshes and
//! textures, the frame graph the scene's effects need, pipelines, buffers and descriptor sets,
//! gathered in a [`Renderer`] that [`super::frame`] records frames with.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::layout::{BindingDesc, BindingKind};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{ParamOverride, Scene};

use super::{RenderError, RenderOptions};
use crate::frame_data::{self, ROTATION_TEXTURE_SIZE};
use crate::graph::{FrameGraph, GraphBuilder, PassId, TargetId};
use crate::math::{Mat4, Vec3};
use crate::passes::lighting::{self, ScenePass};
use crate::passes::post;
use crate::passes::{allocate_sets, Bound, Draw};
use crate::scene_gpu::{self, GpuMesh, MeshData, TextureCache, TextureEncoding};
use crate::shaders::{PipelineDesc, PipelineLibrary, SHADOW_FORMAT};
use crate::vulkan::{
    vk, Access, Buffer, BufferDesc, DescriptorPool, Device, GpuTimer, Image, PipelineCache, Sampler, SamplerDesc,
};
use crate::water::{LatticeImages, PuddleWater, WaterError};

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

/// What a pass records.
pub(super) enum PassWork {
    Scene(ScenePass),
    Post(usize),
}

/// Everything a frame records with, kept alive for as long as the render runs.
pub(super) struct Renderer<'a> {
    pub(super) device: &'a Device,
    pub(super) scene: &'a Scene,
    pub(super) library: PipelineLibrary,
    pub(super) graph: FrameGraph,
    pub(super) extent: vk::Extent2D,
    pub(super) meshes: Vec<GpuMesh>,
    pub(super) models: Vec<Mat4>,
    pub(super) bounds: (Vec3, Vec3),
    pub(super) camera_globals: Buffer,
    pub(super) shadow_globals: Buffer,
    pub(super) work: HashMap<PassId, PassWork>,
    pub(super) scene_draws: HashMap<ScenePass, Vec<Draw>>,
    pub(super) post_draws: Vec<Draw>,
    pub(super) timer: Option<GpuTimer>,
    pub(super) readback: Buffer,
    pub(super) display: TargetId,
    /// The puddles' ripple simulation, when the scene runs one.
    pub(super) water: Option<PuddleWater>,
    /// What the simulation added to device memory, and its images' names.
    pub(super) water_memory: Option<(u64, Vec<&'static str>)>,
    // Kept alive for the descriptor sets that point at them.
    _textures: TextureCache,
    _buffers: Vec<Buffer>,
    _fixed: Vec<Image>,
    /// The lattice a render keeping unused resources allocates for a scene without ripples.
    _unused_water: Option<LatticeImages>,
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

fn texture_encoding(binding: &str) -> TextureEncoding {
    let colour = ["albedo", "color", "colour", "diffuse"].iter().any(|w| binding.contains(w));
    if colour && !binding.contains("normal") {
        TextureEncoding::Color
    } else {
        TextureEncoding::Linear
    }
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

        // Permutations first: a scene the pack cannot draw fails before anything is loaded.
        let shadow_light = scene.lights.iter().filter(|l| l.casts_shadow).count();
        if shadow_light > 1 {
            return Err(RenderError::Scene(format!(
                "{shadow_light} lights cast shadows; the renderer has one shadow map (one light)"
            )));
        }
        let shadows = scene.effects.shadows && shadow_light == 1;
        let objects = lighting::resolve_objects(&library, scene, shadows)?;
        let any_caster = objects.iter().any(|o| o.shadow.is_some());
        let any_transparent = objects.iter().any(|o| o.color.0 == ScenePass::Transparent);

        // The ripple plan before anything is created: an unstable [water] is the author's to fix.
        let rate = if scene.rate > 0.0 { scene.rate } else { 24.0 };
        if let Some(water) = scene.ripple_water() {
            PuddleWater::plan(water, rate).map_err(|source| RenderError::Water {
                source,
                rate,
                span: water.span.clone(),
            })?;
        }

        let mut builder = GraphBuilder::new(extent);
        if options.keep_unused {
            builder.keep_unused();
        }
        let lit = lighting::declare(&mut builder, any_caster, any_transparent, options.keep_unused);
        let mut posts = post::declare(&mut builder, lit.hdr, scene, options.keep_unused);
        builder.output(posts.display, Access::TransferRead);
        // Passes the graph culls (unused ones kept for their targets) bind no pipeline.
        let kept = builder.kept_passes()?;
        posts.passes.retain(|p| kept.contains(&p.pass));
        let mut post_keys = Vec::new();
        for p in &posts.passes {
            let material = library.material(p.material).filter(|m| m.domain == "fullscreen").ok_or_else(|| {
                RenderError::MissingPostMaterial { material: p.material.to_owned(), pass: p.name.clone() }
            })?;
            let axes: Vec<(String, String)> =
                material.axes.iter().map(|a| (a.name.clone(), a.values.first().cloned().unwrap_or_default())).collect();
            let key = lighting::select_permutation(&library, material, "post", &axes).ok_or_else(|| {
                RenderError::MissingPostMaterial { material: p.material.to_owned(), pass: p.name.clone() }
            })?;
            post_keys.push(key);
        }
        let graph = builder.build(device)?;

        let before = device.memory_usage().total();
        let water = match scene.ripple_water() {
            Some(settings) => {
                Some(PuddleWater::new(device, Arc::clone(&pack), settings, rate).map_err(|e| match e {
                    WaterError::Stability(source) => RenderError::Water { source, rate, span: settings.span.clone() },
                    WaterError::Runtime(e) => RenderError::Device(e),
                })?)
            }
            None => None,
        };
        let unused_water = match (&water, options.keep_unused) {
            (None, true) => {
                let settings = scene.water.clone().unwrap_or_default();
                Some(LatticeImages::new(device, PuddleWater::desc(&settings, rate))?)
            }
            _ => None,
        };
        let water_memory = water
            .as_ref()
            .map(|w| (device.memory_usage().total().saturating_sub(before), w.simulation().image_names()));

        // Meshes, once per file.
        let mut meshes: Vec<GpuMesh> = Vec::new();
        let mut mesh_index: HashMap<PathBuf, usize> = HashMap::new();
        let mut object_mesh = Vec::new();
        for o in &objects {
            let object = &scene.objects[o.object];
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
            object_mesh.push(index);
        }
        let models: Vec<Mat4> = objects
            .iter()
            .map(|o| {
                let ob = &scene.objects[o.object];
                Mat4::model(ob.position, ob.rotation, ob.scale)
            })
            .collect();
        let mut lo = Vec3::new(f32::MAX, f32::MAX, f32::MAX);
        let mut hi = Vec3::new(f32::MIN, f32::MIN, f32::MIN);
        for (i, model) in models.iter().enumerate() {
            let (a, b) = meshes[object_mesh[i]].bounds;
            for corner in 0..8 {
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
        if objects.is_empty() {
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
        let no_shadow = scene_gpu::unshadowed_map(device, SHADOW_FORMAT)?;
        let ubo = |name: &str, size: u32| Buffer::new(device, name, BufferDesc::upload(u64::from(size)));
        let camera_globals = ubo("frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;
        let shadow_globals = ubo("shadow frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;

        // Pipelines, buffers and textures of every draw, then their descriptor sets.
        let mut textures = TextureCache::default();
        let mut search = vec![scene.root.clone()];
        search.extend(options.texture_dirs.iter().cloned());
        struct Planned {
            pass: ScenePass,
            desc: PipelineDesc,
            object: usize,
            textures: HashMap<String, usize>,
        }
        let mut planned = Vec::new();
        let mut buffers: Vec<Buffer> = Vec::new();
        // (param block buffer, draw data buffer) per object
        let mut object_buffers = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            let object = &scene.objects[o.object];
            let mut passes = vec![(o.color.0, o.color.1)];
            if let Some(key) = o.shadow {
                passes.push((ScenePass::Shadow, key));
            }
            let color_entry = library
                .permutation(o.color.1)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {} vanished from the pack", o.color.1)))?;
            let block = &library.reflection(color_entry.layout).params;
            let params =
                frame_data::param_block(block, &object.params).map_err(|(param, reason)| RenderError::Object {
                    object: object.name.clone(),
                    span: object.span.clone(),
                    reason: format!("parameter `{param}` of `{}` {reason}", object.material),
                })?;
            let mut param_buffer = ubo(&format!("{} params", object.name), params.len() as u32)?;
            param_buffer.write(0, &params)?;
            let mut draw_buffer = ubo(&format!("{} draw data", object.name), downpour_dsl::layout::DRAW_DATA_SIZE)?;
            draw_buffer.write(0, &frame_data::draw_data(&models[i], object.lightning_mix))?;
            object_buffers.push((buffers.len(), buffers.len() + 1));
            buffers.push(param_buffer);
            buffers.push(draw_buffer);
            for (pass, key) in passes {
                let entry = library
                    .permutation(key)
                    .cloned()
                    .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
                let desc = PipelineDesc { key, targets: library.default_targets(&entry)? };
                library.pipeline(device, desc)?;
                let reflection = library.reflection(entry.layout).clone();
                let mut bound = HashMap::new();
                for b in reflection.bindings.iter().filter(|b| b.kind == BindingKind::CombinedImageSampler) {
                    let (name, encoding) = match (b.set, b.name.as_str()) {
                        (1, name) => {
                            let given = object.params.iter().find(|(p, _)| p == name).map(|(_, v)| v);
                            let texture = match given {
                                Some(ParamOverride::Texture(t)) => t.clone(),
                                Some(ParamOverride::Scalars(_)) => {
                                    return Err(RenderError::Object {
                                        object: object.name.clone(),
                                        span: object.span.clone(),
                                        reason: format!("parameter `{name}` is a texture, the scene gives numbers"),
                                    })
                                }
                                None => b.default.clone().unwrap_or_else(|| "black".to_owned()),
                            };
                            (texture, texture_encoding(name))
                        }
                        (2, "lightmap") => (
                            object.lightmap.as_ref().map_or("black".to_owned(), |p| {
                                resolve_path(&scene.root, p).to_string_lossy().into_owned()
                            }),
                            TextureEncoding::Rgbs,
                        ),
                        (2, "lightning_lightmap") => (
                            object.lightning_lightmap.as_ref().map_or("black".to_owned(), |p| {
                                resolve_path(&scene.root, p).to_string_lossy().into_owned()
                            }),
                            TextureEncoding::Linear,
                        ),
                        _ => continue,
                    };
                    let index = textures.load(device, &name, encoding, &search)?;
                    bound.insert(b.name.clone(), index);
                }
                planned.push(Planned { pass, desc, object: i, textures: bound });
            }
        }
        let mut post_buffers = Vec::new();
        for (p, key) in posts.passes.iter().zip(&post_keys) {
            let entry = library
                .permutation(*key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
            library.pipeline(device, PipelineDesc { key: *key, targets: library.default_targets(&entry)? })?;
            let block = &library.reflection(entry.layout).params;
            let params = frame_data::param_block(block, &p.params).map_err(|(param, reason)| {
                RenderError::Scene(format!("post pass `{}`: parameter `{param}` {reason}", p.name))
            })?;
            let mut buffer = ubo(&format!("{} params", p.name), params.len() as u32)?;
            buffer.write(0, &params)?;
            post_buffers.push(buffers.len());
            buffers.push(buffer);
        }

        let no_reflection = textures.load(device, "black", TextureEncoding::Linear, &search)?;
        let set_count = (planned.len() + posts.passes.len()) as u32 * 3 + 4;
        let mut pool = DescriptorPool::new(device, set_count, set_count * 8)?;
        let shadow_map = match lit.shadow_map {
            Some(t) => Some(graph.require(t)?),
            None => None,
        };
        let mut scene_draws: HashMap<ScenePass, Vec<Draw>> = HashMap::new();
        let ripple_map = water.as_ref().map(PuddleWater::normal_map);
        for p in &planned {
            let object = &scene.objects[objects[p.object].object];
            let pipeline = library.get(&p.desc).ok_or_else(|| RenderError::Scene("pipeline missing".to_owned()))?;
            let entry = library
                .permutation(p.desc.key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {} vanished from the pack", p.desc.key)))?;
            let reflection = library.reflection(entry.layout).clone();
            let (params_at, draw_at) = object_buffers[p.object];
            let sets = allocate_sets(device, &mut pool, pipeline, &reflection, |b: &BindingDesc| {
                // The puddles sample the one ripple simulation, whatever the default says.
                if let (1, BindingKind::CombinedImageSampler, "ripple_normals", Some(map)) =
                    (b.set, b.kind, b.name.as_str(), ripple_map)
                {
                    return Ok(Bound::Texture(map, &samplers.material));
                }
                Ok::<_, RenderError>(match (b.set, b.kind, b.name.as_str()) {
                    (0, BindingKind::UniformBuffer, _) => {
                        Bound::Uniform(if p.pass == ScenePass::Shadow { &shadow_globals } else { &camera_globals })
                    }
                    // The shadow pass must not sample the map it renders into.
                    (0, BindingKind::ShadowSampler, _) => Bound::Texture(
                        match (p.pass, shadow_map) {
                            (ScenePass::Shadow, _) | (_, None) => &no_shadow,
                            (_, Some(map)) => map,
                        },
                        &samplers.shadow,
                    ),
                    (0, _, "shadow_rotation") => Bound::Texture(&rotation, &samplers.rotation),
                    // No reflection pass yet: puddles reflect black.
                    (0, _, "reflection_buffer") => Bound::Texture(textures.image(no_reflection), &samplers.target),
                    (1, BindingKind::UniformBuffer, _) => Bound::Uniform(&buffers[params_at]),
                    (2, BindingKind::UniformBuffer, _) => Bound::Uniform(&buffers[draw_at]),
                    (2, BindingKind::CombinedImageSampler, "lightmap") => match p.textures.get("lightmap") {
                        Some(&t) => Bound::Texture(textures.image(t), &samplers.lightmap),
                        None => return Err(unsupported(object.name.as_str(), b)),
                    },
                    (_, BindingKind::CombinedImageSampler, name) => match p.textures.get(name) {
                        Some(&t) => Bound::Texture(textures.image(t), &samplers.material),
                        None => return Err(unsupported(object.name.as_str(), b)),
                    },
                    _ => return Err(unsupported(object.name.as_str(), b)),
                })
            })?;
            let mesh = object_mesh[p.object];
            scene_draws.entry(p.pass).or_default().push(Draw {
                pipeline: p.desc,
                sets,
                mesh: Some(mesh),
                vertex_count: meshes[mesh].vertex_count,
            });
        }
        // A post material's texture that no target feeds is bound to its default.
        let mut post_defaults = HashMap::new();
        for (p, key) in posts.passes.iter().zip(&post_keys) {
            let layout = library.permutation(*key).map(|e| e.layout).unwrap_or_default();
            for b in &library.reflection(layout).bindings {
                let fed = p.inputs.iter().any(|(name, _)| *name == b.name);
                if b.set == 1 && b.kind == BindingKind::CombinedImageSampler && !fed {
                    let name = b.default.as_deref().unwrap_or("black");
                    let t = textures.load(device, name, texture_encoding(&b.name), &search)?;
                    post_defaults.insert((p.pass, b.name.clone()), t);
                }
            }
        }
        let mut post_draws = Vec::new();
        for ((p, key), &params_at) in posts.passes.iter().zip(&post_keys).zip(&post_buffers) {
            let entry = library
                .permutation(*key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
            let desc = PipelineDesc { key: *key, targets: library.default_targets(&entry)? };
            let pipeline = library.get(&desc).ok_or_else(|| RenderError::Scene("pipeline missing".to_owned()))?;
            let reflection = library.reflection(entry.layout).clone();
            let sets = allocate_sets(device, &mut pool, pipeline, &reflection, |b: &BindingDesc| {
                Ok::<_, RenderError>(match (b.set, b.kind) {
                    (0, BindingKind::UniformBuffer) => Bound::Uniform(&camera_globals),
                    (1, BindingKind::UniformBuffer) => Bound::Uniform(&buffers[params_at]),
                    (1, BindingKind::CombinedImageSampler) => match p.inputs.iter().find(|(name, _)| *name == b.name) {
                        Some((_, target)) => Bound::Texture(graph.require(*target)?, &samplers.target),
                        None => match post_defaults.get(&(p.pass, b.name.clone())) {
                            Some(&t) => Bound::Texture(textures.image(t), &samplers.material),
                            None => return Err(unsupported(&p.name, b)),
                        },
                    },
                    _ => return Err(unsupported(&p.name, b)),
                })
            })?;
            post_draws.push(Draw { pipeline: desc, sets, mesh: None, vertex_count: 3 });
        }

        let mut work = HashMap::new();
        if let Some(pass) = lit.shadow {
            work.insert(pass, PassWork::Scene(ScenePass::Shadow));
        }
        work.insert(lit.main, PassWork::Scene(ScenePass::Main));
        if let Some(pass) = lit.transparent {
            work.insert(pass, PassWork::Scene(ScenePass::Transparent));
        }
        for (i, p) in posts.passes.iter().enumerate() {
            work.insert(p.pass, PassWork::Post(i));
        }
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
            graph,
            extent,
            meshes,
            models,
            bounds: (lo, hi),
            camera_globals,
            shadow_globals,
            work,
            scene_draws,
            post_draws,
            timer,
            readback,
            display: posts.display,
            water,
            water_memory,
            _textures: textures,
            _buffers: buffers,
            _fixed: vec![rotation, no_shadow],
            _unused_water: unused_water,
            _samplers: samplers,
            _pool: pool,
        })
    }
}

fn unsupported(owner: &str, b: &BindingDesc) -> RenderError {
    RenderError::Scene(format!(
        "`{owner}`: the renderer cannot bind `{}` (set {}, binding {}, {:?}) yet",
        b.name, b.set, b.binding, b.kind
    ))
}
