//! The report of a render: per-pass GPU time, CPU time per frame and device memory by
//! category, as JSON (`report.json`) and Markdown (`report.md`). Textures are reported twice
//! over: the device memory they hold (in `memory.textures`, with the other sampled images),
//! and, in `textures`, their levels' bytes as uploaded against what the same levels would take
//! as RGBA8, per format, with the block formats the device allowed and what encoding cost.

use std::path::PathBuf;

use downpour_dsl::checks::CheckSummary;

use crate::scene_gpu::TextureStats;
use crate::vulkan::MemoryUsage;

/// GPU time of one pass over the frames rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct PassReport {
    pub name: String,
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

/// One effect of a render: what its passes cost, what it holds on the device, what its named
/// checks found.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectReport {
    pub name: String,
    /// GPU milliseconds of the effect's passes, summed per frame, median over frames (0 when the
    /// device has no timestamps).
    pub gpu_ms_median: f64,
    /// Device bytes of the effect's live targets and buffers.
    pub bytes: u64,
    /// Their names.
    pub resources: Vec<String>,
    pub checks: Vec<CheckSummary>,
}

#[derive(Clone, Debug)]
pub struct RenderReport {
    pub scene: String,
    pub device: String,
    pub driver: String,
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    /// In execution order; empty when the device has no timestamps.
    pub passes: Vec<PassReport>,
    /// Every pass of the frame graph with the number of frames it ran: all of them, but for a
    /// pass that updates on change.
    pub pass_runs: Vec<(String, u32)>,
    /// Wall-clock milliseconds of each frame: uniforms, recording, submission and the wait.
    pub cpu_ms: Vec<f64>,
    pub memory: MemoryUsage,
    pub budget_bytes: u64,
    /// Render targets the frame graph created.
    pub targets: Vec<String>,
    /// Pairs of targets that share one image (their uses do not overlap): the effects' table
    /// counts each, the device memory once.
    pub shared: Vec<(String, String)>,
    /// Device bytes of each effect's render targets, as the frame resolution estimated them
    /// before anything was created (effect name, bytes).
    pub effect_memory: Vec<(String, u64)>,
    pub pipelines: usize,
    /// Whether `spirv-val` checked the pipelines' modules (false: not found, structural checks
    /// alone).
    pub spirv_validated: bool,
    pub validation_messages: usize,
    /// The first few of them, as the layer wrote them.
    pub validation: Vec<String>,
    pub files: Vec<PathBuf>,
    /// Every effect the scene enables, in the frame's order.
    pub effects: Vec<EffectReport>,
    /// The scene's textures: compressed against uncompressed bytes, formats, encode time.
    pub textures: TextureStats,
}

pub(super) fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

impl RenderReport {
    pub fn cpu_ms_median(&self) -> f64 {
        median(&self.cpu_ms)
    }

    /// Every warning of the effects' checks, as `effect: warning`.
    pub fn warnings(&self) -> Vec<String> {
        let unvalidated = (!self.spirv_validated).then(|| {
            "spirv-val was not found (Debian's spirv-tools): the pack's modules had its structural checks alone"
                .to_owned()
        });
        self.effects
            .iter()
            .flat_map(|e| e.checks.iter().flat_map(move |c| c.warnings.iter().map(move |w| format!("{}: {w}", e.name))))
            .chain(unvalidated)
            .collect()
    }

    pub fn gpu_ms_total(&self) -> f64 {
        self.passes.iter().map(|p| p.median_ms).sum()
    }

    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "scene": self.scene,
            "device": self.device,
            "driver": self.driver,
            "width": self.width,
            "height": self.height,
            "frames": self.frames,
            "passes": self.passes.iter().map(|p| serde_json::json!({
                "name": p.name, "median_ms": p.median_ms, "min_ms": p.min_ms, "max_ms": p.max_ms,
            })).collect::<Vec<_>>(),
            "pass_runs": self.pass_runs.iter().map(|(n, r)| (n.clone(), serde_json::json!(r))).collect::<serde_json::Map<_, _>>(),
            "gpu_ms_total": self.gpu_ms_total(),
            "cpu_ms_median": self.cpu_ms_median(),
            "cpu_ms_per_frame": self.cpu_ms,
            "memory": {
                "render_targets": self.memory.render_targets,
                "textures": self.memory.textures,
                "buffers": self.memory.buffers,
                "total": self.memory.total(),
                "budget": self.budget_bytes,
                "within_budget": self.memory.total() <= self.budget_bytes,
            },
            "textures": {
                "compression": self.textures.compression,
                "count": self.textures.textures(),
                "block_compressed": self.textures.block_compressed(),
                "bytes": self.textures.bytes(),
                "rgba8_bytes": self.textures.rgba8_bytes(),
                "encode_ms": self.textures.encode_ms,
                "cache_hits": self.textures.cache_hits,
                "cache_dir": self.textures.cache_dir.as_ref().map(|d| d.display().to_string()),
                "formats": self.textures.formats.iter().map(|f| serde_json::json!({
                    "format": f.format,
                    "block_compressed": f.block_compressed,
                    "count": f.textures,
                    "bytes": f.bytes,
                    "rgba8_bytes": f.rgba8_bytes,
                })).collect::<Vec<_>>(),
            },
            "targets": self.targets,
            "shared_targets": self.shared.iter().map(|(a, b)| [a, b]).collect::<Vec<_>>(),
            "effect_memory": self.effect_memory.iter().map(|(e, b)| serde_json::json!({ "effect": e, "bytes": b })).collect::<Vec<_>>(),
            "pipelines": self.pipelines,
            "spirv_validated": self.spirv_validated,
            "validation_messages": self.validation_messages,
            "effects": self.effects.iter().map(|e| serde_json::json!({
                "name": e.name,
                "gpu_ms_median": e.gpu_ms_median,
                "bytes": e.bytes,
                "resources": e.resources,
                "checks": e.checks.iter().map(|c| serde_json::json!({
                    "check": c.check,
                    "summary": c.text,
                    "figures": c.figures,
                    "warnings": c.warnings,
                })).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        })
    }

