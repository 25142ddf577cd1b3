//! The typed form of an effect file (`materials/<family>/<name>.effect.toml`), after parsing
//! and validation: what an effect adds to a frame, as data.
//!
//! An effect declares its artist parameters (typed, ranged, documented; a scene overrides and
//! keyframes them), the render targets and storage buffers it owns, and its passes, each of
//! one generic [`PassKind`] the runtime provides: `scene` (the objects' permutations of one
//! material pass from one view), `fullscreen` (one material over its inputs), `compute` (one
//! kernel dispatched over a size) and `copy`. Passes name the resources they read and write;
//! [`crate::frame`] turns the effects a scene enables into one ordered, culled frame graph.
//! Nothing here knows about Vulkan: formats and sizes are described, not created.

use std::ops::Range;
use std::sync::Arc;

use crate::diagnostic::SourceFile;

/// When in the frame an effect's passes are declared, before the data orders them: a pass
/// that loads a target another effect writes (the glow adding onto the HDR scene) sees the
/// writes of every earlier stage. Within a stage, the scene's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EffectStage {
    /// GPU simulations whose results the scene samples (ripples, particles, droplets).
    Simulation,
    /// Passes that draw scene objects: shadow maps, reflections, the main HDR pass.
    Scene,
    /// Post-processing on the HDR scene (glow, composite rain, custom effects).
    Post,
    /// Into the display format: tone mapping and what follows it (vignette, grain).
    Display,
}

impl EffectStage {
    pub const ALL: [EffectStage; 4] = [Self::Simulation, Self::Scene, Self::Post, Self::Display];

    pub fn name(self) -> &'static str {
        match self {
            Self::Simulation => "simulation",
            Self::Scene => "scene",
            Self::Post => "post",
            Self::Display => "display",
        }
    }
}

/// The type of an artist parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EffectParamType {
    Float,
    Int,
    Bool,
    Vec2,
    Vec3,
    Vec4,
    /// Linear RGB, three numbers.
    Color,
}

impl EffectParamType {
    pub const ALL: [EffectParamType; 7] =
        [Self::Float, Self::Int, Self::Bool, Self::Vec2, Self::Vec3, Self::Vec4, Self::Color];

    pub fn name(self) -> &'static str {
        match self {
            Self::Float => "float",
            Self::Int => "int",
            Self::Bool => "bool",
            Self::Vec2 => "vec2",
            Self::Vec3 => "vec3",
            Self::Vec4 => "vec4",
            Self::Color => "color",
        }
    }

    /// How many numbers a value holds.
    pub fn components(self) -> usize {
        match self {
            Self::Float | Self::Int | Self::Bool => 1,
            Self::Vec2 => 2,
            Self::Vec3 | Self::Color => 3,
            Self::Vec4 => 4,
        }
    }

    /// Whether keyframes can interpolate it (an int or a bool steps instead).
    pub fn interpolates(self) -> bool {
        !matches!(self, Self::Int | Self::Bool)
    }
}

/// An artist parameter of an effect.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectParam {
    pub name: String,
    pub ty: EffectParamType,
    /// `ty.components()` numbers (a bool is 0 or 1).
    pub default: Vec<f64>,
    /// Inclusive bounds of every component.
    pub range: Option<(f64, f64)>,
    pub doc: Option<String>,
    pub span: Range<usize>,
}

/// The pixel format of a render target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TargetFormat {
    /// 10-10-10-2 unsigned normalised: the chapter's HDR target (radiance / range, glow in alpha).
    Rgb10a2,
    Rgba8,
    /// 8-bit sRGB: the display.
    Rgba8Srgb,
    Rgba16f,
    R32f,
    Rg32f,
    Rgba32f,
    /// 16-bit depth: the shadow map.
    D16,
    D32f,
}

