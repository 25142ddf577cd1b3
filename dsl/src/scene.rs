//! Scene files (`scenes/<name>/scene.toml`): what a render shows. A scene names its camera
//! path, its objects (mesh, transform, material, the axis values each uses, parameter
//! overrides, lightmaps), its lights (one shadow-casting light, point and spot lights), the
//! lightning timeline of the chapter's two lightning channels, fog and tone-map settings, the
//! effects it enables, and its resolution, frame count and rate.
//!
//! This module holds the validated form. Paths are resolved against the scene file's folder;
//! spans point back into the scene file so the runtime can report problems (a permutation
//! missing from a pack, a missing mesh) at the author's line.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::Arc;

use crate::diagnostic::SourceFile;

/// A keyframe of the camera path. Position and target are interpolated linearly (Catmull–Rom
/// where there are four keys or more) in time.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraKey {
    pub time: f32,
    pub position: [f32; 3],
    pub target: [f32; 3],
}

/// A named frame of the scene, after a figure of the chapter it should match: `render --shot
/// NAME` renders the scene up to the shot's frame (the simulations run from the start, as in
/// any render) and writes that frame alone.
#[derive(Debug, Clone, PartialEq)]
pub struct Shot {
    /// Letters, digits, `_` and `-`: the image's file name.
    pub name: String,
    /// The chapter's figure and what the frame shows, as its caption reads.
    pub caption: String,
    /// Scene time of the frame, seconds: the frame rendered is the one at or just after it.
    pub time: f32,
    /// Where the camera stands and looks for the whole render; the scene's camera path when
    /// absent.
    pub view: Option<([f32; 3], [f32; 3])>,
    /// Vertical field of view in degrees, instead of the camera's.
    pub fov: Option<f32>,
    pub span: Range<usize>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Vertical field of view in degrees.
    pub fov_y: f32,
    pub near: f32,
    pub far: f32,
    /// At least one key, sorted by time.
    pub keys: Vec<CameraKey>,
}

/// A value for one material parameter, as the scene overrides it.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamOverride {
    Scalars(Vec<f64>),
    /// A texture path (resolved against the scene folder) or a built-in name.
    Texture(String),
}

/// An object of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    pub name: String,
    /// OBJ file, resolved against the scene folder.
    pub mesh: PathBuf,
    pub material: String,
    /// `(axis, value)` the object fixes, in the order written. Axes the object does not name
    /// take their first value, unless listed in `switchable`.
    pub features: Vec<(String, String)>,
    /// Axes left switchable at run time: every value of each is reachable.
    pub switchable: Vec<String>,
    pub position: [f32; 3],
    /// XYZ Euler angles in degrees.
    pub rotation: [f32; 3],
    pub scale: [f32; 3],
    /// RGBS-encoded HDR lightmap (PNG), if any; `None` binds black.
    pub lightmap: Option<PathBuf>,
    /// Two-channel lightning lightmap (PNG: r = channel 0, g = channel 1), if any.
    pub lightning_lightmap: Option<PathBuf>,
    /// Per-object weights of the two lightning channels.
    pub lightning_mix: [f32; 2],
    /// `(param, value)` overrides of the material's defaults.
    pub params: Vec<(String, ParamOverride)>,
    /// Keyframes of its numeric parameters (`[[objects.keys]]`), sorted by time.
    pub keys: Vec<ObjectKey>,
    /// Whether the object casts shadows into the shadow map.
    pub casts_shadow: bool,
    /// Whether the object is one of the reflectors the wet surfaces mirror (chapter section
    /// 3.5.1: "all objects that can be viewed as reflectors are identified as such by the
    /// artists a priori"): a bright light, a dark pole, a proxy quad or a blocker. Only
    /// reflectors draw in scene passes of material pass `reflection`.
    pub reflector: bool,
    /// Span of the object's `[[objects]]` header in the scene file.
    pub span: Range<usize>,
    /// Spans of the object's values, for diagnostics about them.
    pub spans: ObjectSpans,
}

/// A keyframe of an object's numeric parameters: at `time` they have these values; between two
/// keys that name a parameter it moves linearly, before its first key and after its last it
/// holds them, and a parameter no key names keeps its `params` value or the material's default.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectKey {
    pub time: f32,
    /// Where the object is then (metres) and how it is turned (XYZ Euler degrees), moving
    /// linearly between the keys that give them, like parameters.
    pub position: Option<[f32; 3]>,
    pub rotation: Option<[f32; 3]>,
    pub params: Vec<(String, ParamOverride)>,
    /// Where each of `params` is written (`key = value`).
    pub spans: Vec<Range<usize>>,
    pub span: Range<usize>,
}

impl SceneObject {
    /// Whether keys move or turn the object.
    pub fn moves(&self) -> bool {
        self.keys.iter().any(|k| k.position.is_some() || k.rotation.is_some())
    }

