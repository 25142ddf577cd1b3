//! Parsing and validation of scene files (`scenes/<name>/scene.toml`) into [`Scene`], with the
//! same technique as the material parser: `toml`'s spanned document parser, every key known,
//! every problem a [`Diagnostic`] at the author's line, all problems of a file collected.
//!
//! [`check_against_library`] is the second half: it checks a parsed scene against a material
//! library (materials, axes and their values, parameters) and against the files on disk
//! (meshes, lightmaps, textures). The shape of the file:
//!
//! ```toml
//! [scene]                      # name, resolution, frames, rate, ambient, lightmap_range,
//!                              # memory_budget_mb, library
//! [camera]                     # fov, near, far, and at least one [[camera.keys]]
//! [[camera.keys]]              # time, position, target
//! [[objects]]                  # name, mesh, material, features, switchable, position,
//!                              # rotation, scale, lightmap, lightning_lightmap,
//!                              # lightning_mix, params, keys, casts_shadow, reflector
//! [[objects.keys]]             # time, and the params it sets (numbers move linearly)
//! [[lights]]                   # kind, shadow, bake, position, direction, color,
//!                              # intensity, radius, cone
//! [lightning]                  # directions, opacity_bias, and [[lightning.keys]]
//! [fog]                        # enabled, color, start, end, max, glow (no table: no fog)
//! [effects.NAME]               # turns effect NAME on; its parameter overrides
//! [[effects.NAME.keys]]        # time, and the parameters it keyframes
//! [water]                      # integrator, size, spacing, wave_speed, damping,
//!                              # jacobi_sweeps, allow_euler, drops_per_second, drop_mass
//! [[shots]]                    # name, caption, time, position, target, fov
//! ```

use std::borrow::Cow;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::build::read_source;
use crate::diagnostic::{parse_toml, Diagnostic, Diagnostics, SourceFile};
use crate::parse::closest;
use crate::scene::*;

mod library_check;
mod water;

pub use library_check::check_against_library;

type Key<'i> = Spanned<Cow<'i, str>>;
type Value<'i> = Spanned<DeValue<'i>>;

/// Texture names the runtime provides without a file.
pub const BUILTIN_TEXTURES: [&str; 4] = ["black", "white", "gray", "flat_normal"];

/// Read and parse a scene file; its display name is `path` as given, its root the folder it is in.
pub fn load_scene(path: &Path) -> Result<Scene, Diagnostics> {
    let file = read_source(path, &path.to_string_lossy())?;
    let root = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scene(file, root)
}

/// Parse and validate a scene file. Relative paths in it are resolved against `root`.
pub fn parse_scene(file: Arc<SourceFile>, root: PathBuf) -> Result<Scene, Diagnostics> {
    let doc = parse_toml(
        &file,
        "scene",
        "a scene needs at least [scene], [camera] with one [[camera.keys]], and [[objects]]",
    )
    .map_err(Diagnostics::from)?;
    let mut cx = Cx { file: file.clone(), diags: Diagnostics::default(), paths: Vec::new() };
    let default_name = root.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let mut header = Header {
        name: default_name,
        resolution: [320, 180],
        frames: 1,
        rate: 30.0,
        ambient: [0.0; 3],
        lightmap_range: 16.0,
        memory_budget: crate::frame::DEFAULT_MEMORY_BUDGET,
        library: Vec::new(),
        files_root: None,
    };
    let mut camera = None;
    let mut objects = Vec::new();
    let mut lights = Vec::new();
    let mut lightning = Lightning {
        directions: [normalize([-0.6, 0.45, -0.66]), [0.0, 1.0, 0.0]],
        keys: Vec::new(),
        opacity_bias: 0.0,
    };
    let mut fog = Fog { enabled: false, color: [0.1, 0.11, 0.13], start: 10.0, end: 100.0, max: 1.0, glow: 0.0 };
    let mut effects = Vec::new();
    let mut water = None;
    let mut shots = Vec::new();
    for (key, value) in doc.get_ref().iter() {
        match key.get_ref().as_ref() {
            "scene" => cx.header(value, &mut header, &root),
            "camera" => camera = cx.camera(value),
            "objects" => objects = cx.array_of_tables(value, "objects", |cx, t, span| cx.object(t, span, &root)),
            "lights" => lights = cx.array_of_tables(value, "lights", |cx, t, span| cx.light(t, span)),
            "lightning" => cx.lightning(value, &mut lightning),
            "fog" => cx.fog(value, &mut fog),
            "tonemap" => {
                cx.error(key.span(), "[tonemap] is now the `tonemap` effect's parameters").hint =
                    Some("write them under [effects.tonemap]: spline_x, spline_y, exposure".into());
            }
            "effects" => effects = cx.effects(value),
            "water" => water = cx.water(value),
            "shots" => shots = cx.array_of_tables(value, "shots", |cx, t, span| cx.shot(t, span)),
            other => cx.unknown_key(
                key,
                other,
                "at the top level",
                &["scene", "camera", "objects", "lights", "lightning", "fog", "effects", "water", "shots"],
            ),
        }
    }
    let camera = camera.or_else(|| {
        if !doc.get_ref().contains_key("camera") {
            cx.error(0..0, "missing [camera] table").hint =
                Some("add [camera] with `fov`, `near`, `far` and at least one [[camera.keys]]".into());
        }
        None
    });
    if objects.is_empty() && !doc.get_ref().contains_key("objects") {
        cx.error(0..0, "the scene has no [[objects]]").hint =
            Some("add [[objects]] tables with at least `name`, `mesh` and `material`".into());
    }
    for (i, o) in objects.iter().enumerate() {
        if let Some(first) = objects[..i].iter().find(|p| p.name == o.name) {
            let (line, _) = file.line_col(first.span.start);
            cx.error(o.span.clone(), format!("two objects are named `{}`", o.name)).hint =
                Some(format!("the first is at line {line}; object names are unique"));
        }
    }
    for (i, s) in shots.iter().enumerate() {
        if let Some(first) = shots[..i].iter().find(|p: &&Shot| p.name == s.name) {
            let (line, _) = file.line_col(first.span.start);
            cx.error(s.span.clone(), format!("two shots are named `{}`", s.name)).hint =
                Some(format!("the first is at line {line}; shot names are unique"));
        }
    }
    let files_root = header.files_root.as_ref().map_or_else(|| root.clone(), |(p, _)| p.clone());
    if let Some((p, span)) = &header.files_root {
        // The root contains the scene's own folder.
        if crate::files::inside_root(p, &root).is_err() {
            cx.error(span.clone(), format!("root folder `{}` does not contain the scene's folder", p.display())).hint =
                Some("the root is a folder at or above the scene file's folder, such as `..`".into());
        }
    }
    cx.check_paths(&files_root);
    cx.check_shadow_lights(&lights);
    cx.check_dynamic_lights(&lights);
    if let Some(water) = effects.iter().find(|e: &&EffectUse| e.name == WATER_EFFECT) {
        if !doc.get_ref().contains_key("water") {
            let d = cx.error(water.span.clone(), "the water effect is on, but the scene has no [water] table");
            d.label = Some("the simulation needs its settings".into());
            d.hint = Some(
                "add [water] with `integrator`, `size`, `spacing`, `wave_speed`, `damping`, \
                 or remove [effects.water]"
                    .into(),
            );
        }
    }

    if !cx.diags.is_empty() {
        return Err(cx.diags);
    }
    let Some(camera) = camera else { return Err(cx.diags) };
    Ok(Scene {
        name: header.name,
        file,
        root,
        files_root,
        resolution: header.resolution,
        frames: header.frames,
        rate: header.rate,
        camera,
        objects,
        lights,
        lightning,
        fog,
        effects,
        library: header.library,
        memory_budget: header.memory_budget,
        ambient: header.ambient,
        lightmap_range: header.lightmap_range,
        water,
        shots,
    })
}