impl TargetFormat {
    pub const ALL: [TargetFormat; 9] = [
        Self::Rgb10a2,
        Self::Rgba8,
        Self::Rgba8Srgb,
        Self::Rgba16f,
        Self::R32f,
        Self::Rg32f,
        Self::Rgba32f,
        Self::D16,
        Self::D32f,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Rgb10a2 => "rgb10a2",
            Self::Rgba8 => "rgba8",
            Self::Rgba8Srgb => "rgba8_srgb",
            Self::Rgba16f => "rgba16f",
            Self::R32f => "r32f",
            Self::Rg32f => "rg32f",
            Self::Rgba32f => "rgba32f",
            Self::D16 => "d16",
            Self::D32f => "d32f",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }

    pub fn bytes_per_texel(self) -> u64 {
        match self {
            Self::D16 => 2,
            Self::Rgb10a2 | Self::Rgba8 | Self::Rgba8Srgb | Self::R32f | Self::D32f => 4,
            Self::Rgba16f | Self::Rg32f => 8,
            Self::Rgba32f => 16,
        }
    }

    pub fn is_depth(self) -> bool {
        matches!(self, Self::D16 | Self::D32f)
    }
}

/// The size of a render target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TargetSize {
    /// The frame's output size.
    Output,
    /// The output size divided by this in each dimension (at least one texel).
    Divided(u32),
    Fixed(u32, u32),
}

impl TargetSize {
    pub fn extent(self, output: [u32; 2]) -> [u32; 2] {
        match self {
            Self::Output => output,
            Self::Divided(d) => [(output[0] / d.max(1)).max(1), (output[1] / d.max(1)).max(1)],
            Self::Fixed(w, h) => [w, h],
        }
    }

    pub fn describe(self) -> String {
        match self {
            Self::Output => "output".to_owned(),
            Self::Divided(2) => "half".to_owned(),
            Self::Divided(4) => "quarter".to_owned(),
            Self::Divided(d) => format!("output / {d}"),
            Self::Fixed(w, h) => format!("{w}x{h}"),
        }
    }
}

/// What a pass that samples a target gets when the pass writing it does not run (its effect
/// parameter turns it off): black, or white (for a depth map: the far plane, so nothing is
/// shadowed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fallback {
    Black,
    White,
}

/// A render target an effect owns.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetDecl {
    pub name: String,
    pub format: TargetFormat,
    pub size: TargetSize,
    pub mips: u32,
    /// Array layers; a cube map has six.
    pub layers: u32,
    pub cube: bool,
    /// Kept across frames (zero when created; its first use in a frame sees last frame's).
    pub persistent: bool,
    /// A ping-pong pair: a compute pass that writes it writes the other image, which is then
    /// the current one (each repetition of the pass swaps them). Only compute passes bind it.
    pub history: bool,
    /// Sampled with wrapping coordinates (`address = "repeat"`, a tiling map) instead of
    /// clamped ones.
    pub repeat: bool,
    /// `size = "param"`: a square of an `int` parameter's texels, set when the frame is resolved.
    pub size_param: Option<String>,
    /// The frame's result: read back (and written as PNG) after the last pass.
    pub output: bool,
    pub fallback: Fallback,
    pub span: Range<usize>,
}

impl TargetDecl {
    /// Device bytes at output size `output`, every mip and layer.
    pub fn bytes(&self, output: [u32; 2]) -> u64 {
        let [w, h] = self.size.extent(output);
        let mut total = 0;
        let (mut w, mut h) = (u64::from(w), u64::from(h));
        for _ in 0..self.mips {
            total += w * h * self.format.bytes_per_texel();
            w = (w / 2).max(1);
            h = (h / 2).max(1);
        }
        let copies = if self.history { 2 } else { 1 };
        total * u64::from(self.layers) * copies
    }
}

/// How many elements a storage buffer holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Count {
    Fixed(u64),
    /// An `int` parameter of the effect.
    Param(String),
    /// The product of numbers and `int` parameters: a lattice of `[columns, rows]` cells.
    Product(Vec<Count>),
}

