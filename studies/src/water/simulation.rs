//! The ripple lattice on the GPU: seeding, substeps and Sobel normals as compute dispatches.
//!
//! Built on the raw Vulkan layer and the pack's compute permutations (`water_ripples`,
//! `water_seed`, `water_normals`), through [`downpour_runtime::shaders::PipelineLibrary`]. The lattice is
//! two rg32f storage images that swap roles every substep (the chapter's texture feedback);
//! Crank–Nicolson adds two more for the Jacobi iterates. Every image stays in `GENERAL` layout
//! and dispatches are ordered by compute→compute memory barriers. [`RippleSimulation::advance`]
//! plans the substeps with [`plan_substeps`] first, so nothing unstable runs unless the request
//! opts in to explicit Euler.

use std::sync::Arc;

use downpour_dsl::layout::FRAME_GLOBALS_SIZE;
use downpour_dsl::pack::Pack;
use downpour_dsl::PermutationKey;

use super::reference::StepArgs;
use super::seeding::{Drop, SplatShape};
use super::stability::{plan_substeps, Boundary, Integrator, StabilityError, StepPlan, StepRequest};
use downpour_runtime::shaders::{MaterialPipeline, PassTargets, PipelineDesc, PipelineLibrary};
use downpour_runtime::vulkan::{
    vk, write_descriptor_set, Access, Buffer, BufferDesc, CommandRecorder, DescriptorPool, DescriptorWrite, Device,
    GpuTimer, Image, ImageDesc, Result, RuntimeError,
};

/// Local size of every water kernel (`local_size` in the materials).
const GROUP: u32 = 8;
const LATTICE_FORMAT: vk::Format = vk::Format::R32G32_SFLOAT;
/// The normal map of `water_normals`: xyz · 0.5 + 0.5, height in alpha.
pub const NORMAL_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

/// What lattice to simulate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RippleDesc {
    pub width: u32,
    pub height: u32,
    pub integrator: Integrator,
    pub boundary: Boundary,
    /// The most drops one [`RippleSimulation::seed`] call takes.
    pub max_drops: u32,
}

impl RippleDesc {
    /// The chapter's lattice: 256², reflective, leapfrog, up to 256 drops a frame.
    pub fn toyshop() -> Self {
        Self {
            width: 256,
            height: 256,
            integrator: Integrator::Leapfrog,
            boundary: Boundary::Reflective,
            max_drops: 256,
        }
    }

    fn cells(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// A frame step that could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum WaterError {
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Step,
    CnRhs,
    CnJacobi,
    CnFinish,
}

impl Phase {
    fn axis_value(self) -> &'static str {
        match self {
            Self::Step => "step",
            Self::CnRhs => "cn_rhs",
            Self::CnJacobi => "cn_jacobi",
            Self::CnFinish => "cn_finish",
        }
    }
}

/// The GPU ripple lattice.
pub struct RippleSimulation {
    desc: RippleDesc,
    library: PipelineLibrary,
    /// `[A, B]`: the lattice swaps between them; `current` is the one holding the state.
    lattice: [Image; 2],
    iterates: [Image; 2],
    drops: Image,
    drops_width: u32,
    normals: Image,
    current: usize,
    upload: Buffer,
    readback: Buffer,
    _frame: Buffer,
    _pool: DescriptorPool,
    frame_sets: [vk::DescriptorSet; 3],
    /// `[current][iterate direction]`: direction 0 reads iterate A and writes B.
    ripple_sets: [[vk::DescriptorSet; 2]; 2],
    seed_sets: [vk::DescriptorSet; 2],
    normal_sets: [vk::DescriptorSet; 2],
    /// `None` on a device without timestamps: the lattice runs untimed.
    timer: Option<GpuTimer>,
}

/// The simulation's images, as [`RippleSimulation::new`] creates them.
pub struct LatticeImages {
    pub lattice: [Image; 2],
    pub iterates: [Image; 2],
    pub drops: Image,
    pub drops_width: u32,
    pub normals: Image,
}