struct Header {
    name: String,
    resolution: [u32; 2],
    frames: u32,
    rate: f32,
    ambient: [f32; 3],
    lightmap_range: f32,
    memory_budget: u64,
    library: Vec<PathBuf>,
    /// `root`: the folder the scene's files stay inside, and where it is written.
    files_root: Option<(PathBuf, Range<usize>)>,
}

struct Cx {
    file: Arc<SourceFile>,
    diags: Diagnostics,
    /// Every path the scene names, resolved, with where and as what: checked against the
    /// scene's root once the whole file is read.
    paths: Vec<(Range<usize>, &'static str, String, PathBuf)>,
}

impl Cx {
    fn error(&mut self, span: Range<usize>, message: impl Into<String>) -> &mut Diagnostic {
        self.diags.push(Diagnostic::at(&self.file, span, message));
        self.diags.0.last_mut().expect("just pushed")
    }

    fn unknown_key(&mut self, key: &Key, name: &str, place: &str, known: &[&str]) {
        let noun = if place == "at the top level" {
            "a scene file".to_string()
        } else {
            place.trim_start_matches("in ").to_string()
        };
        let hint = match closest(name, known) {
            Some(best) => format!("did you mean `{best}`? {noun} takes: {}", known.join(", ")),
            None => format!("{noun} takes: {}", known.join(", ")),
        };
        let d = self.error(key.span(), format!("unknown key `{name}` {place}"));
        d.label = Some("not a key of scene files".into());
        d.hint = Some(hint);
    }

    fn table<'a, 'i>(&mut self, value: &'a Value<'i>, what: &str) -> Option<&'a DeTable<'i>> {
        match value.get_ref() {
            DeValue::Table(t) => Some(t),
            other => {
                self.error(value.span(), format!("`{what}` must be a table, found {}", other.type_str())).hint =
                    Some(format!("write it as [{what}]"));
                None
            }
        }
    }

    fn array_of_tables<T>(
        &mut self,
        value: &Value,
        what: &str,
        mut each: impl FnMut(&mut Self, &DeTable, Range<usize>) -> Option<T>,
    ) -> Vec<T> {
        let DeValue::Array(items) = value.get_ref() else {
            self.error(
                value.span(),
                format!("`{what}` must be an array of tables, found {}", value.get_ref().type_str()),
            )
            .hint = Some(format!("write each entry as [[{what}]]"));
            return Vec::new();
        };
        let mut out = Vec::new();
        for item in items.iter() {
            match item.get_ref() {
                DeValue::Table(t) => out.extend(each(self, t, item.span())),
                other => {
                    self.error(
                        item.span(),
                        format!("each entry of `{what}` must be a table, found {}", other.type_str()),
                    );
                }
            }
        }
        out
    }

    fn wrong_type(&mut self, value: &Value, what: &str, expected: &str) {
        self.error(value.span(), format!("`{what}` must be {expected}, found {}", value.get_ref().type_str())).label =
            Some(format!("expected {expected}"));
    }

    fn string(&mut self, value: &Value, what: &str) -> Option<String> {
        match value.get_ref() {
            DeValue::String(s) => Some(s.to_string()),
            _ => {
                self.wrong_type(value, what, "a string");
                None
            }
        }
    }

    fn boolean(&mut self, value: &Value, what: &str) -> Option<bool> {
        match value.get_ref() {
            DeValue::Boolean(b) => Some(*b),
            _ => {
                self.wrong_type(value, what, "a boolean");
                None
            }
        }
    }

    fn number(&mut self, value: &Value, what: &str) -> Option<f64> {
        let n = number_of(value);
        if n.is_none() {
            self.wrong_type(value, what, "a number");
        }
        n
    }

    /// A finite number in `[lo, hi]`; `open` excludes `lo` itself.
    fn ranged(&mut self, value: &Value, what: &str, lo: f64, hi: f64, open: bool) -> Option<f32> {
        let x = self.number(value, what)?;
        let below = if open { x <= lo } else { x < lo };
        if !x.is_finite() || below || x > hi {
            let bounds = match (open, hi.is_finite()) {
                (true, true) => format!("in ({lo}, {hi}]"),
                (true, false) => format!("greater than {lo}"),
                (false, true) => format!("in [{lo}, {hi}]"),
                (false, false) => format!("at least {lo}"),
            };
            let d = self.error(value.span(), format!("`{what}` is {x}, but must be {bounds}"));
            d.label = Some("out of range".into());
            return None;
        }
        self.narrowed(x, value, what)
    }