impl Count {
    /// The elements with `value` giving an `int` parameter's value (0 when it has none).
    pub fn with(&self, value: &impl Fn(&str) -> Option<f64>) -> u64 {
        match self {
            Count::Fixed(n) => *n,
            Count::Param(p) => value(p).map_or(0, |v| v.max(0.0) as u64),
            Count::Product(factors) => factors.iter().fold(1u64, |n, f| n.saturating_mul(f.with(value))),
        }
    }

    /// The parameters it names.
    pub fn params(&self) -> Vec<&str> {
        match self {
            Count::Fixed(_) => Vec::new(),
            Count::Param(p) => vec![p.as_str()],
            Count::Product(factors) => factors.iter().flat_map(Count::params).collect(),
        }
    }
}

/// A storage buffer an effect owns.
#[derive(Debug, Clone, PartialEq)]
pub struct BufferDecl {
    pub name: String,
    /// A struct of the include library.
    pub element: String,
    pub count: Count,
    pub persistent: bool,
    pub history: bool,
    /// Bytes from one element to the next (std430), set by [`Effect::link_elements`] from the
    /// include library's struct; 0 before.
    pub stride: u64,
    pub element_span: Range<usize>,
    pub span: Range<usize>,
}

impl BufferDecl {
    /// The number of elements with the effect's parameter `values`.
    pub fn elements(&self, effect: &Effect, values: &[Vec<f64>]) -> u64 {
        self.count.with(&|p: &str| {
            effect.params.iter().position(|x| x.name == p).and_then(|i| values.get(i)).and_then(|v| v.first().copied())
        })
    }
}

/// The view a `scene` pass draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum View {
    /// The scene's camera path.
    Camera,
    /// The scene's one shadow-casting light (a spot light's frustum, or an orthographic box
    /// around the scene for a directional light).
    ShadowLight,
    /// Straight down, orthographic over the scene's bounds in x and z: what is above each
    /// point of the ground (rain occlusion, overhead lightmaps).
    Overhead,
    /// The camera's view, with the pass's `args = [plane, stretch, distance]` as
    /// `frame.reflection`: a material's `reflection` pass mirrors its geometry about the
    /// horizontal plane at that height and stretches it vertically, in full from `distance`
    /// metres from the eye on (everywhere when it is 0 or not given): the streaky reflections of
    /// a wet street.
    Reflection,
    /// The six 90° faces of a cube from the point `args = [x, y, z]`, each into its layer of
    /// the cube targets the pass writes (an environment map).
    Cube,
}

impl View {
    pub const ALL: [View; 5] = [View::Camera, View::ShadowLight, View::Overhead, View::Reflection, View::Cube];

    pub fn name(self) -> &'static str {
        match self {
            Self::Camera => "camera",
            Self::ShadowLight => "shadow_light",
            Self::Overhead => "overhead",
            Self::Reflection => "reflection",
            Self::Cube => "cube",
        }
    }
}

/// A dispatch size or draw count: a number, or an `int` parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Size {
    Fixed(u32),
    Param(String),
    /// The size of a target, in texels.
    Resource(String),
}

/// The generic kinds of pass the runtime provides.
#[derive(Debug, Clone, PartialEq)]
pub enum PassKind {
    /// Draws every scene object that takes part in `material_pass` with its permutation there.
    Scene { material_pass: String, view: View },
    /// One fullscreen material into one colour target.
    Fullscreen { material: String },
    /// One compute material, dispatched over `threads` invocations (x, y).
    Compute { material: String, threads: [Size; 2] },
    /// Six vertices per element of `buffer` (a camera-facing quad each), drawn with a
    /// particle material's `transparent` pass.
    Particles { material: String, buffer: String },
    /// A copy of one target into another of the same format and size.
    Copy,
}

impl PassKind {
    pub const NAMES: [&'static str; 5] = ["scene", "fullscreen", "compute", "particles", "copy"];

    pub fn name(&self) -> &'static str {
        match self {
            Self::Scene { .. } => "scene",
            Self::Fullscreen { .. } => "fullscreen",
            Self::Compute { .. } => "compute",
            Self::Particles { .. } => "particles",
            Self::Copy => "copy",
        }
    }

