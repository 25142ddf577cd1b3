//! The frame graph: passes declare the render targets they read and write, and the graph
//! orders them, drops passes whose results nobody uses, creates only the targets the
//! remaining passes touch, inserts the barriers between them, begins and ends dynamic
//! rendering, and wraps every pass in GPU timestamps.
//!
//! Storage buffers are resources of the same graph: passes read and write them (compute
//! passes update them in place, particle passes draw from them), the graph orders those uses
//! with memory barriers, and a buffer keeps its contents from frame to frame (the renderer
//! waits for each frame, so the next frame's first use sees the last frame's writes).
//!
//! Building a graph is declarative ([`GraphBuilder`]); the renderer declares the passes and
//! targets of the scene's resolved effects ([`downpour_dsl::frame::Frame`]) and records each
//! pass's draws through the callback of [`FrameGraph::execute`]. Passes are declared in frame
//! order, so a pass reads what the passes before it wrote; which passes run is
//! [`downpour_dsl::frame::plan`], the one rule the compiler's reachability also uses. Each
//! frame starts every target as [`Access::Nothing`] (its contents discarded): every target's
//! first use in a frame must clear it or overwrite it entirely.
//!
//! That rule lets targets share memory: two targets of the same format and size whose uses do
//! not overlap in the pass order (the scene before the glow, and the glow's result after it)
//! are one image ([`alias_slots`]). Persistent targets, cube targets, buffers and the frame's
//! outputs keep their own. The barrier before the second target's first use waits for the
//! first target's last one, as between two uses of one target.

use downpour_dsl::frame::{self, PlanPass};

use crate::vulkan::{
    vk, Access, Buffer, BufferDesc, BufferLocation, ColorAttachment, CommandRecorder, DepthAttachment, Device,
    GpuTimer, Image, ImageDesc, ImageView, RenderingDesc, Result, RuntimeError, ViewDesc,
};

/// The size of a target, relative to the frame's output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TargetSize {
    Full,
    /// The output size divided by this in each dimension (at least one texel).
    Divided(u32),
    Fixed(u32, u32),
}

/// A render target a pass can declare, or a storage buffer (`buffer` bytes).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TargetDesc {
    pub name: String,
    pub format: vk::Format,
    pub size: TargetSize,
    /// `Some(bytes)` for a storage buffer; then `format` and `size` are unused.
    pub buffer: Option<u64>,
    /// An image kept from frame to frame: zero when created, each frame's first use sees what
    /// the last frame left (buffers always are).
    pub persistent: bool,
    /// A cube map of six square faces (the size's width), rendered face by face.
    pub cube: bool,
}

impl TargetDesc {
    pub fn new(name: impl Into<String>, format: vk::Format, size: TargetSize) -> Self {
        Self { name: name.into(), format, size, buffer: None, persistent: false, cube: false }
    }

    /// The same target as a cube map.
    pub fn cube(self) -> Self {
        Self { cube: true, ..self }
    }

    /// The same target, kept from frame to frame.
    pub fn persistent(self) -> Self {
        Self { persistent: true, ..self }
    }

    /// A device-local storage buffer of `bytes`, zero when created.
    pub fn buffer(name: impl Into<String>, bytes: u64) -> Self {
        Self {
            name: name.into(),
            format: vk::Format::UNDEFINED,
            size: TargetSize::Full,
            buffer: Some(bytes.max(4)),
            persistent: true,
            cube: false,
        }
    }