impl LatticeImages {
    /// The lattice's images without pipelines: what a render that keeps unused resources
    /// (`RenderOptions::keep_unused`) allocates when its pack cannot run the simulation.
    pub fn new(device: &Device, desc: RippleDesc) -> Result<Self> {
        let storage =
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC | vk::ImageUsageFlags::TRANSFER_DST;
        let image = |name: &str, format, width, height, usage| {
            Image::new(device, name, ImageDesc::flat(format, width, height, usage))
        };
        let (w, h) = (desc.width, desc.height);
        let lattice =
            [image("ripples A", LATTICE_FORMAT, w, h, storage)?, image("ripples B", LATTICE_FORMAT, w, h, storage)?];
        let iterates = [
            image("ripple iterate A", LATTICE_FORMAT, w, h, storage)?,
            image("ripple iterate B", LATTICE_FORMAT, w, h, storage)?,
        ];
        let drops_width = desc.max_drops.clamp(1, 1024);
        let drops_height = desc.max_drops.div_ceil(drops_width).max(1);
        let drops = image("raindrops", vk::Format::R32G32B32A32_SFLOAT, drops_width, drops_height, storage)?;
        let normals = image("ripple normals", NORMAL_FORMAT, w, h, storage | vk::ImageUsageFlags::SAMPLED)?;
        Ok(Self { lattice, iterates, drops, drops_width, normals })
    }
}

fn key_of(material: &str, axes: &[(&str, &str)]) -> PermutationKey {
    PermutationKey::new(material, "simulate", axes.iter().copied())
}

impl RippleSimulation {
    pub fn new(device: &Device, pack: Arc<Pack>, desc: RippleDesc) -> Result<Self> {
        if desc.width == 0 || desc.height == 0 || desc.max_drops == 0 {
            return Err(RuntimeError::InvalidDescription {
                what: "ripple lattice",
                reason: format!("{}x{} with {} drops is empty", desc.width, desc.height, desc.max_drops),
            });
        }
        let mut library = PipelineLibrary::new(pack, None);
        let mut descs = Vec::new();
        for phase in Self::phases(desc.integrator) {
            descs.push(Self::ripple_key(desc, *phase));
        }
        descs.push(Self::seed_key(desc));
        descs.push(Self::normal_key(desc));
        for key in &descs {
            library.pipeline(device, PipelineDesc { key: *key, targets: PassTargets::Compute })?;
        }

        let LatticeImages { lattice, iterates, drops, drops_width, normals } = LatticeImages::new(device, desc)?;
        let drops_height = desc.max_drops.div_ceil(drops_width);

        let lattice_bytes = desc.cells() as u64 * 8;
        let drop_bytes = u64::from(drops_width * drops_height) * 16;
        let upload = Buffer::new(device, "ripple upload", BufferDesc::upload(lattice_bytes.max(drop_bytes)))?;
        let readback =
            Buffer::new(device, "ripple readback", BufferDesc::readback(lattice_bytes.max(desc.cells() as u64 * 4)))?;
        let mut frame = Buffer::new(device, "ripple frame globals", BufferDesc::upload(u64::from(FRAME_GLOBALS_SIZE)))?;
        frame.write(0, &vec![0u8; FRAME_GLOBALS_SIZE as usize])?;

        let mut pool = DescriptorPool::new(device, 16, 64)?;
        let layout_of = |library: &PipelineLibrary, key: PermutationKey| {
            Arc::clone(
                &library.get(&PipelineDesc { key, targets: PassTargets::Compute }).expect("created above").layout,
            )
        };
        let ripple_layout = layout_of(&library, Self::ripple_key(desc, Self::phases(desc.integrator)[0]));
        let seed_layout = layout_of(&library, Self::seed_key(desc));
        let normal_layout = layout_of(&library, Self::normal_key(desc));
        let mut frame_sets = [vk::DescriptorSet::null(); 3];
        for (set, layout) in frame_sets.iter_mut().zip([&ripple_layout, &seed_layout, &normal_layout]) {
            *set = pool.allocate(layout, 0)?;
            write_descriptor_set(device, *set, &[DescriptorWrite::UniformBuffer { binding: 0, buffer: &frame }]);
        }
        let mut ripple_sets = [[vk::DescriptorSet::null(); 2]; 2];
        for (current, sets) in ripple_sets.iter_mut().enumerate() {
            for (direction, set) in sets.iter_mut().enumerate() {
                *set = pool.allocate(&ripple_layout, 1)?;
                let storage = |binding, image| DescriptorWrite::StorageImage { binding, image };
                write_descriptor_set(
                    device,
                    *set,
                    &[
                        storage(1, &lattice[current]),
                        storage(2, &lattice[1 - current]),
                        storage(3, &iterates[direction]),
                        storage(4, &iterates[1 - direction]),
                    ],
                );
            }
        }
        let mut seed_sets = [vk::DescriptorSet::null(); 2];
        let mut normal_sets = [vk::DescriptorSet::null(); 2];
        for current in 0..2 {
            seed_sets[current] = pool.allocate(&seed_layout, 1)?;
            write_descriptor_set(
                device,
                seed_sets[current],
                &[
                    DescriptorWrite::StorageImage { binding: 1, image: &lattice[current] },
                    DescriptorWrite::StorageImage { binding: 2, image: &drops },
                ],
            );
            normal_sets[current] = pool.allocate(&normal_layout, 1)?;
            write_descriptor_set(
                device,
                normal_sets[current],
                &[
                    DescriptorWrite::StorageImage { binding: 1, image: &lattice[current] },
                    DescriptorWrite::StorageImage { binding: 2, image: &normals },
                ],
            );
        }
        // Zeros to start every image from: the upload buffer is large enough for each.
        let mut upload = upload;
        upload.write(0, &vec![0u8; upload.size() as usize])?;
        let timer = GpuTimer::new(device, 1).ok();
        let simulation = Self {
            desc,
            library,
            lattice,
            iterates,
            drops,
            drops_width,
            normals,
            current: 0,
            upload,
            readback,
            _frame: frame,
            _pool: pool,
            frame_sets,
            ripple_sets,
            seed_sets,
            normal_sets,
            timer,
        };
        // Every image starts at zero, in GENERAL layout for the kernels.
        device.submit_and_wait("clear the ripple lattice", |rec| {
            for image in simulation.images() {
                rec.transition(image, Access::Nothing, Access::TransferWrite);
                rec.copy_buffer_to_image(&simulation.upload, image);
                rec.transition(image, Access::TransferWrite, Access::ComputeShaderWrite);
            }
            Ok(())
        })?;
        Ok(simulation)
    }