    pub fn material(&self) -> Option<&str> {
        match self {
            Self::Fullscreen { material } | Self::Compute { material, .. } | Self::Particles { material, .. } => {
                Some(material)
            }
            _ => None,
        }
    }
}

/// A material parameter a pass sets: a constant, or an artist parameter of the effect.
#[derive(Debug, Clone, PartialEq)]
pub enum PassParam {
    Const(Vec<f64>),
    Param(String),
}

/// One resource a pass reads or writes, with the span of its name.
#[derive(Debug, Clone, PartialEq)]
pub struct ResourceUse {
    pub resource: String,
    /// For reads: the material binding it feeds (the resource's own name unless `inputs` maps
    /// it). For writes: unused.
    pub binding: String,
    /// For writes: the value the target is cleared to first (depth uses the first number);
    /// `None` loads what is there.
    pub clear: Option<[f32; 4]>,
    pub span: Range<usize>,
}

/// A pass's `when`: a `bool` parameter (`when = "shadows"`), or an `int` parameter compared
/// with a whole number (`when = "passes >= 4"`, with `==`, `!=`, `<`, `<=`, `>` or `>=`), so
/// that one parameter can pick how many of a chain of passes run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PassCondition<'a> {
    pub param: &'a str,
    /// `None` for a `bool` parameter.
    pub compare: Option<(Comparison, i64)>,
}

/// The comparisons a pass's `when` may make.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comparison {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

impl<'a> PassCondition<'a> {
    /// Reads `text`; `Err` says what is wrong with it.
    pub fn parse(text: &'a str) -> Result<Self, String> {
        const OPS: [(&str, Comparison); 6] = [
            ("==", Comparison::Eq),
            ("!=", Comparison::Ne),
            ("<=", Comparison::Le),
            (">=", Comparison::Ge),
            ("<", Comparison::Lt),
            (">", Comparison::Gt),
        ];
        let Some((at, op, cmp)) = OPS.iter().find_map(|(op, c)| text.find(op).map(|at| (at, *op, *c))) else {
            return Ok(Self { param: text.trim(), compare: None });
        };
        let param = text[..at].trim();
        let rhs = text[at + op.len()..].trim();
        if param.is_empty() {
            return Err(format!("`{text}` compares nothing: write `PARAMETER {op} NUMBER`"));
        }
        let value =
            rhs.parse::<i64>().map_err(|_| format!("`{rhs}` is not a whole number to compare `{param}` with"))?;
        Ok(Self { param, compare: Some((cmp, value)) })
    }

    /// Whether the condition holds for the parameter's value `v` (a bool is true when not 0).
    pub fn holds(&self, v: f64) -> bool {
        let Some((cmp, n)) = self.compare else { return v != 0.0 };
        let (v, n) = (v.round() as i64, n);
        match cmp {
            Comparison::Eq => v == n,
            Comparison::Ne => v != n,
            Comparison::Lt => v < n,
            Comparison::Le => v <= n,
            Comparison::Gt => v > n,
            Comparison::Ge => v >= n,
        }
    }
}