    pub fn extent(&self, output: vk::Extent2D) -> vk::Extent2D {
        match self.size {
            TargetSize::Full => output,
            TargetSize::Divided(d) => {
                let d = d.max(1);
                vk::Extent2D { width: (output.width / d).max(1), height: (output.height / d).max(1) }
            }
            TargetSize::Fixed(width, height) => vk::Extent2D { width, height },
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TargetId(usize);

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PassId(pub usize);

/// How a pass uses one target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetUse {
    pub target: TargetId,
    pub access: Access,
    /// For attachments: clear to this value at the start of the pass (depth uses `[0]`).
    pub clear: Option<[f32; 4]>,
}

/// A declared pass.
#[derive(Clone, Debug)]
pub struct PassDecl {
    pub name: String,
    pub reads: Vec<TargetUse>,
    pub writes: Vec<TargetUse>,
    /// Renderings of the pass: 6 for one into each face of cube attachments, else 1.
    pub faces: u32,
}

impl PassDecl {
    pub fn new(name: impl Into<String>) -> Self {
        Self { name: name.into(), reads: Vec::new(), writes: Vec::new(), faces: 1 }
    }

    /// Renders six times, once into each face of its (cube) attachments.
    pub fn cube_faces(mut self) -> Self {
        self.faces = 6;
        self
    }

    /// Sampled in the fragment shader.
    pub fn sample(mut self, target: TargetId) -> Self {
        self.reads.push(TargetUse { target, access: Access::FragmentShaderRead, clear: None });
        self
    }

    /// Rendered into as the colour attachment, cleared first when `clear` is given.
    pub fn color(mut self, target: TargetId, clear: Option<[f32; 4]>) -> Self {
        self.writes.push(TargetUse { target, access: Access::ColorAttachmentWrite, clear });
        self
    }

    /// Read in `access` (sampled or as storage, by a shader stage), without an attachment.
    pub fn read(mut self, target: TargetId, access: Access) -> Self {
        self.reads.push(TargetUse { target, access, clear: None });
        self
    }

    /// The source of a copy.
    pub fn copy_from(mut self, target: TargetId) -> Self {
        self.reads.push(TargetUse { target, access: Access::TransferRead, clear: None });
        self
    }

    /// The destination of a copy.
    pub fn copy_to(mut self, target: TargetId) -> Self {
        self.writes.push(TargetUse { target, access: Access::TransferWrite, clear: None });
        self
    }

    /// Written as a storage image or buffer by a compute shader (reading it too is allowed).
    pub fn storage(mut self, target: TargetId) -> Self {
        self.writes.push(TargetUse { target, access: Access::ComputeShaderWrite, clear: None });
        self
    }

    /// Depth-tested (and written, as the pipeline says) as the depth attachment.
    pub fn depth(mut self, target: TargetId, clear: Option<f32>) -> Self {
        self.writes.push(TargetUse { target, access: Access::DepthAttachmentWrite, clear: clear.map(|d| [d; 4]) });
        self
    }

    fn uses(&self) -> impl Iterator<Item = &TargetUse> {
        self.reads.iter().chain(&self.writes)
    }
}

/// Collects targets and passes; [`GraphBuilder::build`] turns them into a [`FrameGraph`].
pub struct GraphBuilder {
    output_extent: vk::Extent2D,
    targets: Vec<TargetDesc>,
    passes: Vec<PassDecl>,
    outputs: Vec<(TargetId, Access)>,
    keep_unused: bool,
}

impl GraphBuilder {
    pub fn new(output_extent: vk::Extent2D) -> Self {
        Self { output_extent, targets: Vec::new(), passes: Vec::new(), outputs: Vec::new(), keep_unused: false }
    }

    /// Creates every declared target, also those only culled passes use (to measure what
    /// culling saves). What runs is unchanged: culled passes still do not execute.
    pub fn keep_unused(&mut self) {
        self.keep_unused = true;
    }

    /// The passes that will run, in order, without creating anything.
    pub fn kept_passes(&self) -> Result<Vec<PassId>> {
        Ok(plan(&self.passes, self.targets.len(), &self.outputs)?.order)
    }

    pub fn target(&mut self, desc: TargetDesc) -> TargetId {
        self.targets.push(desc);
        TargetId(self.targets.len() - 1)
    }

    pub fn pass(&mut self, pass: PassDecl) -> PassId {
        self.passes.push(pass);
        PassId(self.passes.len() - 1)
    }

    /// Marks `target` as a result of the frame, left in `access` after the last pass (e.g.
    /// [`Access::TransferRead`] for read-back). Passes that contribute to no output are culled.
    pub fn output(&mut self, target: TargetId, access: Access) {
        self.outputs.push((target, access));
    }

    /// Orders and culls the passes, then creates the targets the kept passes use.
    pub fn build(self, device: &Device) -> Result<FrameGraph> {
        let mut plan = plan(&self.passes, self.targets.len(), &self.outputs)?;
        if self.keep_unused {
            for pass in &self.passes {
                for u in pass.uses() {
                    plan.usage[u.target.0] |= usage_for(u.access);
                }
            }
        }
        let mut usages = Vec::with_capacity(self.targets.len());
        let mut buffers = Vec::with_capacity(self.targets.len());
        for (i, desc) in self.targets.iter().enumerate() {
            if let Some(bytes) = desc.buffer {
                let used = self.keep_unused || !plan.usage[i].is_empty();
                usages.push(vk::ImageUsageFlags::empty());
                buffers.push(if used { Some(Buffer::new(device, &desc.name, storage_buffer(bytes))?) } else { None });
                continue;
            }
            buffers.push(None);
            let mut usage = plan.usage[i];
            if self.keep_unused && usage.is_empty() {
                let depth = matches!(desc.format, vk::Format::D16_UNORM | vk::Format::D32_SFLOAT);
                usage = vk::ImageUsageFlags::SAMPLED
                    | if depth {
                        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
                    } else {
                        vk::ImageUsageFlags::COLOR_ATTACHMENT
                    };
            }
            if desc.persistent && !usage.is_empty() {
                usage |= vk::ImageUsageFlags::TRANSFER_DST;
            }
            usages.push(usage);
        }
        // One image per slot, with every use of the targets that share it.
        let lives: Vec<Option<Life>> = (0..self.targets.len())
            .map(|i| {
                let t = &self.targets[i];
                let output = self.outputs.iter().any(|(o, _)| o.0 == i);
                let alone = t.buffer.is_some() || t.persistent || t.cube || output || self.keep_unused;
                (!alone && !usages[i].is_empty()).then(|| {
                    let at = |p: &PassId| self.passes[p.0].uses().any(|u| u.target.0 == i);
                    let first = plan.order.iter().position(at).unwrap_or(0);
                    let last = plan.order.iter().rposition(at).unwrap_or(first);
                    Life { first, last, format: t.format, extent: t.extent(self.output_extent) }
                })
            })
            .collect();
        let slot_of = alias_slots(&lives);
        let mut slot_image: Vec<Option<usize>> = vec![None; self.targets.len()];
        let mut images: Vec<Image> = Vec::new();
        let mut phys = Vec::with_capacity(self.targets.len());
        for (i, desc) in self.targets.iter().enumerate() {
            if usages[i].is_empty() {
                phys.push(None);
                continue;
            }
            let owner = slot_of[i].unwrap_or(i);
            if let Some(shared) = slot_image[owner] {
                phys.push(Some(shared));
                continue;
            }
            let usage = (0..self.targets.len())
                .filter(|&j| slot_of[j].unwrap_or(j) == owner)
                .fold(vk::ImageUsageFlags::empty(), |u, j| u | usages[j]);
            let extent = desc.extent(self.output_extent);
            let image_desc = if desc.cube {
                ImageDesc::cube(desc.format, extent.width, usage)
            } else {
                ImageDesc::flat(desc.format, extent.width, extent.height, usage)
            };
            // A shared image is named after the targets it holds.
            let names: Vec<&str> = (0..self.targets.len())
                .filter(|&j| slot_of[j].is_some_and(|s| s == owner))
                .map(|j| self.targets[j].name.as_str())
                .collect();
            let name = if names.len() > 1 { names.join(" + ") } else { desc.name.clone() };
            images.push(Image::new(device, &name, image_desc)?);
            slot_image[owner] = Some(images.len() - 1);
            phys.push(Some(images.len() - 1));
        }
        // Buffers and persistent colour images start at zero: their first frame reads zeros. A
        // persistent depth target is not cleared here (its first writer clears it).
        let is_depth = |t: &TargetDesc| matches!(t.format, vk::Format::D16_UNORM | vk::Format::D32_SFLOAT);
        let created: Vec<&Buffer> = buffers.iter().flatten().collect();
        let kept: Vec<&Image> = self
            .targets
            .iter()
            .zip(&phys)
            .filter(|(t, _)| t.persistent && !is_depth(t))
            .filter_map(|(_, i)| i.map(|i| &images[i]))
            .collect();
        if !created.is_empty() || !kept.is_empty() {
            device.submit_and_wait("zero persistent resources", |rec| {
                for b in &created {
                    rec.fill_buffer(b, 0);
                }
                for image in &kept {
                    rec.transition(image, Access::Nothing, Access::TransferWrite);
                    rec.clear_color_image(image);
                }
                Ok(())
            })?;
        }
        // Where each persistent resource was left: after the clear, a transfer write.
        let last = self
            .targets
            .iter()
            .map(|t| if t.persistent && !is_depth(t) { Access::TransferWrite } else { Access::Nothing })
            .collect();
        // Each face of a cube image as a 2D view, for rendering into it.
        let mut faces = Vec::with_capacity(phys.len());
        for (desc, image) in self.targets.iter().zip(&phys) {
            faces.push(match (desc.cube, image.map(|i| &images[i])) {
                (true, Some(image)) => {
                    (0..6).map(|f| image.create_view(ViewDesc::layer(f))).collect::<Result<Vec<_>>>()?
                }
                _ => Vec::new(),
            });
        }
        Ok(FrameGraph {
            targets: self.targets,
            faces,
            images,
            phys,
            buffers,
            passes: self.passes,
            order: plan.order,
            outputs: self.outputs,
            last: std::cell::RefCell::new(last),
        })
    }
}

fn storage_buffer(bytes: u64) -> BufferDesc {
    BufferDesc::new(
        bytes,
        vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST | vk::BufferUsageFlags::TRANSFER_SRC,
        BufferLocation::DeviceLocal,
    )
}

struct Plan {
    order: Vec<PassId>,
    usage: Vec<vk::ImageUsageFlags>,
}

/// Where a target that may share its image is used: the first and last of its kept passes
/// (positions in the pass order), and what an image must be to hold it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Life {
    first: usize,
    last: usize,
    format: vk::Format,
    extent: vk::Extent2D,
}

/// The image each target shares, as the index of the first target of its slot (`None`: its
/// own). Greedy in order of first use: a target takes the slot of the same format and extent
/// that fell free the earliest, a slot being free once its last target's last pass ran
/// before this target's first. Targets without a [`Life`] are left alone.
fn alias_slots(lives: &[Option<Life>]) -> Vec<Option<usize>> {
    let mut by_first: Vec<usize> = (0..lives.len()).filter(|&i| lives[i].is_some()).collect();
    by_first.sort_by_key(|&i| (lives[i].map_or(0, |l| l.first), i));
    // Each slot: its first target, and the last pass that uses it so far.
    let mut slots: Vec<(usize, usize)> = Vec::new();
    let mut slot_of = vec![None; lives.len()];
    for i in by_first {
        let Some(life) = lives[i] else { continue };
        let free = slots
            .iter_mut()
            .filter(|(owner, busy)| {
                let o = lives[*owner].expect("slots hold targets with lives");
                *busy < life.first && o.format == life.format && o.extent == life.extent
            })
            .min_by_key(|(_, busy)| *busy);
        match free {
            Some((owner, busy)) => {
                slot_of[i] = Some(*owner);
                *busy = life.last;
            }
            None => slots.push((i, life.last)),
        }
    }
    // A slot that holds one target is that target's own image.
    for (owner, _) in &slots {
        if slot_of.contains(&Some(*owner)) {
            slot_of[*owner] = Some(*owner);
        }
    }
    slot_of
}

fn usage_for(access: Access) -> vk::ImageUsageFlags {
    match access {
        Access::ColorAttachmentWrite => vk::ImageUsageFlags::COLOR_ATTACHMENT,
        Access::DepthAttachmentWrite => vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
        Access::FragmentShaderRead | Access::ComputeShaderRead | Access::VertexShaderRead => {
            vk::ImageUsageFlags::SAMPLED
        }
        Access::ComputeShaderWrite => vk::ImageUsageFlags::STORAGE,
        Access::TransferRead => vk::ImageUsageFlags::TRANSFER_SRC,
        Access::TransferWrite => vk::ImageUsageFlags::TRANSFER_DST,
        _ => vk::ImageUsageFlags::empty(),
    }
}

/// Culls passes that feed no output ([`downpour_dsl::frame::plan`]): the rest run in
/// declaration order. Derives each kept target's usage flags.
fn plan(passes: &[PassDecl], target_count: usize, outputs: &[(TargetId, Access)]) -> Result<Plan> {
    for pass in passes {
        if let Some(u) = pass.uses().find(|u| u.target.0 >= target_count) {
            return Err(RuntimeError::InvalidDescription {
                what: "frame graph",
                reason: format!("pass `{}` uses target {} that was never declared", pass.name, u.target.0),
            });
        }
    }
    let abstract_passes: Vec<PlanPass> = passes
        .iter()
        .map(|p| PlanPass {
            reads: p.reads.iter().map(|r| r.target.0).collect(),
            writes: p.writes.iter().map(|w| (w.target.0, w.clear.is_none())).collect(),
            excluded: false,
        })
        .collect();
    let output_ids: Vec<usize> = outputs.iter().map(|(t, _)| t.0).collect();
    let order: Vec<PassId> = frame::plan(&abstract_passes, target_count, &output_ids).into_iter().map(PassId).collect();
    let mut usage = vec![vk::ImageUsageFlags::empty(); target_count];
    for &PassId(p) in &order {
        for u in passes[p].uses() {
            usage[u.target.0] |= usage_for(u.access);
        }
    }
    for (t, access) in outputs {
        if !usage[t.0].is_empty() {
            usage[t.0] |= usage_for(*access);
        }
    }
    Ok(Plan { order, usage })
}

/// Targets created and passes ordered, ready to record frames.
pub struct FrameGraph {
    targets: Vec<TargetDesc>,
    /// The images; targets that share one ([`alias_slots`]) name the same index in `phys`.
    images: Vec<Image>,
    /// Each target's image in `images`, if any kept pass uses it.
    phys: Vec<Option<usize>>,
    buffers: Vec<Option<Buffer>>,
    /// The face views of each cube image (empty for other targets).
    faces: Vec<Vec<ImageView>>,
    /// The access each persistent resource was left in by the last frame.
    last: std::cell::RefCell<Vec<Access>>,
    passes: Vec<PassDecl>,
    order: Vec<PassId>,
    outputs: Vec<(TargetId, Access)>,
}

impl FrameGraph {
    /// The image of a target, if any kept pass uses it.
    pub fn image(&self, target: TargetId) -> Option<&Image> {
        self.phys.get(target.0).copied().flatten().map(|i| &self.images[i])
    }

