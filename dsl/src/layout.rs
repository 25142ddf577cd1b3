//! Resource layout and reflection: where each material parameter lives in the std140 parameter
//! block, which descriptor bindings a permutation uses (set 0 frame globals, set 1 material,
//! set 2 per draw), push constants and vertex inputs. The code generator writes GLSL from these
//! descriptions and the pack stores them, so the runtime builds descriptor set layouts and
//! fills parameter blocks from exactly what the shader was compiled against.

use serde::{Deserialize, Serialize};

use crate::material::{Domain, Material, ParamType, ParamValue, Pass, Stage};

/// Kind of a descriptor binding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BindingKind {
    UniformBuffer,
    CombinedImageSampler,
    /// A depth texture sampled with a comparison sampler (shadow maps).
    ShadowSampler,
    StorageImage,
    StorageBuffer,
}

/// One descriptor binding of a permutation.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct BindingDesc {
    pub set: u32,
    pub binding: u32,
    pub name: String,
    pub kind: BindingKind,
    /// `2d`, `cube`, or the storage image format; a storage buffer parameter's element struct;
    /// empty for other buffers.
    pub dimension: String,
    /// The built-in or path bound by default (material textures only).
    pub default: Option<String>,
}

/// A member of the material parameter block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockMember {
    pub name: String,
    /// The GLSL type in the block (`float`, `vec4`, `uint` for bools, ...).
    pub glsl_type: String,
    /// The material-language type (`color`, `angle`, ...).
    pub param_type: String,
    pub offset: u32,
    pub size: u32,
    /// Default value as the shader sees it (angles in radians, bools 0/1).
    pub default: Vec<f64>,
    pub range: Option<(f64, f64)>,
}

/// The std140 parameter block at set 1, binding 0.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParamBlock {
    pub size: u32,
    pub members: Vec<BlockMember>,
}

/// A push-constant range.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PushConstants {
    pub size: u32,
    pub stages: Vec<Stage>,
}

/// How a vertex attribute is stored in the vertex buffer; the shader reads it as floats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum VertexFormat {
    /// Four 16-bit UNORM values (8 bytes).
    Unorm16x4,
    /// Two 16-bit UNORM values (4 bytes).
    Unorm16x2,
    /// Three 10-bit UNORM values and a 2-bit one (`A2B10G10R10`, 4 bytes).
    Unorm10x3x2,
}

/// A vertex attribute.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct VertexInput {
    pub location: u32,
    pub name: String,
    /// Number of float components the shader reads.
    pub components: u32,
    pub format: VertexFormat,
    /// Bytes from the start of the vertex.
    pub offset: u32,
}

/// The surface domain's packed vertex (the chapter's vertex compression, section 3.2): the
/// position in 16-bit UNORM within the mesh's bounds, the normal and the tangent in 10-10-10-2
/// UNORM (the tangent's handedness in its 2 bits), one uv, the lightmap layout, in 16-bit UNORM
/// within the mesh's uv bounds. The draw data's `position_lo`, `position_size` and `uv_bounds`
/// undo the scaling; uv0 is the uv times `position_size.w`, the mesh's metres per uv.
pub const SURFACE_VERTEX: [(&str, u32, VertexFormat, u32); 4] = [
    ("position", 4, VertexFormat::Unorm16x4, 0),
    ("normal", 4, VertexFormat::Unorm10x3x2, 8),
    ("uv", 2, VertexFormat::Unorm16x2, 12),
    ("tangent", 4, VertexFormat::Unorm10x3x2, 16),
];
/// Bytes per packed surface vertex (56 as floats).
pub const SURFACE_VERTEX_STRIDE: u32 = 20;

/// Everything a pipeline needs to know about a permutation's interface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reflection {
    pub bindings: Vec<BindingDesc>,
    pub push_constants: Option<PushConstants>,
    pub params: ParamBlock,
    pub vertex_inputs: Vec<VertexInput>,
    /// Colour attachments written by the fragment stage.
    pub color_outputs: u32,
    /// Compute workgroup size.
    pub local_size: Option<[u32; 3]>,
}

fn std140_align_size(ty: &ParamType) -> (u32, u32) {
    match ty.components() {
        Some(1) => (4, 4),
        Some(2) => (8, 8),
        Some(3) => (16, 12),
        _ => (16, 16),
    }
}