    /// `x` as the f32 the GPU gets, or an error at `value` when the narrowing would turn it
    /// into 0, a subnormal or infinity ([`crate::narrow`]).
    fn narrowed(&mut self, x: f64, value: &Value, what: &str) -> Option<f32> {
        if let Some(problem) = crate::narrow::f32_narrowing_problem(x) {
            let d = self.error(value.span(), format!("`{what}`: {problem}"));
            d.label = Some("not a 32-bit float".into());
            d.hint = Some(crate::narrow::NARROWING_HINT.into());
            return None;
        }
        Some(x as f32)
    }

    fn integer(&mut self, value: &Value, what: &str, lo: i64, hi: i64) -> Option<u32> {
        let DeValue::Integer(i) = value.get_ref() else {
            self.wrong_type(value, what, "an integer");
            return None;
        };
        let parsed = i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok();
        match parsed {
            Some(x) if x >= lo && x <= hi => Some(x as u32),
            Some(x) if x <= 0 && lo > 0 => {
                self.error(value.span(), format!("`{what}` is {x}, but must be positive")).label =
                    Some("out of range".into());
                None
            }
            _ => {
                self.error(value.span(), format!("`{what}` must be an integer in [{lo}, {hi}]")).label =
                    Some("out of range".into());
                None
            }
        }
    }