    /// The pairs of targets that share one image, by name.
    pub fn shared_targets(&self) -> Vec<(&str, &str)> {
        let mut pairs = Vec::new();
        for (i, a) in self.phys.iter().enumerate() {
            if let Some(j) = (0..i).find(|&j| a.is_some() && self.phys[j] == *a) {
                pairs.push((self.targets[j].name.as_str(), self.targets[i].name.as_str()));
            }
        }
        pairs
    }

    /// The buffer of a storage-buffer resource, if any kept pass uses it.
    pub fn buffer(&self, target: TargetId) -> Option<&Buffer> {
        self.buffers.get(target.0).and_then(Option::as_ref)
    }

    /// The image of a target a kept pass uses, or an error naming it.
    pub fn require(&self, target: TargetId) -> Result<&Image> {
        self.image(target).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "frame graph",
            reason: format!("target `{}` is used by no kept pass", self.targets[target.0].name),
        })
    }

    /// The kept passes in execution order.
    pub fn order(&self) -> &[PassId] {
        &self.order
    }

    pub fn pass_name(&self, pass: PassId) -> &str {
        &self.passes[pass.0].name
    }

    /// The names of the targets and buffers that were created.
    pub fn created_targets(&self) -> Vec<&str> {
        self.targets
            .iter()
            .enumerate()
            .filter(|(i, _)| self.phys[*i].is_some() || self.buffers[*i].is_some())
            .map(|(_, t)| t.name.as_str())
            .collect()
    }

    /// Records one frame: for each pass in order but those `skip` names, the barriers its uses
    /// need, its rendering scope (when it has attachments) and `record` inside it, bracketed by
    /// timestamps; then the outputs' transitions to their final access.
    pub fn execute(
        &self,
        rec: &mut CommandRecorder,
        mut timer: Option<&mut GpuTimer>,
        skip: impl Fn(PassId) -> bool,
        mut record: impl FnMut(PassId, u32, &mut CommandRecorder) -> Result<()>,
    ) -> Result<()> {
        if let Some(t) = timer.as_deref_mut() {
            t.reset(rec);
        }
        // A persistent resource holds what the last frame left (frames are waited for in turn).
        // State is kept per resource in memory: targets sharing an image share it, so the first
        // use of the second waits for the last use of the first.
        let n = self.targets.len();
        let at = |t: usize| self.phys[t].map_or(t, |i| n + i);
        let mut state = vec![Access::Nothing; n + self.images.len()];
        let mut written = vec![false; n + self.images.len()];
        for (t, desc) in self.targets.iter().enumerate() {
            if desc.persistent {
                state[at(t)] = self.last.borrow()[t];
                written[at(t)] = true;
            }
        }
        for &pass_id in &self.order {
            // A pass skipped this frame leaves its targets as they were: persistent ones keep
            // what it drew last (see `Update::OnChange`).
            if skip(pass_id) {
                continue;
            }
            let pass = &self.passes[pass_id.0];
            for u in pass.uses() {
                let t = at(u.target.0);
                if state[t] != u.access || written[t] {
                    if self.targets[u.target.0].buffer.is_some() {
                        rec.memory_barrier(state[t], u.access);
                    } else {
                        rec.transition(self.require(u.target)?, state[t], u.access);
                    }
                    state[t] = u.access;
                }
                written[t] = u.access.writes();
            }
            if let Some(t) = timer.as_deref_mut() {
                t.begin(rec, &pass.name)?;
            }
            for face in 0..pass.faces {
                let rendering = self.rendering(pass, face)?;
                if let Some((extent, color, depth)) = &rendering {
                    rec.begin_rendering(&RenderingDesc { extent: *extent, color, depth: *depth });
                }
                record(pass_id, face, rec)?;
                if rendering.is_some() {
                    rec.end_rendering();
                }
            }
            if let Some(t) = timer.as_deref_mut() {
                t.end(rec, &pass.name)?;
            }
        }
        for &(target, access) in &self.outputs {
            if let (Some(image), None) = (self.image(target), self.targets[target.0].buffer) {
                let t = at(target.0);
                if state[t] != access || written[t] {
                    rec.transition(image, state[t], access);
                    state[t] = access;
                }
            }
        }
        let mut last = self.last.borrow_mut();
        for (i, t) in self.targets.iter().enumerate() {
            if t.persistent {
                last[i] = state[at(i)];
            }
        }
        Ok(())
    }

    #[allow(clippy::type_complexity)]
    fn rendering(
        &self,
        pass: &PassDecl,
        face: u32,
    ) -> Result<Option<(vk::Extent2D, Vec<ColorAttachment>, Option<DepthAttachment>)>> {
        let mut color = Vec::new();
        let mut depth = None;
        let mut extent = None;
        for w in &pass.writes {
            if !matches!(w.access, Access::ColorAttachmentWrite | Access::DepthAttachmentWrite) {
                continue;
            }
            let image = self.require(w.target)?;
            // A cube attachment renders into the pass's current face.
            let view = match self.faces[w.target.0].get(face as usize) {
                Some(v) => v.raw(),
                None => image.view(),
            };
            match w.access {
                Access::ColorAttachmentWrite => color.push(ColorAttachment { view, clear: w.clear }),
                Access::DepthAttachmentWrite => depth = Some(DepthAttachment { view, clear: w.clear.map(|c| c[0]) }),
                _ => continue,
            }
            let e = image.extent();
            if extent.is_some_and(|x| x != e) {
                return Err(RuntimeError::InvalidDescription {
                    what: "frame graph",
                    reason: format!("pass `{}` renders into attachments of different sizes", pass.name),
                });
            }
            extent = Some(e);
        }
        Ok(extent.map(|e| (e, color, depth)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph() -> (Vec<PassDecl>, Vec<TargetId>) {
        let t: Vec<TargetId> = (0..5).map(TargetId).collect();
        // 0 depth, 1 hdr, 2 blur a, 3 blur b, 4 ldr
        let passes = vec![
            PassDecl::new("unused").color(t[3], Some([0.0; 4])),
            PassDecl::new("resolve").sample(t[1]).sample(t[2]).color(t[4], Some([0.0; 4])),
            PassDecl::new("shadow").depth(t[0], Some(1.0)),
            PassDecl::new("main").sample(t[0]).color(t[1], Some([0.0; 4])),
            PassDecl::new("blur0").sample(t[1]).color(t[2], Some([0.0; 4])),
            PassDecl::new("blur1").sample(t[2]).color(t[3], Some([0.0; 4])),
            PassDecl::new("blur2").sample(t[3]).color(t[2], Some([0.0; 4])),
        ];
        (passes, t)
    }

    #[test]
    fn passes_feeding_the_output_run_in_declaration_order_and_unused_ones_are_culled() {
        let (mut passes, t) = graph();
        // The resolve pass, declared before the passes it reads, would read last frame's targets:
        // in frame order it comes after them.
        let resolve = passes.remove(1);
        passes.push(resolve);
        let plan = plan(&passes, 5, &[(t[4], Access::TransferRead)]).unwrap();
        let names: Vec<&str> = plan.order.iter().map(|p| passes[p.0].name.as_str()).collect();
        assert_eq!(names, ["shadow", "main", "blur0", "blur1", "blur2", "resolve"]);
        assert!(plan.usage[2].contains(vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::COLOR_ATTACHMENT));
        assert!(plan.usage[4].contains(vk::ImageUsageFlags::TRANSFER_SRC));
    }

    #[test]
    fn a_pass_whose_result_is_overwritten_before_it_is_read_is_culled() {
        let (passes, t) = graph();
        // blur1's output (blur b) is never read before the frame ends: only blur a feeds the
        // last pass, and the resolve pass is declared before the blur chain runs.
        let plan = plan(&passes, 5, &[(t[4], Access::TransferRead)]).unwrap();
        let names: Vec<&str> = plan.order.iter().map(|p| passes[p.0].name.as_str()).collect();
        assert_eq!(names, ["resolve"]);
    }

    #[test]
    fn a_target_only_culled_passes_use_is_not_created() {
        let passes = vec![
            PassDecl::new("shadow").depth(TargetId(0), Some(1.0)),
            PassDecl::new("main").color(TargetId(1), Some([0.0; 4])),
        ];
        let plan = plan(&passes, 2, &[(TargetId(1), Access::TransferRead)]).unwrap();
        assert_eq!(plan.order, [PassId(1)]);
        assert!(plan.usage[0].is_empty());
    }

    fn life(first: usize, last: usize, format: vk::Format, width: u32) -> Option<Life> {
        Some(Life { first, last, format, extent: vk::Extent2D { width, height: width } })
    }

    #[test]
    fn targets_whose_uses_do_not_overlap_share_an_image_of_their_format_and_size() {
        let f16 = vk::Format::R16G16B16A16_SFLOAT;
        let lives = [
            life(1, 6, f16, 64),                                  // 0 the scene
            life(2, 3, f16, 64),                                  // 1 a copy of it, read at 3
            life(4, 5, f16, 64),                                  // 2 another copy, after the first is read
            life(6, 8, f16, 64),                                  // 3 the scene's next version, written at 6
            life(7, 9, f16, 64),                                  // 4 the glow's result, after the scene's last use
            life(4, 5, vk::Format::A2B10G10R10_UNORM_PACK32, 64), // 5 another format
            life(4, 5, f16, 32),                                  // 6 another size
            None,                                                 // 7 persistent, an output or a buffer
        ];
        let slots = alias_slots(&lives);
        assert_eq!(slots[0], Some(0), "the scene holds the first slot");
        assert_eq!((slots[1], slots[2], slots[3]), (Some(1), Some(1), Some(1)), "the copies and the next version");
        assert_eq!(slots[4], Some(0), "the glow's result takes the scene's image once it is read");
        assert_eq!((slots[5], slots[6], slots[7]), (None, None, None));
        // No two targets of one slot are ever in use at once.
        for i in 0..lives.len() {
            for j in 0..i {
                if let (Some(a), Some(b), Some(x), Some(y)) = (slots[i], slots[j], lives[i], lives[j]) {
                    assert!(a != b || x.first > y.last || y.first > x.last, "targets {j} and {i} overlap");
                }
            }
        }
    }

    #[test]
    fn an_undeclared_target_is_an_error() {
        let passes = vec![PassDecl::new("main").color(TargetId(7), None)];
        let err = plan(&passes, 1, &[]).err().expect("error");
        assert!(err.to_string().contains("main"), "{err}");
    }
}