/// The std140 layout of a material's non-resource parameters, in declaration order.
pub fn param_block(material: &Material) -> ParamBlock {
    let mut offset = 0u32;
    let mut members = Vec::new();
    for p in material.params.iter().filter(|p| !p.ty.is_resource()) {
        let (align, size) = std140_align_size(&p.ty);
        offset = offset.div_ceil(align) * align;
        let mut default = match &p.default {
            ParamValue::Scalars(v) => v.clone(),
            _ => Vec::new(),
        };
        if p.ty == ParamType::Angle {
            default = default.iter().map(|d| d.to_radians()).collect();
        }
        members.push(BlockMember {
            name: p.name.clone(),
            glsl_type: p.ty.glsl_type().into(),
            param_type: p.ty.name().into(),
            offset,
            size,
            default,
            range: p.range,
        });
        offset += size;
    }
    ParamBlock { size: offset.div_ceil(16) * 16, members }
}

/// Frame globals (set 0, binding 0). Offsets are documented in the book; the runtime writes
/// this block from its own struct with the same std140 layout.
pub const FRAME_GLOBALS_SIZE: u32 = 6 * 64 + 17 * 16 + 8 * 32;
/// Per-draw data (set 2, binding 0).
pub const DRAW_DATA_SIZE: u32 = 2 * 64 + 7 * 16;
/// Push constants of compute materials.
pub const DISPATCH_SIZE: u32 = 32;

/// The reflection of one material in one pass.
pub fn reflect(material: &Material, pass: Pass) -> Reflection {
    let mut bindings = vec![BindingDesc {
        set: 0,
        binding: 0,
        name: "FrameGlobals".into(),
        kind: BindingKind::UniformBuffer,
        dimension: String::new(),
        default: None,
    }];
    let sampled = |set, binding, name: &str, kind, dim: &str| BindingDesc {
        set,
        binding,
        name: name.into(),
        kind,
        dimension: dim.into(),
        default: None,
    };
    let geometry = matches!(material.domain, Domain::Surface | Domain::Particle);
    if geometry {
        bindings.push(sampled(0, 1, "shadow_map", BindingKind::ShadowSampler, "2d"));
        bindings.push(sampled(0, 2, "shadow_rotation", BindingKind::CombinedImageSampler, "2d"));
    }
    let block = param_block(material);
    if !block.members.is_empty() {
        bindings.push(sampled(1, 0, "MaterialParams", BindingKind::UniformBuffer, ""));
    }
    for (i, p) in material.params.iter().filter(|p| p.ty.is_resource()).enumerate() {
        let (kind, dim) = match &p.ty {
            ParamType::Texture2d => (BindingKind::CombinedImageSampler, "2d".to_string()),
            ParamType::TextureCube => (BindingKind::CombinedImageSampler, "cube".to_string()),
            ParamType::Image2d { format } => (BindingKind::StorageImage, format.name().to_string()),
            ParamType::Buffer { element } => (BindingKind::StorageBuffer, element.clone()),
            _ => unreachable!("only resources are bound"),
        };
        let default = match &p.default {
            ParamValue::Texture(t) => Some(t.clone()),
            _ => None,
        };
        bindings.push(BindingDesc {
            set: 1,
            binding: 1 + i as u32,
            name: p.name.clone(),
            kind,
            dimension: dim,
            default,
        });
    }
    match material.domain {
        Domain::Surface => {
            bindings.push(sampled(2, 0, "DrawData", BindingKind::UniformBuffer, ""));
            bindings.push(sampled(2, 1, "lightmap", BindingKind::CombinedImageSampler, "2d"));
            bindings.push(sampled(2, 2, "lightning_lightmap", BindingKind::CombinedImageSampler, "2d"));
        }
        Domain::Particle => {
            bindings.push(sampled(2, 0, "DrawData", BindingKind::UniformBuffer, ""));
            bindings.push(sampled(2, 1, "Particles", BindingKind::StorageBuffer, ""));
        }
        _ => {}
    }
    let vertex_inputs = if material.domain == Domain::Surface {
        SURFACE_VERTEX
            .iter()
            .enumerate()
            .map(|(i, &(n, components, format, offset))| VertexInput {
                location: i as u32,
                name: n.into(),
                components,
                format,
                offset,
            })
            .collect()
    } else {
        Vec::new()
    };
    let color_outputs = match (material.domain, pass) {
        (Domain::Compute, _) | (_, Pass::Depth) => 0,
        _ => 1,
    };
    Reflection {
        bindings,
        push_constants: (material.domain == Domain::Compute)
            .then(|| PushConstants { size: DISPATCH_SIZE, stages: vec![Stage::Compute] }),
        params: block,
        vertex_inputs,
        color_outputs,
        local_size: (material.domain == Domain::Compute).then_some(material.local_size),
    }
}