    fn numbers<const N: usize>(&mut self, value: &Value, what: &str) -> Option<[f32; N]> {
        let DeValue::Array(items) = value.get_ref() else {
            self.wrong_type(value, what, &format!("an array of {N} numbers"));
            return None;
        };
        if items.len() != N {
            self.error(value.span(), format!("`{what}` needs {N} numbers, found {}", items.len()));
            return None;
        }
        let mut out = [0.0; N];
        for (o, item) in out.iter_mut().zip(items.iter()) {
            match number_of(item) {
                Some(x) if x.is_finite() => *o = self.narrowed(x, item, what)?,
                _ => {
                    self.error(
                        item.span(),
                        format!("`{what}` must hold finite numbers, found {}", item.get_ref().type_str()),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    fn non_negative<const N: usize>(&mut self, value: &Value, what: &str) -> Option<[f32; N]> {
        let v = self.numbers::<N>(value, what)?;
        if v.iter().any(|x| *x < 0.0) {
            self.error(value.span(), format!("`{what}` must not be negative")).label = Some("out of range".into());
            return None;
        }
        Some(v)
    }

    fn direction(&mut self, value: &Value, what: &str) -> Option<[f32; 3]> {
        let v = self.numbers::<3>(value, what)?;
        if v.iter().map(|x| x * x).sum::<f32>() < 1e-12 {
            self.error(value.span(), format!("`{what}` is the zero vector")).hint =
                Some("a direction needs a length; it is normalised when read".into());
            return None;
        }
        Some(normalize(v))
    }

    fn path(&mut self, value: &Value, what: &'static str, root: &Path) -> Option<PathBuf> {
        let s = self.string(value, what)?;
        if s.is_empty() || Path::new(&s).is_absolute() || s.contains('\\') {
            self.error(value.span(), format!("`{what}` must be a relative path, found `{s}`")).hint =
                Some("paths are relative to the scene file's folder, with `/` between names".into());
            return None;
        }
        let path = root.join(&s);
        self.paths.push((value.span(), what, s, path.clone()));
        Some(path)
    }

    /// The one path policy of a scene: every file and folder it names, resolved (symbolic links
    /// followed, `..` applied), stays inside its root, the scene's folder or the `root` it
    /// names above it.
    fn check_paths(&mut self, files_root: &Path) {
        for (span, what, text, path) in std::mem::take(&mut self.paths) {
            if crate::files::inside_root(files_root, &path).is_err() {
                let d = self.error(
                    span,
                    format!("`{what}` `{text}` leaves the scene's root folder `{}`", files_root.display()),
                );
                d.label = Some("outside the scene's files".into());
                d.hint = Some(
                    "a scene reads files only inside its root: its own folder, or the folder `root` in [scene] \
                     names (e.g. `root = \"..\"` to share meshes with the scenes beside it); symbolic links count \
                     where they lead"
                        .into(),
                );
            }
        }
    }

    fn header(&mut self, value: &Value, h: &mut Header, root: &Path) {
        let Some(table) = self.table(value, "scene") else { return };
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "name" => {
                    if let Some(s) = self.string(value, "scene.name") {
                        h.name = s;
                    }
                }
                "resolution" => {
                    let DeValue::Array(items) = value.get_ref() else {
                        self.wrong_type(value, "scene.resolution", "an array `[width, height]`");
                        continue;
                    };
                    if items.len() != 2 {
                        self.error(value.span(), "`scene.resolution` must be `[width, height]`");
                        continue;
                    }
                    let max = i64::from(crate::limits::MAX_IMAGE_SIDE);
                    let w = self.integer(&items[0], "scene.resolution width", 1, max);
                    let hh = self.integer(&items[1], "scene.resolution height", 1, max);
                    if let (Some(w), Some(hh)) = (w, hh) {
                        h.resolution = [w, hh];
                    }
                }
                "frames" => h.frames = self.integer(value, "scene.frames", 1, 100_000).unwrap_or(h.frames),
                "rate" => h.rate = self.ranged(value, "scene.rate", 0.0, 1000.0, true).unwrap_or(h.rate),
                "ambient" => h.ambient = self.non_negative::<3>(value, "scene.ambient").unwrap_or(h.ambient),
                "lightmap_range" => {
                    h.lightmap_range =
                        self.ranged(value, "scene.lightmap_range", 1.0, 1024.0, false).unwrap_or(h.lightmap_range)
                }
                "memory_budget_mb" => {
                    if let Some(mb) = self.integer(value, "scene.memory_budget_mb", 1, 1 << 20) {
                        h.memory_budget = u64::from(mb) << 20;
                    }
                }
                "root" => {
                    if let Some(s) = self.string(value, "scene.root") {
                        let path = Path::new(&s);
                        if path.is_absolute() || s.contains('\\') {
                            self.error(value.span(), format!("`scene.root` must be a relative path, found `{s}`"))
                                .hint = Some("the root is a folder at or above the scene file's folder".into());
                        } else if !root.join(path).is_dir() {
                            self.error(
                                value.span(),
                                format!("root folder `{}` does not exist", root.join(path).display()),
                            )
                            .hint = Some("the root is a folder at or above the scene file's folder".into());
                        } else {
                            h.files_root = Some((crate::files::lexical(&root.join(path)), value.span()));
                        }
                    }
                }
                "library" => {
                    let DeValue::Array(items) = value.get_ref() else {
                        self.wrong_type(value, "scene.library", "an array of folder paths");
                        continue;
                    };
                    for item in items.iter() {
                        if let Some(path) = self.path(item, "scene.library[]", root) {
                            if path.is_dir() {
                                h.library.push(path);
                            } else {
                                self.error(
                                    item.span(),
                                    format!("library folder `{}` does not exist", path.display()),
                                )
                                .hint = Some("a scene's own effects and materials live in a folder beside it".into());
                            }
                        }
                    }
                }
                other => self.unknown_key(
                    key,
                    other,
                    "in [scene]",
                    &[
                        "name",
                        "resolution",
                        "frames",
                        "rate",
                        "ambient",
                        "lightmap_range",
                        "memory_budget_mb",
                        "library",
                        "root",
                    ],
                ),
            }
        }
    }

    fn camera(&mut self, value: &Value) -> Option<Camera> {
        let table = self.table(value, "camera")?;
        let mut camera = Camera { fov_y: 50.0, near: 0.1, far: 500.0, keys: Vec::new() };
        let mut keys_value = None;
        let mut ok = true;
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "fov" => match self.ranged(value, "camera.fov", 0.0, 179.0, true) {
                    Some(x) => camera.fov_y = x,
                    None => ok = false,
                },
                "near" => match self.ranged(value, "camera.near", 0.0, f64::INFINITY, true) {
                    Some(x) => camera.near = x,
                    None => ok = false,
                },
                "far" => match self.ranged(value, "camera.far", 0.0, f64::INFINITY, true) {
                    Some(x) => camera.far = x,
                    None => ok = false,
                },
                "keys" => keys_value = Some(value),
                other => self.unknown_key(key, other, "in [camera]", &["fov", "near", "far", "keys"]),
            }
        }
        if ok && camera.near >= camera.far {
            self.error(
                value.span(),
                format!("`camera.near` ({}) must be less than `camera.far` ({})", camera.near, camera.far),
            );
            ok = false;
        }
        let keys = match keys_value {
            Some(v) => self.array_of_tables(v, "camera.keys", |cx, t, span| cx.camera_key(t, span)),
            None => Vec::new(),
        };
        if keys.is_empty() && !self.diags.0.iter().any(|d| d.message.contains("camera.keys")) {
            let span = keys_value.map_or(value.span(), |v| v.span());
            self.error(span, "the camera has no keys").hint =
                Some("add at least one [[camera.keys]] with `time`, `position` and `target`".into());
            return None;
        }
        self.check_sorted(keys.iter().map(|k| (k.0.time, k.1.clone())), "camera key");
        camera.keys = keys.into_iter().map(|k| k.0).collect();
        ok.then_some(camera)
    }

    fn camera_key(&mut self, table: &DeTable, span: Range<usize>) -> Option<(CameraKey, Range<usize>)> {
        let (mut time, mut position, mut target) = (None, None, None);
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "time" => time = self.ranged(value, "camera.keys.time", 0.0, f64::INFINITY, false),
                "position" => position = self.numbers::<3>(value, "camera.keys.position"),
                "target" => target = self.numbers::<3>(value, "camera.keys.target"),
                other => self.unknown_key(key, other, "in [[camera.keys]]", &["time", "position", "target"]),
            }
        }
        let (Some(time), Some(position), Some(target)) = (time, position, target) else {
            if !table.contains_key("time") || !table.contains_key("position") || !table.contains_key("target") {
                self.error(span, "a camera key needs `time`, `position` and `target`");
            }
            return None;
        };
        if position == target {
            self.error(span, "the camera key's `position` and `target` are the same point").hint =
                Some("the camera looks from `position` towards `target`".into());
            return None;
        }
        Some((CameraKey { time, position, target }, span))
    }

