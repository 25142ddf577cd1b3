//! The typed form of a material file, after parsing and validation. Everything here is
//! known to be well formed: axis values are unique, defaults are inside their ranges, every
//! `uses` entry names a module. The spans kept alongside point back into the author's file so
//! later stages (budgets, GLSL errors) can still report at the author's line.

use std::ops::Range;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::diagnostic::SourceFile;

/// What kind of shader program a material is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Domain {
    /// Meshes: vertex + fragment, with the `main`, `depth` and `reflection` passes.
    Surface,
    /// Camera-facing billboards drawn from a particle buffer: vertex + fragment.
    Particle,
    /// A full-screen triangle: vertex + fragment (post-processing).
    Fullscreen,
    /// A compute kernel (simulations).
    Compute,
}

impl Domain {
    pub const ALL: [Domain; 4] = [Domain::Surface, Domain::Particle, Domain::Fullscreen, Domain::Compute];

    pub fn name(self) -> &'static str {
        match self {
            Domain::Surface => "surface",
            Domain::Particle => "particle",
            Domain::Fullscreen => "fullscreen",
            Domain::Compute => "compute",
        }
    }

    pub fn parse(s: &str) -> Option<Domain> {
        Domain::ALL.into_iter().find(|d| d.name() == s)
    }

    /// The passes a material of this domain may take part in.
    pub fn allowed_passes(self) -> &'static [Pass] {
        match self {
            Domain::Surface => &[Pass::Main, Pass::Depth, Pass::Reflection, Pass::Transparent, Pass::Refraction],
            Domain::Particle => &[Pass::Transparent, Pass::Reflection],
            Domain::Fullscreen => &[Pass::Post],
            Domain::Compute => &[Pass::Simulate],
        }
    }

    pub fn stages(self) -> &'static [Stage] {
        match self {
            Domain::Compute => &[Stage::Compute],
            _ => &[Stage::Vertex, Stage::Fragment],
        }
    }
}

/// A pass of the frame graph that a permutation is compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pass {
    /// Opaque geometry into the HDR target (colour + glow in alpha).
    Main,
    /// Depth only: the shadow map and depth pre-pass.
    Depth,
    /// Reflection proxies into the half-size reflection buffer.
    Reflection,
    /// Blended geometry and particles after the opaque pass.
    Transparent,
    /// A full-screen post-processing pass.
    Post,
    /// A compute simulation step.
    Simulate,
    /// Surfaces that show the scene behind them bent (glass, water on glass): drawn over a
    /// copy of the lit scene, which they sample, replacing the colour and glow under them.
    Refraction,
}

impl Pass {
    pub const ALL: [Pass; 7] =
        [Pass::Main, Pass::Depth, Pass::Reflection, Pass::Transparent, Pass::Post, Pass::Simulate, Pass::Refraction];

    pub fn name(self) -> &'static str {
        match self {
            Pass::Main => "main",
            Pass::Depth => "depth",
            Pass::Reflection => "reflection",
            Pass::Transparent => "transparent",
            Pass::Refraction => "refraction",
            Pass::Post => "post",
            Pass::Simulate => "simulate",
        }
    }

    pub fn parse(s: &str) -> Option<Pass> {
        Pass::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// A shader stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    Vertex,
    Fragment,
    Compute,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Vertex => "vertex",
            Stage::Fragment => "fragment",
            Stage::Compute => "compute",
        }
    }

    /// File extension used for generated sources (`glslangValidator` infers the stage from it).
    pub fn extension(self) -> &'static str {
        match self {
            Stage::Vertex => "vert",
            Stage::Fragment => "frag",
            Stage::Compute => "comp",
        }
    }
}

/// One value of a permutation axis.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(untagged)]
pub enum AxisValue {
    Bool(bool),
    Enum(String),
}

impl AxisValue {
    /// The value as written in keys and manifests (`true`, `false`, or the enum name).
    pub fn as_text(&self) -> String {
        match self {
            AxisValue::Bool(b) => b.to_string(),
            AxisValue::Enum(s) => s.clone(),
        }
    }
}