    fn images(&self) -> [&Image; 6] {
        [&self.lattice[0], &self.lattice[1], &self.iterates[0], &self.iterates[1], &self.drops, &self.normals]
    }

    fn phases(integrator: Integrator) -> &'static [Phase] {
        match integrator {
            Integrator::CrankNicolson => &[Phase::CnRhs, Phase::CnJacobi, Phase::CnFinish],
            _ => &[Phase::Step],
        }
    }

    fn ripple_key(desc: RippleDesc, phase: Phase) -> PermutationKey {
        key_of(
            "water_ripples",
            &[
                ("integrator", desc.integrator.axis_value()),
                ("phase", phase.axis_value()),
                ("boundary", desc.boundary.axis_value()),
            ],
        )
    }

    fn seed_key(desc: RippleDesc) -> PermutationKey {
        let state = if desc.integrator.stores_previous_height() { "previous_height" } else { "velocity" };
        key_of("water_seed", &[("state", state)])
    }

    fn normal_key(desc: RippleDesc) -> PermutationKey {
        key_of("water_normals", &[("boundary", desc.boundary.axis_value())])
    }

    /// The names of the simulation's images (as the device's memory accounting knows them).
    pub fn image_names(&self) -> Vec<&'static str> {
        vec!["ripples A", "ripples B", "ripple iterate A", "ripple iterate B", "raindrops", "ripple normals"]
    }

    pub fn desc(&self) -> &RippleDesc {
        &self.desc
    }

    /// The normal map (rgba8 UNORM, `GENERAL` layout) that puddle surfaces sample.
    pub fn normal_map(&self) -> &Image {
        &self.normals
    }

    /// Replaces the lattice: heights `z` and second channel `w`, row-major.
    pub fn upload(&mut self, device: &Device, z: &[f32], w: &[f32]) -> Result<()> {
        let cells = self.desc.cells();
        if z.len() != cells || w.len() != cells {
            return Err(RuntimeError::InvalidDescription {
                what: "ripple upload",
                reason: format!("{} heights and {} second values for {cells} cells", z.len(), w.len()),
            });
        }
        let bytes: Vec<u8> = z.iter().zip(w).flat_map(|(a, b)| [a.to_ne_bytes(), b.to_ne_bytes()]).flatten().collect();
        self.upload.write(0, &bytes)?;
        let target = &self.lattice[self.current];
        let upload = &self.upload;
        device.submit_and_wait("upload the ripple lattice", |rec| {
            rec.transition(target, Access::ComputeShaderWrite, Access::TransferWrite);
            rec.copy_buffer_to_image(upload, target);
            rec.transition(target, Access::TransferWrite, Access::ComputeShaderWrite);
            Ok(())
        })
    }

    /// The lattice: heights and second channel, row-major.
    pub fn read(&self, device: &Device) -> Result<(Vec<f32>, Vec<f32>)> {
        let floats = self.read_image(device, &self.lattice[self.current], 8)?;
        Ok((floats.iter().step_by(2).copied().collect(), floats.iter().skip(1).step_by(2).copied().collect()))
    }

    /// The normal map's texels, RGBA8 row-major.
    pub fn read_normals(&self, device: &Device) -> Result<Vec<u8>> {
        let (image, readback) = (&self.normals, &self.readback);
        device.submit_and_wait("read the ripple normals", |rec| {
            rec.transition(image, Access::ComputeShaderWrite, Access::TransferRead);
            rec.copy_image_to_buffer(image, readback);
            rec.transition(image, Access::TransferRead, Access::ComputeShaderWrite);
            rec.memory_barrier(Access::TransferWrite, Access::HostRead);
            Ok(())
        })?;
        Ok(self.readback.mapped()?[..self.desc.cells() * 4].to_vec())
    }

    fn read_image(&self, device: &Device, image: &Image, texel: usize) -> Result<Vec<f32>> {
        let readback = &self.readback;
        device.submit_and_wait("read the ripple lattice", |rec| {
            rec.transition(image, Access::ComputeShaderWrite, Access::TransferRead);
            rec.copy_image_to_buffer(image, readback);
            rec.transition(image, Access::TransferRead, Access::ComputeShaderWrite);
            rec.memory_barrier(Access::TransferWrite, Access::HostRead);
            Ok(())
        })?;
        let bytes = &self.readback.mapped()?[..self.desc.cells() * texel];
        Ok(bytes.chunks_exact(4).map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]])).collect())
    }

    /// Adds every drop's splat to the heights.
    pub fn seed(&mut self, device: &Device, drops: &[Drop], shape: SplatShape) -> Result<()> {
        if !self.upload_drops(drops)? {
            return Ok(());
        }
        let count = drops.len() as u32;
        let this = &*self;
        device.submit_and_wait("seed raindrops", |rec| {
            this.record_seed(rec, count, shape);
            Ok(())
        })
    }

    /// Writes the drops for the seeding kernel; `false` when there are none.
    fn upload_drops(&mut self, drops: &[Drop]) -> Result<bool> {
        if drops.len() > self.desc.max_drops as usize {
            return Err(RuntimeError::InvalidDescription {
                what: "raindrops",
                reason: format!("{} drops exceed the lattice's {} per call", drops.len(), self.desc.max_drops),
            });
        }
        if drops.is_empty() {
            return Ok(false);
        }
        let bytes: Vec<u8> =
            drops.iter().flat_map(|d| [d.x, d.y, d.mass, d.radius]).flat_map(f32::to_ne_bytes).collect();
        self.upload.write(0, &bytes)?;
        Ok(true)
    }

    fn record_seed(&self, rec: &mut CommandRecorder, count: u32, shape: SplatShape) {
        let pipeline = self.pipeline(Self::seed_key(self.desc));
        let size = [self.desc.width, self.desc.height, count, self.drops_width];
        let push = push_constants(size, [shape.wavelength, shape.decay, 0.0, 0.0]);
        let groups = self.groups();
        rec.transition(&self.drops, Access::ComputeShaderWrite, Access::TransferWrite);
        rec.copy_buffer_to_image(&self.upload, &self.drops);
        rec.transition(&self.drops, Access::TransferWrite, Access::ComputeShaderWrite);
        rec.bind_pipeline(&pipeline.pipeline);
        rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, 0, self.frame_sets[1]);
        rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, 1, self.seed_sets[self.current]);
        rec.push_constants(&pipeline.layout, &push);
        rec.dispatch(groups[0], groups[1], 1);
        rec.memory_barrier(Access::ComputeShaderWrite, Access::ComputeShaderWrite);
    }

    /// Plans the frame's step (refusing what is unstable) and takes it.
    pub fn advance(&mut self, device: &Device, request: &StepRequest) -> std::result::Result<StepPlan, WaterError> {
        if request.integrator != self.desc.integrator {
            return Err(RuntimeError::InvalidDescription {
                what: "ripple step",
                reason: format!("the lattice runs {}, not {}", self.desc.integrator, request.integrator),
            }
            .into());
        }
        let plan = plan_substeps(request)?;
        self.step(device, &Self::step_args(request, &plan), plan.substeps)?;
        Ok(plan)
    }

    /// The kernel arguments of one substep of `plan`.
    pub fn step_args(request: &StepRequest, plan: &StepPlan) -> StepArgs {
        StepArgs {
            dt: plan.sub_dt,
            k: (request.wave_speed / request.spacing).powi(2),
            damping: request.damping,
            jacobi_iterations: plan.jacobi_iterations,
        }
    }

    /// `substeps` substeps with `args`, unchecked: callers outside tests use [`Self::advance`].
    pub fn step(&mut self, device: &Device, args: &StepArgs, substeps: u32) -> Result<()> {
        self.submit_steps(device, args, substeps, false).map(|_| ())
    }

    /// Like [`Self::step`], and returns the GPU time of the substeps in milliseconds.
    pub fn timed_step(&mut self, device: &Device, args: &StepArgs, substeps: u32) -> Result<f64> {
        self.submit_steps(device, args, substeps, true)
    }

    fn submit_steps(&mut self, device: &Device, args: &StepArgs, substeps: u32, timed: bool) -> Result<f64> {
        self.submit_timed(device, "ripple substeps", timed, |this, rec| this.record_substeps(rec, args, substeps))
    }

    /// One frame of the puddles in one submission, timed as a whole: the drops' splats, the
    /// substeps, then the normal map of the new heights. Returns the GPU milliseconds.
    pub fn frame(
        &mut self,
        device: &Device,
        drops: &[Drop],
        shape: SplatShape,
        args: &StepArgs,
        substeps: u32,
        normal_strength: f32,
    ) -> Result<f64> {
        let seeding = self.upload_drops(drops)?;
        let count = drops.len() as u32;
        self.submit_timed(device, "ripple frame", true, |this, rec| {
            if seeding {
                this.record_seed(rec, count, shape);
            }
            let current = this.record_substeps(rec, args, substeps);
            this.record_normals(rec, normal_strength, current);
            current
        })
    }

    /// Submit `record` (which returns the lattice state it leaves current) and wait, wrapped in
    /// the `ripples` timestamps when `timed`; returns the GPU milliseconds (0 untimed).
    fn submit_timed(
        &mut self,
        device: &Device,
        what: &'static str,
        timed: bool,
        record: impl FnOnce(&Self, &mut CommandRecorder) -> usize,
    ) -> Result<f64> {
        let mut timer = self.timer.take();
        let this = &*self;
        let mut current = self.current;
        let submitted = device.submit_and_wait(what, |rec| {
            if let Some(timer) = timer.as_mut().filter(|_| timed) {
                timer.reset(rec);
                timer.begin(rec, "ripples")?;
            }
            current = record(this, rec);
            if let Some(timer) = timer.as_mut().filter(|_| timed) {
                timer.end(rec, "ripples")?;
            }
            Ok(())
        });
        self.timer = timer;
        submitted?;
        self.current = current;
        self.read_timer(timed)
    }

    fn read_timer(&self, timed: bool) -> Result<f64> {
        match (&self.timer, timed) {
            (Some(timer), true) => Ok(timer.read()?.first().map_or(0.0, |t| t.milliseconds)),
            _ => Ok(0.0),
        }
    }

    /// Records `substeps` substeps from the current lattice; returns the lattice holding the
    /// result.
    fn record_substeps(&self, rec: &mut CommandRecorder, args: &StepArgs, substeps: u32) -> usize {
        let phases = Self::phases(self.desc.integrator);
        let pipelines: Vec<_> = phases.iter().map(|&p| (p, self.pipeline(Self::ripple_key(self.desc, p)))).collect();
        let size = [self.desc.width, self.desc.height, 0, 0];
        let push = push_constants(size, [args.dt as f32, args.k as f32, args.damping as f32, 0.0]);
        let groups = self.groups();
        let mut current = self.current;
        let frame_set = self.frame_sets[0];
        let sets = self.ripple_sets;
        let mut bound = None;
        let mut dispatch = |rec: &mut CommandRecorder, phase: Phase, set: vk::DescriptorSet| {
            let pipeline = pipelines.iter().find(|(p, _)| *p == phase).map(|(_, p)| *p).expect("phase pipeline");
            if bound != Some(phase) {
                rec.bind_pipeline(&pipeline.pipeline);
                rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, 0, frame_set);
                rec.push_constants(&pipeline.layout, &push);
                bound = Some(phase);
            }
            rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, 1, set);
            rec.dispatch(groups[0], groups[1], 1);
            rec.memory_barrier(Access::ComputeShaderWrite, Access::ComputeShaderWrite);
        };
        for _ in 0..substeps {
            match phases[0] {
                Phase::Step => dispatch(rec, Phase::Step, sets[current][0]),
                _ => {
                    // cn_rhs writes iterate A (direction 1); sweep k reads direction k % 2.
                    dispatch(rec, Phase::CnRhs, sets[current][1]);
                    for sweep in 0..args.jacobi_iterations {
                        dispatch(rec, Phase::CnJacobi, sets[current][(sweep % 2) as usize]);
                    }
                    dispatch(rec, Phase::CnFinish, sets[current][(args.jacobi_iterations % 2) as usize]);
                }
            }
            current = 1 - current;
        }
        current
    }

    /// Writes the Sobel normal map of the current heights; `strength` scales heights to slopes.
    pub fn compute_normals(&mut self, device: &Device, strength: f32) -> Result<()> {
        let this = &*self;
        device.submit_and_wait("ripple normals", |rec| {
            this.record_normals(rec, strength, this.current);
            Ok(())
        })
    }

    fn record_normals(&self, rec: &mut CommandRecorder, strength: f32, current: usize) {
        let pipeline = self.pipeline(Self::normal_key(self.desc));
        let push = push_constants([self.desc.width, self.desc.height, 0, 0], [strength, 0.0, 0.0, 0.0]);
        let groups = self.groups();
        rec.bind_pipeline(&pipeline.pipeline);
        rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, 0, self.frame_sets[2]);
        rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, 1, self.normal_sets[current]);
        rec.push_constants(&pipeline.layout, &push);
        rec.dispatch(groups[0], groups[1], 1);
        rec.memory_barrier(Access::ComputeShaderWrite, Access::ComputeShaderWrite);
    }

    fn pipeline(&self, key: PermutationKey) -> &MaterialPipeline {
        self.library
            .get(&PipelineDesc { key, targets: PassTargets::Compute })
            .expect("created in RippleSimulation::new")
    }

    fn groups(&self) -> [u32; 2] {
        [self.desc.width.div_ceil(GROUP), self.desc.height.div_ceil(GROUP)]
    }
}

/// `dispatch` of the generated compute stages: `uvec4 size; vec4 args;`.
fn push_constants(size: [u32; 4], args: [f32; 4]) -> Vec<u8> {
    size.iter().flat_map(|v| v.to_ne_bytes()).chain(args.iter().flat_map(|v| v.to_ne_bytes())).collect()
}
