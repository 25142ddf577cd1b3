//! The droplet lattice on the GPU: the pack's `droplet_move` and `droplet_gather` permutations
//! (the kernels the effect runs, as the pack compiled them), dispatched on the runtime's raw
//! Vulkan layer with the effect's buffers, so the CPU mirror ([`super::lattice`]) can be held
//! against them step by step.
//!
//! The buffers are host-visible: cells, flows and ledger are written and read through their
//! mappings. The friction map is the built-in `white` (a 1×1 texel of ones), the material's
//! default; the wipers are off (`wipers = 0`). One frame is one submission: its substeps,
//! each `move` then `gather` with a compute→compute barrier between them, as the runtime
//! records a simulation's looping passes.

use std::sync::Arc;

use downpour_dsl::layout::{BindingKind, FRAME_GLOBALS_SIZE};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::ParamOverride;
use downpour_dsl::PermutationKey;
use downpour_runtime::frame_data::param_block;
use downpour_runtime::shaders::{PassTargets, PipelineDesc, PipelineLibrary};
use downpour_runtime::vulkan::{
    vk, write_descriptor_set, Access, Buffer, BufferDesc, DescriptorPool, DescriptorWrite, Device, Image, ImageDesc,
    RuntimeError, Sampler, SamplerDesc,
};

use super::lattice::{Cell, Ledger, Pane};

/// The two kernels of a step.
pub const KERNELS: [&str; 2] = ["droplet_move", "droplet_gather"];
/// Local size of both kernels (`local_size` in the materials).
const GROUP: u32 = 8;

fn key(material: &str) -> PermutationKey {
    PermutationKey::new(material, "simulate", [])
}

/// Whether `pack` holds both kernels.
pub fn pack_has_droplets(pack: &Pack) -> bool {
    KERNELS.iter().all(|m| pack.manifest.permutations.iter().any(|p| p.key == key(m)))
}

/// The effect's parameters of a pane, as overrides of the kernels' parameter blocks.
fn overrides(pane: &Pane) -> Vec<(String, ParamOverride)> {
    let s = |name: &str, v: &[f64]| (name.to_owned(), ParamOverride::Scalars(v.to_vec()));
    vec![
        s("substeps", &[f64::from(pane.substeps)]),
        s("pane_size", &pane.pane_size),
        s("tilt", &[pane.tilt]),
        s("static_mass", &[pane.static_mass]),
        s("kinetic_ratio", &[pane.kinetic_ratio]),
        s("friction_rate", &[pane.friction_rate]),
        s("roughness", &[pane.roughness]),
        s("noise_scale", &[pane.noise_scale]),
        s("trail", &[pane.trail]),
        s("straight", &[pane.straight]),
        s("wet_affinity", &[pane.wet_affinity]),
        s("rain", &[pane.rain]),
        s("drop_mass", &pane.drop_mass),
        s("dry_time", &[pane.dry_time]),
        s("wipers", &[0.0]),
    ]
}

/// The GPU lattice of one pane.
pub struct GpuDroplets {
    pane: Pane,
    library: PipelineLibrary,
    cells: Buffer,
    flows: Buffer,
    ledger: Buffer,
    params: [Buffer; 2],
    _frame: Buffer,
    _white: Image,
    _sampler: Sampler,
    _pool: DescriptorPool,
    /// Per kernel: sets 0 and 1.
    sets: [[vk::DescriptorSet; 2]; 2],
}

fn invalid(reason: String) -> RuntimeError {
    RuntimeError::InvalidDescription { what: "droplet lattice", reason }
}