    /// The object's position and rotation at scene time `time`: its own where no key gives
    /// them, else linear between the keys that do and held before the first and after the last.
    pub fn transform_at(&self, time: f32) -> ([f32; 3], [f32; 3]) {
        let along = |pick: fn(&ObjectKey) -> Option<[f32; 3]>, own: [f32; 3]| {
            let keyed: Vec<(f32, [f32; 3])> = self.keys.iter().filter_map(|k| Some((k.time, pick(k)?))).collect();
            match keyed.iter().position(|&(t, _)| t > time) {
                _ if keyed.is_empty() => own,
                Some(0) => keyed[0].1,
                None => keyed[keyed.len() - 1].1,
                Some(i) => {
                    let ((t0, a), (t1, b)) = (keyed[i - 1], keyed[i]);
                    let s = ((time - t0) / (t1 - t0).max(1e-9)).clamp(0.0, 1.0);
                    [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * s)
                }
            }
        };
        (along(|k| k.position, self.position), along(|k| k.rotation, self.rotation))
    }

    /// The object's parameter overrides at scene time `time`: `params` with each keyframed
    /// parameter's value at that time in place of (or added to) its own.
    pub fn params_at(&self, time: f32) -> Vec<(String, ParamOverride)> {
        let mut out = self.params.clone();
        let mut names: Vec<&str> = self.keys.iter().flat_map(|k| k.params.iter().map(|(n, _)| n.as_str())).collect();
        names.sort_unstable();
        names.dedup();
        for name in names {
            let keyed: Vec<(f32, &Vec<f64>)> = self
                .keys
                .iter()
                .filter_map(|k| match k.params.iter().find(|(n, _)| n == name) {
                    Some((_, ParamOverride::Scalars(v))) => Some((k.time, v)),
                    _ => None,
                })
                .collect();
            let Some(&(first_time, first)) = keyed.first() else { continue };
            let value = match keyed.iter().position(|&(t, _)| t > time) {
                None => keyed[keyed.len() - 1].1.clone(),
                Some(0) if time <= first_time => first.clone(),
                Some(i) => {
                    let ((t0, a), (t1, b)) = (keyed[i - 1], keyed[i]);
                    let s = f64::from(((time - t0) / (t1 - t0).max(1e-9)).clamp(0.0, 1.0));
                    a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
                }
            };
            match out.iter_mut().find(|(n, _)| n == name) {
                Some(slot) => slot.1 = ParamOverride::Scalars(value),
                None => out.push((name.to_owned(), ParamOverride::Scalars(value))),
            }
        }
        out
    }
}

/// Where the values of one `[[objects]]` table are in the scene file, so a later check (the
/// material library, files on disk) can point at the value, not only at the table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectSpans {
    pub mesh: Range<usize>,
    pub material: Range<usize>,
    pub lightmap: Option<Range<usize>>,
    pub lightning_lightmap: Option<Range<usize>>,
    /// One per entry of `features`, `key = value`.
    pub features: Vec<Range<usize>>,
    /// One per entry of `switchable`.
    pub switchable: Vec<Range<usize>>,
    /// One per entry of `params`, `key = value`.
    pub params: Vec<Range<usize>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LightKind {
    Directional,
    Point,
    Spot,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// Exactly one light of a scene casts shadows (the chapter's single shadow map).
    pub casts_shadow: bool,
    /// Whether the light is baked into the lightmaps (`downpour bake`). A baked light is
    /// static: the runtime must not also light with it, or it counts twice. Defaults to
    /// `!casts_shadow`: the shadow light is dynamic, the others are baked.
    pub bake: bool,
    pub position: [f32; 3],
    /// Direction the light travels (directional and spot).
    pub direction: [f32; 3],
    /// Linear RGB.
    pub color: [f32; 3],
    pub intensity: f32,
    /// Range of point and spot lights, world units.
    pub radius: f32,
    /// Spot cone half-angle in degrees.
    pub cone: f32,
    /// Span of the light's `[[lights]]` header in the scene file.
    pub span: Range<usize>,
}

/// The dynamic point lights the frame globals hold (`frame.point_lights`, two vec4 each).
pub const MAX_DYNAMIC_POINT_LIGHTS: usize = 8;

impl Light {
    /// A point or spot light the materials light with at run time: not baked, not the shadow
    /// light (which has its own globals), not directional.
    pub fn is_dynamic_point(&self) -> bool {
        !self.casts_shadow && !self.bake && self.kind != LightKind::Directional
    }
}

/// A key of the lightning timeline: brightness of the two channels at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct LightningKey {
    pub time: f32,
    pub brightness: [f32; 2],
}