/// A permutation axis declared under `[features]`.
#[derive(Debug, Clone)]
pub struct Axis {
    pub name: String,
    pub values: Vec<AxisValue>,
    /// The passes whose shaders depend on the axis; `None` means every pass. In the other
    /// passes the axis is not part of the permutation: it has no define and no place in the key.
    pub passes: Option<Vec<Pass>>,
    pub span: Range<usize>,
}

impl Axis {
    /// Whether permutations of `pass` vary along this axis.
    pub fn applies_to(&self, pass: Pass) -> bool {
        self.passes.as_ref().is_none_or(|p| p.contains(&pass))
    }

    pub fn is_bool(&self) -> bool {
        matches!(self.values.first(), Some(AxisValue::Bool(_)))
    }

    pub fn index_of(&self, value: &AxisValue) -> Option<usize> {
        self.values.iter().position(|v| v == value)
    }

    /// The GLSL macro for the axis (`SHADOWS`).
    pub fn macro_name(&self) -> String {
        self.name.to_ascii_uppercase()
    }
}

/// A rule under `[[exclude]]`: every combination that matches all its constraints is never
/// built. A constraint lists the values it matches for one axis (or for the pass).
#[derive(Debug, Clone)]
pub struct Exclusion {
    /// The passes the rule applies to; `None` means every pass.
    pub passes: Option<Vec<Pass>>,
    /// `(axis index, indices of matched values)`, sorted by axis index.
    pub constraints: Vec<(usize, Vec<usize>)>,
    pub span: Range<usize>,
}

/// The type of a material parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum ParamType {
    Float,
    Int,
    Bool,
    Vec2,
    Vec3,
    Vec4,
    /// Linear RGBA colour, written as 3 or 4 components.
    Color,
    /// An angle written in degrees, passed to the shader in radians.
    Angle,
    Texture2d,
    TextureCube,
    /// A storage image for compute materials, with its texel format.
    Image2d {
        format: ImageFormat,
    },
    /// A storage buffer for compute materials: a runtime-sized array of `element`, a struct of
    /// an include module the code `uses`.
    Buffer {
        element: String,
    },
}

impl ParamType {
    pub const NAMES: [&'static str; 12] = [
        "float",
        "int",
        "bool",
        "vec2",
        "vec3",
        "vec4",
        "color",
        "angle",
        "texture2d",
        "texture_cube",
        "image2d",
        "buffer",
    ];

    pub fn name(&self) -> &'static str {
        match self {
            ParamType::Float => "float",
            ParamType::Int => "int",
            ParamType::Bool => "bool",
            ParamType::Vec2 => "vec2",
            ParamType::Vec3 => "vec3",
            ParamType::Vec4 => "vec4",
            ParamType::Color => "color",
            ParamType::Angle => "angle",
            ParamType::Texture2d => "texture2d",
            ParamType::TextureCube => "texture_cube",
            ParamType::Image2d { .. } => "image2d",
            ParamType::Buffer { .. } => "buffer",
        }
    }

    /// Number of scalar components of a block member, `None` for resources.
    pub fn components(&self) -> Option<usize> {
        match self {
            ParamType::Float | ParamType::Int | ParamType::Bool | ParamType::Angle => Some(1),
            ParamType::Vec2 => Some(2),
            ParamType::Vec3 => Some(3),
            ParamType::Vec4 | ParamType::Color => Some(4),
            _ => None,
        }
    }

    pub fn is_resource(&self) -> bool {
        self.components().is_none()
    }

    /// The GLSL type of a parameter-block member.
    pub fn glsl_type(&self) -> &'static str {
        match self {
            ParamType::Float | ParamType::Angle => "float",
            ParamType::Int => "int",
            // std140 has no portable bool member; 0 or 1 in a uint.
            ParamType::Bool => "uint",
            ParamType::Vec2 => "vec2",
            ParamType::Vec3 => "vec3",
            ParamType::Vec4 | ParamType::Color => "vec4",
            ParamType::Texture2d => "sampler2D",
            ParamType::TextureCube => "samplerCube",
            ParamType::Image2d { .. } => "image2D",
            ParamType::Buffer { .. } => "buffer",
        }
    }
}