impl GpuDroplets {
    /// A dry pane on `device` from the kernels of `pack`. The pane's seed must be 0 (the
    /// kernels hash with the library's salts).
    pub fn new(device: &Device, pack: Arc<Pack>, pane: Pane) -> Result<Self, RuntimeError> {
        if pane.seed != 0 {
            return Err(invalid("the GPU kernels take no seed".into()));
        }
        if !pack_has_droplets(&pack) {
            return Err(invalid(format!("the pack lacks {} or {}", KERNELS[0], KERNELS[1])));
        }
        let mut library = PipelineLibrary::new(pack, None);
        for m in KERNELS {
            library.pipeline(device, PipelineDesc { key: key(m), targets: PassTargets::Compute })?;
        }
        let n = pane.cells() as u64;
        let cells = Buffer::new(device, "droplet cells", BufferDesc::readback(16 * n.max(1)))?;
        let flows = Buffer::new(device, "droplet flows", BufferDesc::readback(16 * n.max(1)))?;
        let ledger = Buffer::new(device, "droplet ledger", BufferDesc::readback(16))?;
        let mut frame =
            Buffer::new(device, "droplet frame globals", BufferDesc::upload(u64::from(FRAME_GLOBALS_SIZE)))?;
        frame.write(0, &vec![0u8; FRAME_GLOBALS_SIZE as usize])?;

        // The friction map's default, `white`.
        let white = Image::new(
            device,
            "droplet friction map",
            ImageDesc::flat(
                vk::Format::R8G8B8A8_UNORM,
                1,
                1,
                vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            ),
        )?;
        let mut texel = Buffer::new(device, "droplet white texel", BufferDesc::upload(4))?;
        texel.write(0, &[255; 4])?;
        device.submit_and_wait("droplet friction map", |rec| {
            rec.transition(&white, Access::Nothing, Access::TransferWrite);
            rec.copy_buffer_to_image(&texel, &white);
            rec.transition(&white, Access::TransferWrite, Access::ComputeShaderRead);
            Ok(())
        })?;
        let sampler = Sampler::new(device, SamplerDesc::linear_clamp())?;

        let mut pool = DescriptorPool::new(device, 4, 16)?;
        let mut sets = [[vk::DescriptorSet::null(); 2]; 2];
        let mut params = Vec::new();
        let overrides = overrides(&pane);
        for (k, m) in KERNELS.iter().enumerate() {
            let pipeline =
                library.get(&PipelineDesc { key: key(m), targets: PassTargets::Compute }).expect("created above");
            let reflection = library.reflection(pipeline.reflection).clone();
            // The overrides each kernel has (the rest keep their defaults).
            let own: Vec<(String, ParamOverride)> = overrides
                .iter()
                .filter(|(name, _)| reflection.params.members.iter().any(|p| p.name == *name))
                .cloned()
                .collect();
            let bytes = param_block(&reflection.params, &own)
                .map_err(|(name, reason)| invalid(format!("{m}: parameter `{name}` {reason}")))?;
            let mut block = Buffer::new(device, "droplet params", BufferDesc::upload(bytes.len().max(16) as u64))?;
            block.write(0, &bytes)?;
            sets[k][0] = pool.allocate(&pipeline.layout, 0)?;
            write_descriptor_set(device, sets[k][0], &[DescriptorWrite::UniformBuffer { binding: 0, buffer: &frame }]);
            sets[k][1] = pool.allocate(&pipeline.layout, 1)?;
            let mut writes = Vec::new();
            for b in reflection.bindings.iter().filter(|b| b.set == 1) {
                writes.push(match (b.kind, b.name.as_str()) {
                    (BindingKind::UniformBuffer, _) => {
                        DescriptorWrite::UniformBuffer { binding: b.binding, buffer: &block }
                    }
                    (BindingKind::StorageBuffer, "droplet_cells") => {
                        DescriptorWrite::StorageBuffer { binding: b.binding, buffer: &cells }
                    }
                    (BindingKind::StorageBuffer, "droplet_flows") => {
                        DescriptorWrite::StorageBuffer { binding: b.binding, buffer: &flows }
                    }
                    (BindingKind::StorageBuffer, "droplet_ledger") => {
                        DescriptorWrite::StorageBuffer { binding: b.binding, buffer: &ledger }
                    }
                    (BindingKind::CombinedImageSampler, _) => {
                        DescriptorWrite::CombinedImageSampler { binding: b.binding, image: &white, sampler: &sampler }
                    }
                    (kind, name) => return Err(invalid(format!("{m}: unexpected binding `{name}` ({kind:?})"))),
                });
            }
            write_descriptor_set(device, sets[k][1], &writes);
            params.push(block);
        }
        let params: [Buffer; 2] = params.try_into().map_err(|_| invalid("two parameter blocks".into()))?;
        let mut lattice = Self {
            pane,
            library,
            cells,
            flows,
            ledger,
            params,
            _frame: frame,
            _white: white,
            _sampler: sampler,
            _pool: pool,
            sets,
        };
        lattice.upload(&vec![Cell { mass: 0.0, speed: 0.0, traversal: 0.0, wetness: 0.0 }; n as usize])?;
        lattice.flows.write(0, &vec![0u8; lattice.flows.size() as usize])?;
        lattice.ledger.write(0, &[0u8; 16])?;
        Ok(lattice)
    }