#[derive(Debug, Clone, PartialEq)]
pub struct Lightning {
    /// Direction towards each lightning flash (the chapter: one far at an angle, one above).
    pub directions: [[f32; 3]; 2],
    /// Sorted by time; brightness is linear between keys, 0 outside them.
    pub keys: Vec<LightningKey>,
    /// Opacity added to rain and water during a flash (the chapter's translucency trick).
    pub opacity_bias: f32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Fog {
    /// Whether the materials apply it (a scene without `[fog]` has none).
    pub enabled: bool,
    pub color: [f32; 3],
    pub start: f32,
    pub end: f32,
    /// Upper bound of the fog factor (Listing 2's `vFogParams.z`).
    pub max: f32,
    /// Glow added by fog (Listing 2's `vFogParams.w`).
    pub glow: f32,
}

/// A value the scene gives an effect parameter, before it is checked against the parameter's
/// type (the scene parser does not know the effect library).
#[derive(Debug, Clone, PartialEq)]
pub enum SceneValue {
    Bool(bool),
    Int(i64),
    Float(f64),
    Numbers(Vec<f64>),
    Text(String),
    /// `{ follow = "OBJECT", offset = [x, y, z] }`: a `vec3` effect parameter that is a scene
    /// object's position (with its keys) plus a world-space offset.
    Follow {
        object: String,
        offset: [f64; 3],
    },
}

impl SceneValue {
    /// The value as `ty`'s numbers, if it has that shape (an integer is also a float).
    pub fn as_type(&self, ty: crate::effect::EffectParamType) -> Option<Vec<f64>> {
        use crate::effect::EffectParamType as T;
        match (self, ty) {
            (Self::Bool(b), T::Bool) => Some(vec![f64::from(u8::from(*b))]),
            (Self::Int(i), T::Int) => Some(vec![*i as f64]),
            (Self::Int(i), T::Float) => Some(vec![*i as f64]),
            (Self::Float(x), T::Float) => Some(vec![*x]),
            (Self::Numbers(v), t) if t.components() > 1 && v.len() == t.components() => Some(v.clone()),
            _ => None,
        }
    }

    pub fn describe(&self) -> String {
        match self {
            Self::Bool(b) => format!("the boolean {b}"),
            Self::Int(i) => format!("the integer {i}"),
            Self::Float(x) => format!("the number {x}"),
            Self::Numbers(v) => format!("{} numbers", v.len()),
            Self::Text(t) => format!("the string \"{t}\""),
            Self::Follow { object, .. } => format!("the position of object `{object}`"),
        }
    }
}

/// A keyframe of an effect's parameters: the values some parameters take at `time`.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectKey {
    pub time: f32,
    /// `(parameter, value, span of key = value)`.
    pub values: Vec<(String, SceneValue, Range<usize>)>,
}

/// An effect the scene turns on (`[effects.NAME]`), with its parameter overrides and keyframes.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectUse {
    pub name: String,
    /// Span of the effect's name in the scene file.
    pub span: Range<usize>,
    /// `(parameter, value, span of key = value)`.
    pub params: Vec<(String, SceneValue, Range<usize>)>,
    /// Sorted by time.
    pub keys: Vec<EffectKey>,
}

#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub file: Arc<SourceFile>,
    /// Folder the scene's relative paths are resolved against.
    pub root: PathBuf,
    /// The folder every file the scene names stays inside (`[scene] root`, the scene's own
    /// folder by default): see `scene_parse`'s path policy.
    pub files_root: PathBuf,
    pub resolution: [u32; 2],
    pub frames: u32,
    /// Frames per second of the animation clock.
    pub rate: f32,
    pub camera: Camera,
    pub objects: Vec<SceneObject>,
    pub lights: Vec<Light>,
    pub lightning: Lightning,
    pub fog: Fog,
    /// The effects the scene turns on, in the order written.
    pub effects: Vec<EffectUse>,
    /// Folders of the scene's own effects and materials (beside the library's), resolved.
    pub library: Vec<PathBuf>,
    /// Device bytes the frame's render targets may take (`memory_budget_mb`; the chapter's
    /// 256 MB by default).
    pub memory_budget: u64,
    /// Ambient light term (linear RGB).
    pub ambient: [f32; 3],
    /// Range of the RGBS lightmaps (16 in the chapter).
    pub lightmap_range: f32,
    /// The puddle ripple simulation's settings (`[water]`), if the scene has them.
    pub water: Option<Water>,
    /// The named frames of `[[shots]]`, in the order written.
    pub shots: Vec<Shot>,
}

impl Scene {
    /// The ripple simulation the scene runs: its `[water]` settings when it enables the
    /// `water` effect. The runtime creates the simulation and `build --scene` its permutations
    /// from this.
    pub fn ripple_water(&self) -> Option<&Water> {
        self.water.as_ref().filter(|_| self.enables(WATER_EFFECT))
    }