/// A pass of an effect.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectPass {
    pub name: String,
    pub kind: PassKind,
    /// The pass runs only while this holds ([`PassCondition`]: a `bool` parameter, or an `int`
    /// one compared with a number), as written.
    pub when: Option<String>,
    pub reads: Vec<ResourceUse>,
    pub writes: Vec<ResourceUse>,
    pub params: Vec<(String, PassParam, Range<usize>)>,
    /// Compute passes: dispatches per frame (or per round of its loop), from a number or an
    /// `int` parameter; 1 when not given.
    pub repeat: Option<Size>,
    /// Compute passes: an `int` parameter; consecutive passes naming the same one run, in order,
    /// that many rounds a frame (the substeps of a simulation).
    pub rounds: Option<String>,
    /// Compute passes: `dispatch.args`, up to four numbers or parameters; `(seconds, dt, 0, 0)`
    /// when not given.
    pub args: Vec<PassParam>,
    /// Compute passes: history targets whose pair swaps after each dispatch (what the pass
    /// wrote into the other image becomes the current one).
    pub swap: Vec<String>,
    /// Resources a pass reads when an enabled effect declares them; otherwise the material's
    /// default binds (the ripple normals, when the scene runs no ripples).
    pub optional: Vec<String>,
    /// Axis values of the pass's material (fullscreen, compute, particles): `(axis, value,
    /// span)`; an axis not named takes its first value.
    pub features: Vec<(String, String, Range<usize>)>,
    /// When the pass draws: every frame, or (`update = "on_change"`, a cube view's pass) on the
    /// first frame and then only on frames where its `args`, the cube's centre, differ from the
    /// frame before; its targets keep what it drew meanwhile.
    pub update: Update,
    pub span: Range<usize>,
}

/// When a pass draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Update {
    #[default]
    EveryFrame,
    OnChange,
}

impl Update {
    pub const NAMES: [&'static str; 2] = ["every_frame", "on_change"];

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "every_frame" => Some(Self::EveryFrame),
            "on_change" => Some(Self::OnChange),
            _ => None,
        }
    }
}

impl EffectPass {
    /// The parameter its `when` reads.
    pub fn when_param(&self) -> Option<&str> {
        self.when.as_deref().map(|w| PassCondition::parse(w).map_or(w, |c| c.param))
    }
}

/// A parsed, validated effect file.
#[derive(Debug, Clone)]
pub struct Effect {
    pub name: String,
    pub file: Arc<SourceFile>,
    pub description: Option<String>,
    pub stage: EffectStage,
    /// Named checks the runtime runs before the first frame (`wave_equation`).
    pub checks: Vec<String>,
    pub params: Vec<EffectParam>,
    pub targets: Vec<TargetDecl>,
    pub buffers: Vec<BufferDecl>,
    pub passes: Vec<EffectPass>,
}

impl Effect {
    pub fn param(&self, name: &str) -> Option<&EffectParam> {
        self.params.iter().find(|p| p.name == name)
    }

    pub fn target(&self, name: &str) -> Option<&TargetDecl> {
        self.targets.iter().find(|t| t.name == name)
    }

    pub fn buffer(&self, name: &str) -> Option<&BufferDecl> {
        self.buffers.iter().find(|b| b.name == name)
    }

    /// Sets each buffer's stride from its element struct (`stride_of` gives a struct's std430
    /// stride); an element that is no struct is an error at its name.
    pub fn link_elements(&mut self, stride_of: &dyn Fn(&str) -> Option<u64>, known: &[&str]) -> crate::Diagnostics {
        let mut diags = crate::Diagnostics::default();
        for b in &mut self.buffers {
            match stride_of(&b.element) {
                Some(stride) if stride > 0 => b.stride = stride,
                _ => {
                    let hint = match crate::parse::closest(&b.element, known) {
                        Some(best) => format!("did you mean `{best}`?"),
                        None if known.is_empty() => "the include library declares no struct".to_owned(),
                        None => format!("the include library's structs: {}", known.join(", ")),
                    };
                    diags.push(
                        crate::Diagnostic::at(
                            &self.file,
                            b.element_span.clone(),
                            format!("buffer `{}`: `{}` is not a struct of the include library", b.name, b.element),
                        )
                        .with_label("no such struct")
                        .with_hint(hint),
                    );
                }
            }
        }
        diags
    }

    /// Every material a pass of this effect binds.
    pub fn materials(&self) -> impl Iterator<Item = &str> {
        self.passes.iter().filter_map(|p| p.kind.material())
    }
}

/// The named checks the runtime knows.
pub const KNOWN_CHECKS: &[&str] = &["wave_equation", "reflectors"];