    pub fn pane(&self) -> &Pane {
        &self.pane
    }

    /// Replaces the cells.
    pub fn upload(&mut self, cells: &[Cell<f32>]) -> Result<(), RuntimeError> {
        if cells.len() != self.pane.cells() {
            return Err(invalid(format!("{} cells for a lattice of {}", cells.len(), self.pane.cells())));
        }
        let bytes: Vec<u8> =
            cells.iter().flat_map(|c| [c.mass, c.speed, c.traversal, c.wetness]).flat_map(f32::to_le_bytes).collect();
        self.cells.write(0, &bytes)
    }

    /// Sets the rain rate (the gather kernel's `rain`), as a keyframe would.
    pub fn set_rain(&mut self, rain: f64) -> Result<(), RuntimeError> {
        self.pane.rain = rain;
        let pipeline = self
            .library
            .get(&PipelineDesc { key: key(KERNELS[1]), targets: PassTargets::Compute })
            .expect("created in new");
        let reflection = self.library.reflection(pipeline.reflection);
        let member = reflection.params.members.iter().find(|m| m.name == "rain");
        match member {
            Some(m) => self.params[1].write(u64::from(m.offset), &(rain as f32).to_le_bytes()),
            None => Err(invalid("droplet_gather has no `rain`".into())),
        }
    }

    /// Every substep of frame `frame`, `frame_dt` seconds long, in one submission.
    pub fn frame(&mut self, device: &Device, frame: u32, frame_dt: f64) -> Result<(), RuntimeError> {
        let n = [self.pane.columns, self.pane.rows];
        let groups = [n[0].div_ceil(GROUP), n[1].div_ceil(GROUP)];
        let substeps = self.pane.substeps.max(1);
        let pipelines: Vec<_> = KERNELS
            .iter()
            .map(|m| {
                self.library.get(&PipelineDesc { key: key(m), targets: PassTargets::Compute }).expect("created in new")
            })
            .collect();
        let sets = self.sets;
        device.submit_and_wait("droplet frame", |rec| {
            rec.memory_barrier(Access::HostWrite, Access::ComputeShaderWrite);
            for round in 0..substeps {
                let mut push: Vec<u8> = [n[0], n[1], frame, round].iter().flat_map(|v| v.to_le_bytes()).collect();
                let time = f64::from(frame) * frame_dt;
                push.extend([time as f32, frame_dt as f32, 0.0, 0.0].iter().flat_map(|v| v.to_le_bytes()));
                for (k, p) in pipelines.iter().enumerate() {
                    rec.bind_pipeline(&p.pipeline);
                    rec.bind_descriptor_set(&p.pipeline, &p.layout, 0, sets[k][0]);
                    rec.bind_descriptor_set(&p.pipeline, &p.layout, 1, sets[k][1]);
                    rec.push_constants(&p.layout, &push);
                    rec.dispatch(groups[0], groups[1], 1);
                    rec.memory_barrier(Access::ComputeShaderWrite, Access::ComputeShaderWrite);
                }
            }
            rec.memory_barrier(Access::ComputeShaderWrite, Access::HostRead);
            Ok(())
        })
    }