    /// Whether the scene turns on the effect of this name.
    pub fn enables(&self, effect: &str) -> bool {
        self.effects.iter().any(|e| e.name == effect)
    }

    pub fn effect(&self, effect: &str) -> Option<&EffectUse> {
        self.effects.iter().find(|e| e.name == effect)
    }

    /// The frame of `shot`: the first whose time (`frame / rate`) is at or after the shot's.
    pub fn shot_frame(&self, shot: &Shot) -> u32 {
        // A hair of slack so that `time = 0.5` at 24 frames per second is frame 12, not 13.
        (f64::from(shot.time) * f64::from(self.rate) - 1e-4).ceil().max(0.0) as u32
    }

    /// The scene as `shot` renders it: its camera fixed at the shot's view (and field of view)
    /// when it names one, and frames up to and including the shot's.
    pub fn for_shot(&self, shot: &Shot) -> Scene {
        let mut scene = self.clone();
        if let Some((position, target)) = shot.view {
            scene.camera.keys = vec![CameraKey { time: 0.0, position, target }];
        }
        if let Some(fov) = shot.fov {
            scene.camera.fov_y = fov;
        }
        scene.frames = self.shot_frame(shot) + 1;
        scene
    }

    pub fn shot(&self, name: &str) -> Option<&Shot> {
        self.shots.iter().find(|s| s.name == name)
    }
}

/// The effect whose `[water]` settings drive the puddles' ripple simulation.
pub const WATER_EFFECT: &str = "water";

/// The ripple integrators, as the `integrator` axis of `water_ripples` names them. One home
/// for compiler and runtime: the runtime's stability planner uses this type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Integrator {
    Euler,
    SymplecticEuler,
    Leapfrog,
    CrankNicolson,
}

impl Integrator {
    pub const ALL: [Integrator; 4] =
        [Integrator::Euler, Integrator::SymplecticEuler, Integrator::Leapfrog, Integrator::CrankNicolson];

    /// The axis value in `materials/water/water_ripples.toml`.
    pub fn axis_value(self) -> &'static str {
        match self {
            Self::Euler => "euler",
            Self::SymplecticEuler => "symplectic_euler",
            Self::Leapfrog => "leapfrog",
            Self::CrankNicolson => "crank_nicolson",
        }
    }

    pub fn from_axis_value(value: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|i| i.axis_value() == value)
    }

    /// Whether the lattice's second channel holds the previous height rather than a velocity.
    pub fn stores_previous_height(self) -> bool {
        self == Self::Leapfrog
    }

    /// The `phase` axis values of `water_ripples` one substep of this integrator dispatches.
    pub fn phases(self) -> &'static [&'static str] {
        match self {
            Self::CrankNicolson => &["cn_rhs", "cn_jacobi", "cn_finish"],
            _ => &["step"],
        }
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.axis_value())
    }
}

/// The puddle ripple lattice of chapter section 3.7 (`[water]`): one simulation for the whole
/// scene, sampled by world xz. The frame's time step is `1 / rate`; the runtime plans substeps
/// from `wave_speed`, `spacing` and `damping` before the first frame, or refuses.
#[derive(Debug, Clone, PartialEq)]
pub struct Water {
    pub integrator: Integrator,
    /// Lattice cells along each side (256 in the chapter).
    pub size: u32,
    /// Metres per cell.
    pub spacing: f32,
    /// Metres per second.
    pub wave_speed: f32,
    /// Velocity damping per second.
    pub damping: f32,
    /// Jacobi sweeps per Crank–Nicolson substep.
    pub jacobi_sweeps: u32,
    /// The largest share of its first iterate's error a Crank–Nicolson substep's solve may
    /// leave (`stability::jacobi_residual`); the planner substeps or refuses above it.
    pub jacobi_tolerance: f32,
    /// Run explicit Euler although it is unstable (to show what goes wrong).
    pub allow_euler: bool,
    /// Raindrops falling on the lattice per second.
    pub drops_per_second: f32,
    /// Mean splat amplitude of a drop, in metres of height.
    pub drop_mass: f32,
    /// Span of the `[water]` table in the scene file.
    pub span: Range<usize>,
}

impl Default for Water {
    /// A stable lattice at any frame rate above 1 Hz: 256 cells of 4 cm, slow damped waves.
    fn default() -> Self {
        Self {
            integrator: Integrator::Leapfrog,
            size: 256,
            spacing: 0.04,
            wave_speed: 0.6,
            damping: 0.8,
            jacobi_sweeps: 24,
            jacobi_tolerance: crate::stability::DEFAULT_JACOBI_TOLERANCE as f32,
            allow_euler: false,
            drops_per_second: 60.0,
            drop_mass: 0.004,
            span: 0..0,
        }
    }
}