    pub fn to_markdown(&self) -> String {
        let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
        let mut s = format!(
            "# Render report: {}\n\n{} ({}) · {}×{} · {} frames · {} pipelines\n\n",
            self.scene, self.device, self.driver, self.width, self.height, self.frames, self.pipelines
        );
        s.push_str("| pass | GPU ms (median) | min | max |\n|---|---:|---:|---:|\n");
        for p in &self.passes {
            s.push_str(&format!("| {} | {:.3} | {:.3} | {:.3} |\n", p.name, p.median_ms, p.min_ms, p.max_ms));
        }
        s.push_str(&format!("| **total** | {:.3} | | |\n\n", self.gpu_ms_total()));
        s.push_str(&format!("CPU per frame (median): {:.3} ms\n\n", self.cpu_ms_median()));
        let fewer: Vec<String> = self
            .pass_runs
            .iter()
            .filter(|(_, r)| *r < self.frames)
            .map(|(n, r)| format!("{n} ({r} of {})", self.frames))
            .collect();
        if !fewer.is_empty() {
            s.push_str(&format!("Drawn only when their view moved: {}.\n\n", fewer.join(", ")));
        }
        if !self.spirv_validated {
            s.push_str("SPIR-V: `spirv-val` was not found; the pack's modules had its structural checks alone.\n\n");
        }
        s.push_str("| memory | MiB |\n|---|---:|\n");
        for (what, bytes) in [
            ("render targets", self.memory.render_targets),
            ("textures", self.memory.textures),
            ("buffers", self.memory.buffers),
            ("total", self.memory.total()),
            ("budget (chapter)", self.budget_bytes),
        ] {
            s.push_str(&format!("| {what} | {:.2} |\n", mib(bytes)));
        }
        s.push_str(&self.textures_markdown());
        s.push_str("\n| effect | GPU ms (median) | MiB | resources |\n|---|---:|---:|---|\n");
        for e in &self.effects {
            s.push_str(&format!(
                "| {} | {:.3} | {:.2} | {} |\n",
                e.name,
                e.gpu_ms_median,
                mib(e.bytes),
                e.resources.join(", ")
            ));
        }
        for e in &self.effects {
            for c in e.checks.iter().filter(|c| !c.text.is_empty()) {
                s.push_str(&format!("\nCheck `{}` of `{}`: {}\n", c.check, e.name, c.text));
                for w in &c.warnings {
                    s.push_str(&format!("\n**Warning** (`{}` of `{}`): {w}\n", c.check, e.name));
                }
            }
        }
        s.push_str(&format!("\nRender targets: {}\n", self.targets.join(", ")));
        if !self.shared.is_empty() {
            let pairs: Vec<String> = self.shared.iter().map(|(a, b)| format!("{b} (in {a}'s image)")).collect();
            s.push_str(&format!(
                "\nSharing an image, their uses apart (the effects' memory counts each, the device's once): {}\n",
                pairs.join(", ")
            ));
        }
        s.push_str(&format!("\nValidation messages: {}\n", self.validation_messages));
        s
    }

    /// The texture table: compressed against uncompressed texture memory, per format.
    fn textures_markdown(&self) -> String {
        let t = &self.textures;
        let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
        let mut s = format!(
            "\nTextures: {} ({} block-compressed; block formats: {}), {:.2} MiB as uploaded against {:.2} MiB \
             as RGBA8; encoding {:.1} ms, {} from the cache{}\n\n",
            t.textures(),
            t.block_compressed(),
            t.compression,
            mib(t.bytes()),
            mib(t.rgba8_bytes()),
            t.encode_ms,
            t.cache_hits,
            t.cache_dir
                .as_ref()
                .map_or_else(|| " (none: encoded in memory)".to_owned(), |d| format!(" `{}`", d.display())),
        );
        s.push_str("| texture format | textures | MiB | MiB as RGBA8 |\n|---|---:|---:|---:|\n");
        for f in &t.formats {
            s.push_str(&format!(
                "| {} | {} | {:.3} | {:.3} |\n",
                f.format,
                f.textures,
                mib(f.bytes),
                mib(f.rgba8_bytes)
            ));
        }
        s
    }
}