    /// The cells and the ledger.
    pub fn read(&self) -> Result<(Vec<Cell<f32>>, Ledger), RuntimeError> {
        let floats: Vec<f32> =
            self.cells.mapped()?.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        let cells = floats
            .chunks_exact(4)
            .take(self.pane.cells())
            .map(|c| Cell { mass: c[0], speed: c[1], traversal: c[2], wetness: c[3] })
            .collect();
        let l: Vec<u32> =
            self.ledger.mapped()?.chunks_exact(4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        Ok((cells, Ledger { added: l[0], drained: l[1], wiped: l[2], steps: l[3] }))
    }
}

/// The GPU against the CPU mirror over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GpuComparison {
    pub frames: u32,
    pub steps: u32,
    /// Frames after which every cell's mass and the ledger were identical to the mirror's.
    pub identical_frames: u32,
    /// After the last frame: cells whose mass differs.
    pub cells_differing: usize,
    /// The largest difference of a speed between the two while their masses were identical,
    /// relative to the largest speed.
    pub speed_difference: f64,
    /// The largest difference of a traversal while their masses were identical.
    pub traversal_difference: f64,
    /// The GPU ledger's `added - (on the glass + drained)` after the last frame (mod 2^32).
    pub gpu_imbalance: u32,
    /// The largest |`added - (on the glass + drained)`| of the GPU after any frame, micrograms.
    pub gpu_largest_imbalance: u32,
    pub gpu_added: u32,
    pub gpu_drained: u32,
    /// The GPU ledger's step count against the steps run.
    pub gpu_steps: u32,
    /// GPU cells, over every frame end, whose mass, speed or traversal was NaN, infinite or
    /// negative.
    pub gpu_bad_cells: u64,
}

/// Runs `pane` on the GPU and on the CPU mirror (f32) side by side on `schedule`, comparing
/// after every frame.
pub fn compare(
    device: &Device,
    pack: &Arc<Pack>,
    pane: &Pane,
    schedule: &super::study::Schedule,
) -> Result<GpuComparison, RuntimeError> {
    let rate = pane.rain;
    let mut gpu = GpuDroplets::new(device, Arc::clone(pack), pane.clone())?;
    let mut cpu = super::lattice::Droplets::<f32>::new(pane.clone());
    let mut out = GpuComparison { frames: schedule.frames(), ..Default::default() };
    let mut identical = true;
    let mut last = (Vec::new(), Ledger::default());
    for frame in 0..schedule.frames() {
        let rain = if frame < schedule.rain_frames() { rate } else { 0.0 };
        if rain != gpu.pane().rain {
            gpu.set_rain(rain)?;
        }
        cpu.pane.rain = rain;
        gpu.frame(device, frame, schedule.frame_dt())?;
        cpu.frame(frame, schedule.frame_dt());
        let (cells, ledger) = gpu.read()?;
        let same_mass = cells.iter().zip(&cpu.cells).all(|(a, b)| a.mass == b.mass);
        identical &= same_mass && ledger.added == cpu.ledger.added && ledger.drained == cpu.ledger.drained;
        if identical {
            out.identical_frames = frame + 1;
            let top = cpu.cells.iter().map(|c| f64::from(c.speed)).fold(0.0, f64::max).max(1e-30);
            for (a, b) in cells.iter().zip(&cpu.cells) {
                out.speed_difference = out.speed_difference.max(f64::from((a.speed - b.speed).abs()) / top);
                out.traversal_difference = out.traversal_difference.max(f64::from((a.traversal - b.traversal).abs()));
            }
        }
        out.gpu_bad_cells += cells
            .iter()
            .filter(|c| {
                let values = [c.mass, c.speed, c.traversal];
                values.iter().any(|v| !v.is_finite() || *v < 0.0)
            })
            .count() as u64;
        let on_glass: u64 = cells.iter().map(|c| c.mass as u64).sum();
        let imbalance = ledger.added.wrapping_sub((on_glass as u32).wrapping_add(ledger.drained)) as i32;
        out.gpu_largest_imbalance = out.gpu_largest_imbalance.max(imbalance.unsigned_abs());
        last = (cells, ledger);
    }
    let (cells, ledger) = last;
    out.cells_differing = cells.iter().zip(&cpu.cells).filter(|(a, b)| a.mass != b.mass).count();
    let on_glass: u64 = cells.iter().map(|c| c.mass as u64).sum();
    out.gpu_imbalance = ledger.added.wrapping_sub((on_glass as u32).wrapping_add(ledger.drained));
    out.gpu_added = ledger.added;
    out.gpu_drained = ledger.drained;
    out.gpu_steps = ledger.steps;
    out.steps = cpu.ledger.steps;
    Ok(out)
}