    fn shot(&mut self, table: &DeTable, span: Range<usize>) -> Option<Shot> {
        let (mut name, mut caption, mut time, mut position, mut target, mut fov) = (None, None, None, None, None, None);
        let mut ok = true;
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "name" => match self.string(value, "shots.name") {
                    Some(n)
                        if !n.is_empty() && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') =>
                    {
                        name = Some(n)
                    }
                    Some(n) => {
                        self.error(value.span(), format!("shot name `{n}` is not a file name")).hint =
                            Some("a shot's name names its image: letters, digits, `_` and `-`".into());
                        ok = false;
                    }
                    None => ok = false,
                },
                "caption" => caption = self.string(value, "shots.caption"),
                "time" => time = self.ranged(value, "shots.time", 0.0, f64::INFINITY, false),
                "position" => position = self.numbers::<3>(value, "shots.position"),
                "target" => target = self.numbers::<3>(value, "shots.target"),
                "fov" => fov = self.ranged(value, "shots.fov", 0.0, 179.0, true),
                other => self.unknown_key(
                    key,
                    other,
                    "in [[shots]]",
                    &["name", "caption", "time", "position", "target", "fov"],
                ),
            }
        }
        let Some(name) = name else {
            if ok && !table.contains_key("name") {
                self.error(span, "a shot needs a `name`").hint =
                    Some("`render --shot NAME` renders it, into NAME.png".into());
            }
            return None;
        };
        let view = match (position, target) {
            (Some(p), Some(t)) if p == t => {
                self.error(span, "the shot's `position` and `target` are the same point").hint =
                    Some("the camera looks from `position` towards `target`".into());
                return None;
            }
            (Some(p), Some(t)) => Some((p, t)),
            (None, None) => None,
            _ => {
                if table.contains_key("position") != table.contains_key("target") {
                    self.error(span, "a shot gives both `position` and `target`, or neither").hint =
                        Some("without them the shot follows the scene's camera path".into());
                }
                return None;
            }
        };
        Some(Shot { name, caption: caption.unwrap_or_default(), time: time.unwrap_or(0.0), view, fov, span })
    }

    fn check_sorted(&mut self, times: impl Iterator<Item = (f32, Range<usize>)>, what: &str) {
        let mut last: Option<f32> = None;
        for (t, span) in times {
            if let Some(prev) = last {
                if t <= prev {
                    self.error(span, format!("{what} at time {t} comes after one at time {prev}")).hint =
                        Some(format!("{what}s are written in increasing time"));
                }
            }
            last = Some(t);
        }
    }

    fn object(&mut self, table: &DeTable, span: Range<usize>, root: &Path) -> Option<SceneObject> {
        let mut name = None;
        let mut mesh = None;
        let mut material = None;
        let mut spans = ObjectSpans::default();
        let mut o = SceneObject {
            name: String::new(),
            mesh: PathBuf::new(),
            material: String::new(),
            features: Vec::new(),
            switchable: Vec::new(),
            position: [0.0; 3],
            rotation: [0.0; 3],
            scale: [1.0; 3],
            lightmap: None,
            lightning_lightmap: None,
            lightning_mix: [1.0, 1.0],
            params: Vec::new(),
            keys: Vec::new(),
            casts_shadow: true,
            reflector: false,
            span: span.clone(),
            spans: ObjectSpans::default(),
        };
        let mut ok = true;
        for (key, value) in table.iter() {
            let k = key.get_ref().as_ref();
            let good = match k {
                "name" => {
                    name = self.string(value, "objects.name");
                    name.is_some()
                }
                "mesh" => {
                    mesh = self.path(value, "objects.mesh", root);
                    spans.mesh = value.span();
                    mesh.is_some()
                }
                "material" => {
                    material = self.string(value, "objects.material");
                    spans.material = value.span();
                    material.is_some()
                }
                "features" => self.features(value, &mut o.features, &mut spans.features),
                "switchable" => self.switchable(value, &mut o.switchable, &mut spans.switchable),
                "position" => self.numbers::<3>(value, "objects.position").map(|v| o.position = v).is_some(),
                "rotation" => self.numbers::<3>(value, "objects.rotation").map(|v| o.rotation = v).is_some(),
                "scale" => self.scale(value).map(|v| o.scale = v).is_some(),
                "lightmap" => {
                    o.lightmap = self.path(value, "objects.lightmap", root);
                    spans.lightmap = Some(value.span());
                    o.lightmap.is_some()
                }
                "lightning_lightmap" => {
                    o.lightning_lightmap = self.path(value, "objects.lightning_lightmap", root);
                    spans.lightning_lightmap = Some(value.span());
                    o.lightning_lightmap.is_some()
                }
                "lightning_mix" => {
                    self.non_negative::<2>(value, "objects.lightning_mix").map(|v| o.lightning_mix = v).is_some()
                }
                "params" => self.param_overrides(value, &mut o.params, &mut spans.params),
                "keys" => {
                    let keys = self.array_of_tables(value, "objects.keys", |cx, t, span| cx.object_key(t, span));
                    let before = self.diags.0.len();
                    self.check_sorted(keys.iter().map(|k| (k.time, k.span.clone())), "object key");
                    o.keys = keys;
                    self.diags.0.len() == before
                }
                "casts_shadow" => self.boolean(value, "objects.casts_shadow").map(|b| o.casts_shadow = b).is_some(),
                "reflector" => self.boolean(value, "objects.reflector").map(|b| o.reflector = b).is_some(),
                other => {
                    self.unknown_key(key, other, "in [[objects]]", &OBJECT_KEYS);
                    false
                }
            };
            ok &= good;
        }
        for (what, present) in [("name", name.is_some()), ("mesh", mesh.is_some()), ("material", material.is_some())] {
            if !present && !table.contains_key(what) {
                self.error(span.clone(), format!("an object needs a `{what}`"));
                ok = false;
            }
        }
        for (i, axis) in o.switchable.iter().enumerate() {
            if let Some(j) = o.features.iter().position(|(a, _)| a == axis) {
                let line = self.file.line_col(spans.features[j].start).0;
                let d = self.error(spans.switchable[i].clone(), format!("axis `{axis}` is both fixed and switchable"));
                d.hint = Some(format!("`features` sets it (at line {line}); remove it from one of them"));
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        o.name = name?;
        o.mesh = mesh?;
        o.material = material?;
        o.spans = spans;
        Some(o)
    }

    fn scale(&mut self, value: &Value) -> Option<[f32; 3]> {
        let v = match number_of(value) {
            Some(x) => [self.narrowed(x, value, "objects.scale")?; 3],
            None if matches!(value.get_ref(), DeValue::Array(_)) => self.numbers::<3>(value, "objects.scale")?,
            None => {
                self.wrong_type(value, "objects.scale", "a number or an array of 3 numbers");
                return None;
            }
        };
        if v.iter().any(|x| *x == 0.0 || !x.is_finite()) {
            self.error(value.span(), "`objects.scale` must not be zero").label =
                Some("a zero scale flattens the mesh".into());
            return None;
        }
        Some(v)
    }

    fn features(&mut self, value: &Value, out: &mut Vec<(String, String)>, spans: &mut Vec<Range<usize>>) -> bool {
        let Some(table) = self.table(value, "objects.features") else { return false };
        let mut ok = true;
        for (key, value) in table.iter() {
            let text = match value.get_ref() {
                DeValue::String(s) => s.to_string(),
                DeValue::Boolean(b) => b.to_string(),
                other => {
                    self.error(
                        value.span(),
                        format!(
                            "axis value of `{}` must be a string or a boolean, found {}",
                            key.get_ref(),
                            other.type_str()
                        ),
                    );
                    ok = false;
                    continue;
                }
            };
            out.push((key.get_ref().to_string(), text));
            spans.push(key.span().start..value.span().end);
        }
        ok
    }

    fn switchable(&mut self, value: &Value, out: &mut Vec<String>, spans: &mut Vec<Range<usize>>) -> bool {
        let DeValue::Array(items) = value.get_ref() else {
            self.wrong_type(value, "objects.switchable", "an array of axis names");
            return false;
        };
        let mut ok = true;
        for item in items.iter() {
            match self.string(item, "objects.switchable[]") {
                Some(s) if out.contains(&s) => {
                    self.error(item.span(), format!("axis `{s}` is listed twice"));
                    ok = false;
                }
                Some(s) => {
                    out.push(s);
                    spans.push(item.span());
                }
                None => ok = false,
            }
        }
        ok
    }

    fn param_overrides(
        &mut self,
        value: &Value,
        out: &mut Vec<(String, ParamOverride)>,
        spans: &mut Vec<Range<usize>>,
    ) -> bool {
        let Some(table) = self.table(value, "objects.params") else { return false };
        let mut ok = true;
        for (key, value) in table.iter() {
            let v = match value.get_ref() {
                DeValue::String(s) => Some(ParamOverride::Texture(s.to_string())),
                DeValue::Boolean(b) => Some(ParamOverride::Scalars(vec![if *b { 1.0 } else { 0.0 }])),
                DeValue::Array(items) => {
                    let nums: Option<Vec<f64>> = items.iter().map(number_of).collect();
                    nums.filter(|n| !n.is_empty() && n.iter().all(|x| x.is_finite())).map(ParamOverride::Scalars)
                }
                _ => number_of(value).filter(|x| x.is_finite()).map(|x| ParamOverride::Scalars(vec![x])),
            };
            match v {
                Some(v) => {
                    out.push((key.get_ref().to_string(), v));
                    spans.push(key.span().start..value.span().end);
                }
                None => {
                    self.error(
                        value.span(),
                        format!(
                            "parameter `{}` must be a number, an array of numbers, a boolean or a texture name",
                            key.get_ref()
                        ),
                    );
                    ok = false;
                }
            }
        }
        ok
    }

    /// An `[[objects.keys]]` table: `time`, and the `position`, `rotation` and numeric
    /// `params` it sets.
    fn object_key(&mut self, table: &DeTable, span: Range<usize>) -> Option<ObjectKey> {
        let (mut time, mut params, mut spans, mut ok) = (None, Vec::new(), Vec::new(), true);
        let (mut position, mut rotation) = (None, None);
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "time" => time = self.ranged(value, "objects.keys.time", 0.0, f64::INFINITY, false),
                "position" => {
                    position = self.numbers::<3>(value, "objects.keys.position");
                    ok &= position.is_some();
                }
                "rotation" => {
                    rotation = self.numbers::<3>(value, "objects.keys.rotation");
                    ok &= rotation.is_some();
                }
                "params" => ok &= self.param_overrides(value, &mut params, &mut spans),
                other => {
                    self.unknown_key(key, other, "in [[objects.keys]]", &["time", "position", "rotation", "params"])
                }
            }
        }
        for ((name, v), s) in params.iter().zip(&spans) {
            if let ParamOverride::Texture(t) = v {
                self.error(s.clone(), format!("parameter `{name}` is keyframed with the texture `{t}`")).hint =
                    Some("keys move numbers between them; set a texture once in the object's `params`".into());
                ok = false;
            }
        }
        let Some(time) = time else {
            if !table.contains_key("time") {
                self.error(span, "an object key needs a `time`").hint = Some(
                    "each [[objects.keys]] gives `time` and the `position`, `rotation` or `params` it sets then".into(),
                );
            }
            return None;
        };
        ok.then_some(ObjectKey { time, position, rotation, params, spans, span })
    }

    fn light(&mut self, table: &DeTable, span: Range<usize>) -> Option<Light> {
        let mut kind = None;
        let mut bake = None;
        let mut light = Light {
            kind: LightKind::Point,
            casts_shadow: false,
            bake: true,
            position: [0.0; 3],
            direction: [0.0, -1.0, 0.0],
            color: [1.0; 3],
            intensity: 1.0,
            radius: 10.0,
            cone: 30.0,
            span: span.clone(),
        };
        let (mut has_position, mut has_direction) = (false, false);
        let mut ok = true;
        for (key, value) in table.iter() {
            let good = match key.get_ref().as_ref() {
                "kind" => match self.string(value, "lights.kind").as_deref() {
                    Some("directional") => kind.replace(LightKind::Directional).is_none(),
                    Some("point") => kind.replace(LightKind::Point).is_none(),
                    Some("spot") => kind.replace(LightKind::Spot).is_none(),
                    Some(other) => {
                        let d = self.error(value.span(), format!("unknown light kind `{other}`"));
                        d.hint = Some(match closest(other, &["directional", "point", "spot"]) {
                            Some(b) => format!("did you mean `{b}`? kinds: directional, point, spot"),
                            None => "kinds: directional, point, spot".into(),
                        });
                        false
                    }
                    None => false,
                },
                "shadow" => self.boolean(value, "lights.shadow").map(|b| light.casts_shadow = b).is_some(),
                "bake" => {
                    bake = self.boolean(value, "lights.bake");
                    bake.is_some()
                }
                "position" => {
                    has_position = true;
                    self.numbers::<3>(value, "lights.position").map(|v| light.position = v).is_some()
                }
                "direction" => {
                    has_direction = true;
                    self.direction(value, "lights.direction").map(|v| light.direction = v).is_some()
                }
                "color" => self.non_negative::<3>(value, "lights.color").map(|v| light.color = v).is_some(),
                "intensity" => self
                    .ranged(value, "lights.intensity", 0.0, f64::INFINITY, false)
                    .map(|v| light.intensity = v)
                    .is_some(),
                "radius" => {
                    self.ranged(value, "lights.radius", 0.0, f64::INFINITY, true).map(|v| light.radius = v).is_some()
                }
                "cone" => self.ranged(value, "lights.cone", 0.0, 89.0, true).map(|v| light.cone = v).is_some(),
                other => {
                    self.unknown_key(
                        key,
                        other,
                        "in [[lights]]",
                        &["kind", "shadow", "bake", "position", "direction", "color", "intensity", "radius", "cone"],
                    );
                    false
                }
            };
            ok &= good;
        }
        let Some(kind) = kind else {
            if !table.contains_key("kind") {
                self.error(span, "a light needs a `kind`").hint = Some("kinds: directional, point, spot".into());
            }
            return None;
        };
        light.kind = kind;
        light.bake = bake.unwrap_or(!light.casts_shadow);
        let needs_position = kind != LightKind::Directional;
        let needs_direction = kind != LightKind::Point;
        if ok && needs_position && !has_position {
            self.error(span.clone(), format!("a {} light needs a `position`", kind_name(kind)));
            ok = false;
        }
        if ok && needs_direction && !has_direction {
            self.error(span.clone(), format!("a {} light needs a `direction`", kind_name(kind))).hint =
                Some("the direction the light travels, e.g. [0, -1, 0] straight down".into());
            ok = false;
        }
        ok.then_some(light)
    }

    fn check_shadow_lights(&mut self, lights: &[Light]) {
        let shadow: Vec<&Light> = lights.iter().filter(|l| l.casts_shadow).collect();
        if shadow.len() > 1 {
            let first_line = self.file.line_col(shadow[0].span.start).0;
            for l in &shadow[1..] {
                let d = self.error(l.span.clone(), "a second shadow-casting light");
                d.label = Some("`shadow = true` here too".into());
                d.hint = Some(format!(
                    "the scene has one shadow map: only one light casts shadows (the first is at line {first_line})"
                ));
            }
        }
    }

    /// The dynamic point lights (neither baked, nor the shadow light, nor directional) that the
    /// frame globals hold: at most [`crate::scene::MAX_DYNAMIC_POINT_LIGHTS`]; one more is an
    /// error, not a light the materials silently never see.
    fn check_dynamic_lights(&mut self, lights: &[Light]) {
        let dynamic: Vec<&Light> = lights.iter().filter(|l| l.is_dynamic_point()).collect();
        let max = crate::scene::MAX_DYNAMIC_POINT_LIGHTS;
        for (i, l) in dynamic.iter().enumerate().skip(max) {
            let d = self.error(l.span.clone(), format!("dynamic point light {} of at most {max}", i + 1));
            d.label = Some("the materials would never see this light".into());
            d.hint = Some(format!(
                "the frame holds {max} dynamic point lights (neither baked nor the shadow light): bake this one \
                 (`bake = true`) into the lightmaps, or remove it"
            ));
        }
    }

    fn lightning(&mut self, value: &Value, l: &mut Lightning) {
        let Some(table) = self.table(value, "lightning") else { return };
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "directions" => {
                    let DeValue::Array(items) = value.get_ref() else {
                        self.wrong_type(value, "lightning.directions", "an array of two directions");
                        continue;
                    };
                    if items.len() != 2 {
                        self.error(
                            value.span(),
                            format!("`lightning.directions` needs 2 directions, found {}", items.len()),
                        )
                        .hint = Some("one towards the far flash at an angle, one straight up".into());
                        continue;
                    }
                    let a = self.direction(&items[0], "lightning.directions[0]");
                    let b = self.direction(&items[1], "lightning.directions[1]");
                    if let (Some(a), Some(b)) = (a, b) {
                        l.directions = [a, b];
                    }
                }
                "opacity_bias" => {
                    l.opacity_bias = self.ranged(value, "lightning.opacity_bias", 0.0, 1.0, false).unwrap_or(0.0)
                }
                "keys" => {
                    let keys = self.array_of_tables(value, "lightning.keys", |cx, t, span| cx.lightning_key(t, span));
                    self.check_sorted(keys.iter().map(|k| (k.0.time, k.1.clone())), "lightning key");
                    l.keys = keys.into_iter().map(|k| k.0).collect();
                }
                other => self.unknown_key(key, other, "in [lightning]", &["directions", "opacity_bias", "keys"]),
            }
        }
    }

    fn lightning_key(&mut self, table: &DeTable, span: Range<usize>) -> Option<(LightningKey, Range<usize>)> {
        let (mut time, mut brightness) = (None, None);
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "time" => time = self.ranged(value, "lightning.keys.time", 0.0, f64::INFINITY, false),
                "brightness" => brightness = self.non_negative::<2>(value, "lightning.keys.brightness"),
                other => self.unknown_key(key, other, "in [[lightning.keys]]", &["time", "brightness"]),
            }
        }
        match (time, brightness) {
            (Some(time), Some(brightness)) => Some((LightningKey { time, brightness }, span)),
            _ => {
                if !table.contains_key("time") || !table.contains_key("brightness") {
                    self.error(span, "a lightning key needs `time` and `brightness = [channel 0, channel 1]`");
                }
                None
            }
        }
    }

    fn fog(&mut self, value: &Value, f: &mut Fog) {
        let Some(table) = self.table(value, "fog") else { return };
        f.enabled = true;
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "enabled" => f.enabled = self.boolean(value, "fog.enabled").unwrap_or(true),
                "color" => f.color = self.non_negative::<3>(value, "fog.color").unwrap_or(f.color),
                "start" => f.start = self.ranged(value, "fog.start", 0.0, f64::INFINITY, false).unwrap_or(f.start),
                "end" => f.end = self.ranged(value, "fog.end", 0.0, f64::INFINITY, false).unwrap_or(f.end),
                "max" => f.max = self.ranged(value, "fog.max", 0.0, 1.0, false).unwrap_or(f.max),
                "glow" => f.glow = self.ranged(value, "fog.glow", 0.0, 16.0, false).unwrap_or(f.glow),
                other => self.unknown_key(key, other, "in [fog]", &["enabled", "color", "start", "end", "max", "glow"]),
            }
        }
        if f.start > f.end {
            self.error(value.span(), format!("`fog.start` ({}) is beyond `fog.end` ({})", f.start, f.end)).hint =
                Some("fog grows from `start` to `end`; they may be equal".into());
        }
    }

    /// `[effects.NAME]` tables: each turns an effect on, its keys override parameters, and
    /// `[[effects.NAME.keys]]` keyframe them. Types are checked against the effect later.
    fn effects(&mut self, value: &Value) -> Vec<EffectUse> {
        let Some(table) = self.table(value, "effects") else { return Vec::new() };
        let mut out = Vec::new();
        for (key, value) in table.iter() {
            let name = key.get_ref().to_string();
            let span = key.span();
            if let DeValue::Boolean(_) = value.get_ref() {
                self.error(key.span().start..value.span().end, format!("`effects.{name}` is a boolean")).hint =
                    Some(format!(
                        "effects are turned on by name: write [effects.{name}] (with its parameter overrides), \
                     and leave it out to turn it off"
                    ));
                continue;
            }
            let Some(t) = self.table(value, &format!("effects.{name}")) else { continue };
            let mut use_ = PendingUse { name: name.clone(), span, params: Vec::new(), keys: Vec::new() };
            for (k, v) in t.iter() {
                if k.get_ref() == "keys" {
                    let DeValue::Array(items) = v.get_ref() else {
                        self.wrong_type(
                            v,
                            &format!("effects.{name}.keys"),
                            "an array of tables, [[effects.NAME.keys]]",
                        );
                        continue;
                    };
                    for item in items.iter() {
                        let Some(kt) = self.table(item, &format!("effects.{name}.keys[]")) else { continue };
                        let mut time = None;
                        let mut values = Vec::new();
                        for (kk, kv) in kt.iter() {
                            if kk.get_ref() == "time" {
                                time = self.ranged(kv, &format!("effects.{name}.keys.time"), 0.0, 1e6, false);
                            } else if let Some(sv) =
                                self.scene_value(kv, &format!("effects.{name}.keys.{}", kk.get_ref()))
                            {
                                values.push((kk.get_ref().to_string(), sv, kk.span().start..kv.span().end));
                            }
                        }
                        match time {
                            Some(time) => use_.keys.push((EffectKey { time, values }, item.span())),
                            None if !kt.contains_key("time") => {
                                self.error(item.span(), format!("a key of effect `{name}` has no `time`")).hint = Some(
                                    "each [[effects.NAME.keys]] gives a `time` in seconds and the values at it".into(),
                                );
                            }
                            None => {}
                        }
                    }
                } else if let Some(sv) = self.scene_value(v, &format!("effects.{name}.{}", k.get_ref())) {
                    use_.params.push((k.get_ref().to_string(), sv, k.span().start..v.span().end));
                }
            }
            self.check_sorted(use_.keys.iter().map(|(k, s)| (k.time, s.clone())), &format!("effects.{name}.key"));
            out.push(EffectUse {
                name: use_.name,
                span: use_.span,
                params: use_.params,
                keys: use_.keys.into_iter().map(|(k, _)| k).collect(),
            });
        }
        out
    }

    fn scene_value(&mut self, v: &Value, what: &str) -> Option<SceneValue> {
        let value = match v.get_ref() {
            DeValue::Boolean(b) => SceneValue::Bool(*b),
            DeValue::Integer(i) => SceneValue::Int(i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok()?),
            DeValue::Float(_) => SceneValue::Float(number_of(v).filter(|x| x.is_finite())?),
            DeValue::String(s) => SceneValue::Text(s.to_string()),
            DeValue::Array(items) => {
                let nums: Option<Vec<f64>> = items.iter().map(|i| number_of(i).filter(|x| x.is_finite())).collect();
                match nums {
                    Some(n) if !n.is_empty() => SceneValue::Numbers(n),
                    _ => {
                        self.wrong_type(v, what, "finite numbers");
                        return None;
                    }
                }
            }
            DeValue::Table(t) => {
                let (mut object, mut offset) = (None, [0.0; 3]);
                for (key, value) in t.iter() {
                    match key.get_ref().as_ref() {
                        "follow" => object = Some(self.string(value, &format!("{what}.follow"))?),
                        "offset" => offset = self.numbers::<3>(value, &format!("{what}.offset"))?.map(f64::from),
                        other => {
                            self.unknown_key(key, other, &format!("in `{what}`"), &["follow", "offset"]);
                            return None;
                        }
                    }
                }
                let Some(object) = object else {
                    self.error(v.span(), format!("`{what}` is a table without `follow`")).hint = Some(
                        "a vec3 parameter can follow an object: `{ follow = \"taxi\", offset = [0, 1, 0] }`".into(),
                    );
                    return None;
                };
                SceneValue::Follow { object: object.to_string(), offset }
            }
            _ => {
                self.wrong_type(v, what, "a number, numbers or a boolean");
                return None;
            }
        };
        Some(value)
    }
}

/// An effect use while its keys still carry their spans for the order check.
struct PendingUse {
    name: String,
    span: Range<usize>,
    params: Vec<(String, SceneValue, Range<usize>)>,
    keys: Vec<(EffectKey, Range<usize>)>,
}

const OBJECT_KEYS: [&str; 15] = [
    "name",
    "mesh",
    "material",
    "features",
    "switchable",
    "position",
    "rotation",
    "scale",
    "lightmap",
    "lightning_lightmap",
    "lightning_mix",
    "params",
    "keys",
    "casts_shadow",
    "reflector",
];

fn kind_name(kind: LightKind) -> &'static str {
    match kind {
        LightKind::Directional => "directional",
        LightKind::Point => "point",
        LightKind::Spot => "spot",
    }
}

fn number_of(v: &Value) -> Option<f64> {
    match v.get_ref() {
        DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
        DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok().map(|x| x as f64),
        _ => None,
    }
}

fn normalize(v: [f32; 3]) -> [f32; 3] {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / len, v[1] / len, v[2] / len]
}
