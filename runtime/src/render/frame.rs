//! One frame: the frame globals for the frame's time (camera path, lightning timeline), the
//! frame graph recorded with GPU timestamps around every pass, and the display target read
//! back as opaque RGBA8.

use super::setup::{pass_args, Renderer};
use super::RenderError;
use crate::frame_data::{self, FrameInputs, View, SHADOW_MAP_SIZE};
use crate::math::Vec3;
use crate::passes::{record_work, Clock, Recording};
use crate::vulkan::{Access, PassTiming, Rgba8Image};

impl Renderer<'_> {
    /// Renders frame `index` and returns its pixels and pass timings.
    pub(super) fn frame(&mut self, index: u32) -> Result<(Rgba8Image, Vec<PassTiming>), RenderError> {
        let scene = self.scene;
        let rate = if scene.rate > 0.0 { scene.rate } else { 24.0 };
        let time = index as f32 / rate;
        let aspect = self.extent.width as f32 / self.extent.height as f32;
        let camera = View::of_camera(&scene.camera, time, aspect);
        let shadow = frame_data::shadow_view(scene, self.bounds);
        let inputs = FrameInputs {
            scene,
            time,
            dt: 1.0 / rate,
            frame_index: index,
            viewport: [self.extent.width, self.extent.height],
            camera,
            shadow,
            overhead: frame_data::overhead_view(self.bounds),
            reflection: [0.0, 1.0, 0.0],
        };
        self.camera_globals.write(0, &frame_data::frame_globals(&inputs, &camera))?;
        if let Some(shadow) = &shadow {
            let inputs = FrameInputs { viewport: [SHADOW_MAP_SIZE, SHADOW_MAP_SIZE], ..inputs };
            self.shadow_globals.write(0, &frame_data::frame_globals(&inputs, shadow))?;
        }
        // Cubes whose centre has not moved since they were last drawn are not drawn again.
        let mut skipped = Vec::new();
        for cube in &mut self.cube_globals {
            let args = pass_args(&self.frame, cube.pass, time);
            let centre = [0, 1, 2].map(|c| args.get(c).copied().unwrap_or(0.0) as f32);
            if cube.on_change && cube.drawn_at == Some(centre) {
                skipped.push(cube.graph);
                continue;
            }
            cube.drawn_at = Some(centre);
            let inputs = FrameInputs { viewport: [cube.size, cube.size], ..inputs };
            let origin = Vec3::new(centre[0], centre[1], centre[2]);
            for (face, buffer) in cube.buffers.iter_mut().enumerate() {
                let view = frame_data::cube_face_view(origin, face as u32, scene.camera.near, scene.camera.far);
                buffer.write(0, &frame_data::frame_globals(&inputs, &view))?;
            }
        }
        for (id, _, runs) in &mut self.pass_runs {
            *runs += u32::from(!skipped.contains(id));
        }
        for (buffer, reflection) in &mut self.reflection_globals {
            let inputs = FrameInputs { reflection: *reflection, ..inputs };
            buffer.write(0, &frame_data::frame_globals(&inputs, &camera))?;
        }
        if let Some(size) = self.overhead_size {
            let inputs = FrameInputs { viewport: size, ..inputs };
            self.overhead_globals.write(0, &frame_data::frame_globals(&inputs, &inputs.overhead))?;
        }
        self.update_params(time)?;
        let mut timer = self.timer.take();
        let display = self.graph.require(self.display)?;
        let this = &*self;
        let recorded = self.device.submit_and_wait("frame", |rec| {
            let recording = Recording {
                library: &this.library,
                graph: &this.graph,
                pairs: &this.pairs,
                clock: Clock { frame_index: index, time, dt: 1.0 / rate },
                face: 0,
                round: 0,
            };
            let mesh = |m: usize| this.meshes.get(m).map(|mesh| &mesh.buffer);
            this.graph.execute(
                rec,
                timer.as_mut(),
                |pass| skipped.contains(&pass),
                |pass, face, rec| {
                    let work = this.work.get(&pass).map_or(&[][..], Vec::as_slice);
                    record_work(rec, &Recording { face, ..recording }, work, &mesh)
                },
            )?;
            rec.copy_image_to_buffer(display, &this.readback);
            if !this.captures.is_empty() {
                // Whatever wrote them (a compute pass) or drew from them, before the copies.
                rec.memory_barrier(Access::ComputeShaderWrite, Access::TransferRead);
                rec.memory_barrier(Access::VertexShaderRead, Access::TransferRead);
                // Setup checked that each is a buffer of the graph.
                for (_, id, readback) in &this.captures {
                    if let Some(buffer) = this.graph.buffer(*id) {
                        rec.copy_buffer(buffer, readback);
                    }
                }
            }
            rec.memory_barrier(Access::TransferWrite, Access::HostRead);
            Ok(())
        });
        let timings = match (&recorded, &timer) {
            (Ok(()), Some(t)) => t.read()?,
            _ => Vec::new(),
        };
        self.timer = timer;
        recorded?;
        self.device.next_frame()?;
        let mut pixels = self.readback.mapped()?.to_vec();
        // The display target's alpha is whatever the last pass left there; the picture is opaque.
        for texel in pixels.chunks_exact_mut(4) {
            texel[3] = u8::MAX;
        }
        let pixels = Rgba8Image { width: self.extent.width, height: self.extent.height, pixels };
        Ok((pixels, timings))
    }
}