/// Texel formats a compute material may declare for a storage image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    R32f,
    Rg32f,
    Rgba16f,
    Rgba32f,
    Rgba8,
}

impl ImageFormat {
    pub const ALL: [ImageFormat; 5] =
        [ImageFormat::R32f, ImageFormat::Rg32f, ImageFormat::Rgba16f, ImageFormat::Rgba32f, ImageFormat::Rgba8];

    pub fn name(self) -> &'static str {
        match self {
            ImageFormat::R32f => "r32f",
            ImageFormat::Rg32f => "rg32f",
            ImageFormat::Rgba16f => "rgba16f",
            ImageFormat::Rgba32f => "rgba32f",
            ImageFormat::Rgba8 => "rgba8",
        }
    }

    pub fn parse(s: &str) -> Option<ImageFormat> {
        ImageFormat::ALL.into_iter().find(|f| f.name() == s)
    }
}

/// A default value, already converted to the parameter's type.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    Scalars(Vec<f64>),
    /// A texture: a built-in (`black`, `white`, `flat_normal`, `gray`) or a path.
    Texture(String),
    /// Storage images have no default contents.
    None,
}

/// A parameter declared under `[params]`.
#[derive(Debug, Clone)]
pub struct Param {
    pub name: String,
    pub ty: ParamType,
    pub default: ParamValue,
    pub range: Option<(f64, f64)>,
    pub doc: Option<String>,
    pub span: Range<usize>,
}

/// A stage code block (`[vertex]`, `[fragment]`, `[compute]`).
#[derive(Debug, Clone)]
pub struct CodeBlock {
    /// Include modules the code uses, in the order written.
    pub uses: Vec<(String, Range<usize>)>,
    pub code: String,
    /// 1-based line in the material file of the first line of `code`.
    pub code_line: usize,
}

/// Blend state of a material's colour output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Blend {
    Opaque,
    Alpha,
    Additive,
}

impl Blend {
    pub fn parse(s: &str) -> Option<Blend> {
        match s {
            "opaque" => Some(Blend::Opaque),
            "alpha" => Some(Blend::Alpha),
            "additive" => Some(Blend::Additive),
            _ => None,
        }
    }
}

/// A validated material.
#[derive(Debug, Clone)]
pub struct Material {
    pub name: String,
    pub file: Arc<SourceFile>,
    pub domain: Domain,
    pub passes: Vec<Pass>,
    pub passes_span: Range<usize>,
    pub blend: Blend,
    pub description: Option<String>,
    /// The largest number of permutations this material may expand to.
    pub budget: u64,
    pub budget_span: Option<Range<usize>>,
    pub axes: Vec<Axis>,
    pub exclusions: Vec<Exclusion>,
    pub params: Vec<Param>,
    pub vertex: Option<CodeBlock>,
    pub fragment: Option<CodeBlock>,
    pub compute: Option<CodeBlock>,
    /// Workgroup size of a compute material.
    pub local_size: [u32; 3],
}

impl Material {
    /// The names of its texture parameters (2-D and cube), in declaration order.
    pub fn texture_params(&self) -> Vec<String> {
        self.params
            .iter()
            .filter(|p| matches!(p.ty, ParamType::Texture2d | ParamType::TextureCube))
            .map(|p| p.name.clone())
            .collect()
    }

    pub fn axis(&self, name: &str) -> Option<(usize, &Axis)> {
        self.axes.iter().enumerate().find(|(_, a)| a.name == name)
    }

    /// The code blocks, with the stage each feeds.
    pub fn code_blocks(&self) -> impl Iterator<Item = (Stage, &CodeBlock)> {
        [(Stage::Vertex, &self.vertex), (Stage::Fragment, &self.fragment), (Stage::Compute, &self.compute)]
            .into_iter()
            .filter_map(|(s, b)| b.as_ref().map(|b| (s, b)))
    }
}

/// Default permutation budget of one material.
pub const DEFAULT_MATERIAL_BUDGET: u64 = 128;
