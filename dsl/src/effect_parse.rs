//! Parsing and validation of effect files into [`Effect`], with the same front end as
//! materials and scenes: `toml`'s spanned document parser, every key known, every problem a
//! [`Diagnostic`] at the author's line with a hint, all problems of a file collected.
//!
//! What one file can check is checked here (types, ranges, kinds, that `when` names a bool
//! parameter and `params` names parameters of the effect). What needs the other effects and
//! the material library (that a read resource is written somewhere, that a material exists and
//! has the right domain, formats between writer and reader) is [`crate::frame`]'s. The shape:
//!
//! ```toml
//! [effect]                 # description, stage, checks
//! [params]                 # name = { type, default, range, doc }
//! [targets.NAME]           # format, size, mips, layers, cube, persistent, history, output, fallback
//! [buffers.NAME]           # element, count, persistent, history
//! [[passes]]               # name, kind, material, material_pass, view, threads, when,
//!                          # reads, writes, inputs, clear, params
//! ```

use std::borrow::Cow;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::diagnostic::{parse_toml, Diagnostic, Diagnostics, SourceFile};
use crate::effect::*;
use crate::parse::{closest, is_identifier};

type Key<'i> = Spanned<Cow<'i, str>>;
type Value<'i> = Spanned<DeValue<'i>>;

/// The suffix that marks an effect file among a library's material files.
pub const EFFECT_SUFFIX: &str = ".effect.toml";

/// The material passes a `scene` pass can draw.
pub const SCENE_MATERIAL_PASSES: [&str; 5] = ["main", "depth", "transparent", "reflection", "refraction"];

const PASS_KEYS: [&str; 21] = [
    "name",
    "kind",
    "material",
    "material_pass",
    "view",
    "threads",
    "buffer",
    "features",
    "repeat",
    "loop",
    "args",
    "optional",
    "outputs",
    "swap",
    "when",
    "reads",
    "writes",
    "inputs",
    "clear",
    "params",
    "update",
];

/// The effect's name: its file name without `.effect.toml`.
pub fn effect_name(file_name: &str) -> String {
    let base = Path::new(file_name).file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    base.strip_suffix(EFFECT_SUFFIX).unwrap_or(&base).to_owned()
}

/// Parse and validate one effect file.
pub fn parse_effect(file: Arc<SourceFile>) -> Result<Effect, Diagnostics> {
    let doc = parse_toml(&file, "effect", "an effect needs at least an [effect] table and one [[passes]]")
        .map_err(Diagnostics::from)?;
    let mut cx = Cx { file: file.clone(), diags: Diagnostics::default(), invalid_params: Vec::new() };
    let name = effect_name(&file.name);
    if !is_identifier(&name) {
        cx.error(0..0, format!("effect name `{name}` (from the file name) is not an identifier")).hint =
            Some("name the file `<name>.effect.toml` with lower-case letters, digits and `_`".into());
    }
    let mut effect = Effect {
        name,
        file: file.clone(),
        description: None,
        stage: EffectStage::Post,
        checks: Vec::new(),
        params: Vec::new(),
        targets: Vec::new(),
        buffers: Vec::new(),
        passes: Vec::new(),
    };
    let root = doc.get_ref();
    let mut passes = None;
    let mut header = false;
    for (key, value) in root.iter() {
        match key.get_ref().as_ref() {
            "effect" => {
                header = true;
                cx.header(value, &mut effect);
            }
            "params" => effect.params = cx.params(value),
            "targets" => effect.targets = cx.named_tables(value, "targets", |cx, n, t, s| cx.target(n, t, s)),
            "buffers" => effect.buffers = cx.named_tables(value, "buffers", |cx, n, t, s| cx.buffer(n, t, s)),
            "passes" => passes = Some(value),
            other => {
                cx.unknown_key(key, other, "at the top level", &["effect", "params", "targets", "buffers", "passes"])
            }
        }
    }
    if !header {
        cx.error(0..0, "missing [effect] table").hint =
            Some("start the file with [effect], giving at least `description` and `stage`".into());
    }
    if let Some(value) = passes {
        effect.passes = cx.passes(value, &effect);
    } else if effect.checks.is_empty() {
        cx.error(0..0, "the effect has no [[passes]]").hint =
            Some("add [[passes]] tables with `name`, `kind`, and what each reads and writes".into());
    }
    for (i, t) in effect.targets.iter().enumerate() {
        if effect.buffers.iter().any(|b| b.name == t.name) || effect.targets[..i].iter().any(|o| o.name == t.name) {
            cx.error(t.span.clone(), format!("resource `{}` is declared twice", t.name));
        }
    }
    for b in &effect.buffers {
        for p in b.count.params() {
            cx.check_param_type(&effect, p, &[EffectParamType::Int], b.span.clone(), "a buffer's `count`");
        }
    }
    for t in &effect.targets {
        if let Some(p) = &t.size_param {
            if effect.param(p).is_none() {
                cx.error(t.span.clone(), format!("unknown size `{p}` of target `{}`", t.name)).hint = Some(
                    "a size is \"output\", \"half\", \"quarter\", { divide = N }, [width, height] or an int parameter's name".into(),
                );
            } else {
                cx.check_param_type(&effect, p, &[EffectParamType::Int], t.span.clone(), "a target's `size`");
            }
        }
    }
    if cx.diags.is_empty() {
        Ok(effect)
    } else {
        Err(cx.diags)
    }
}

struct Cx {
    file: Arc<SourceFile>,
    diags: Diagnostics,
    /// Parameters declared under [params] whose declaration was wrong (already reported): a
    /// pass naming one is not told the parameter does not exist.
    invalid_params: Vec<String>,
}

impl Cx {
    fn error(&mut self, span: Range<usize>, message: impl Into<String>) -> &mut Diagnostic {
        self.diags.push(Diagnostic::at(&self.file, span, message));
        self.diags.0.last_mut().expect("just pushed")
    }

    fn unknown_key(&mut self, key: &Key, name: &str, place: &str, known: &[&str]) {
        let hint = match closest(name, known) {
            Some(best) => format!("did you mean `{best}`? {place} takes: {}", known.join(", ")),
            None => format!("{place} takes: {}", known.join(", ")),
        };
        let place_words = if place == "at the top level" { place.to_owned() } else { format!("in {place}") };
        let d = self.error(key.span(), format!("unknown key `{name}` {place_words}"));
        d.label = Some("not a key of the effect language".into());
        d.hint = Some(hint.replace("at the top level takes", "an effect file takes"));
    }

    fn wrong_type(&mut self, value: &Value, what: &str, expected: &str) {
        self.error(value.span(), format!("`{what}` must be {expected}, found {}", value.get_ref().type_str())).label =
            Some(format!("expected {expected}"));
    }

    fn table<'a, 'i>(&mut self, value: &'a Value<'i>, what: &str) -> Option<&'a DeTable<'i>> {
        match value.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => {
                self.wrong_type(value, what, "a table");
                None
            }
        }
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

    fn identifier(&mut self, value: &Value, what: &str) -> Option<String> {
        let s = self.string(value, what)?;
        if !is_identifier(&s) {
            self.error(value.span(), format!("`{what}` is `{s}`, which is not an identifier")).hint =
                Some("use lower-case letters, digits and `_`, starting with a letter".into());
            return None;
        }
        Some(s)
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

    fn positive(&mut self, value: &Value, what: &str, max: u64) -> Option<u32> {
        match integer_of(value) {
            Some(n) if n >= 1 && n as u64 <= max => Some(n as u32),
            Some(n) => {
                self.error(value.span(), format!("`{what}` is {n}, but must be in [1, {max}]")).label =
                    Some("out of range".into());
                None
            }
            None => {
                self.wrong_type(value, what, "an integer");
                None
            }
        }
    }

    fn names(&mut self, value: &Value, what: &str) -> Vec<(String, Range<usize>)> {
        let DeValue::Array(items) = value.get_ref() else {
            self.wrong_type(value, what, "an array of resource names");
            return Vec::new();
        };
        let mut out: Vec<(String, Range<usize>)> = Vec::new();
        for item in items.iter() {
            if let Some(s) = self.string(item, &format!("{what}[]")) {
                if out.iter().any(|(o, _)| *o == s) {
                    self.error(item.span(), format!("`{s}` is listed twice in `{what}`"));
                } else {
                    out.push((s, item.span()));
                }
            }
        }
        out
    }

    fn header(&mut self, value: &Value, effect: &mut Effect) {
        let Some(table) = self.table(value, "effect") else { return };
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "description" => effect.description = self.string(value, "effect.description"),
                "stage" => {
                    if let Some(s) = self.string(value, "effect.stage") {
                        match EffectStage::ALL.into_iter().find(|x| x.name() == s) {
                            Some(stage) => effect.stage = stage,
                            None => {
                                self.error(value.span(), format!("unknown stage `{s}`")).hint =
                                    Some("expected one of: simulation, scene, post, display".into())
                            }
                        }
                    }
                }
                "checks" => {
                    for (check, span) in self.names(value, "effect.checks") {
                        if KNOWN_CHECKS.contains(&check.as_str()) {
                            effect.checks.push(check);
                        } else {
                            self.error(span, format!("unknown check `{check}`")).hint =
                                Some(format!("the runtime's named checks: {}", KNOWN_CHECKS.join(", ")));
                        }
                    }
                }
                other => self.unknown_key(key, other, "[effect]", &["description", "stage", "checks"]),
            }
        }
    }

    fn params(&mut self, value: &Value) -> Vec<EffectParam> {
        let Some(table) = self.table(value, "params") else { return Vec::new() };
        let mut out: Vec<EffectParam> = Vec::new();
        for (key, _) in table.iter() {
            self.invalid_params.push(key.get_ref().to_string());
        }
        for (key, value) in table.iter() {
            let name = key.get_ref().to_string();
            let span = key.span().start..value.span().end;
            if !is_identifier(&name) {
                self.error(key.span(), format!("parameter name `{name}` is not an identifier")).hint =
                    Some("use lower-case letters, digits and `_`, starting with a letter".into());
                continue;
            }
            if name == "keys" || name == "time" {
                self.error(key.span(), format!("`{name}` is reserved for keyframes")).hint =
                    Some("scenes keyframe parameters under [[effects.NAME.keys]] with a `time`".into());
                continue;
            }
            let what = format!("params.{name}");
            let Some(t) = self.table(value, &what) else { continue };
            let (mut ty, mut default, mut range, mut doc) = (None, None, None, None);
            for (k, v) in t.iter() {
                match k.get_ref().as_ref() {
                    "type" => {
                        if let Some(s) = self.string(v, &format!("{what}.type")) {
                            match EffectParamType::ALL.into_iter().find(|x| x.name() == s) {
                                Some(x) => ty = Some(x),
                                None => {
                                    self.error(v.span(), format!("unknown parameter type `{s}`")).hint =
                                        Some("expected one of: float, int, bool, vec2, vec3, vec4, color".into())
                                }
                            }
                        }
                    }
                    "default" => default = Some(v),
                    "range" => range = Some(v),
                    "doc" => doc = self.string(v, &format!("{what}.doc")),
                    other => self.unknown_key(k, other, &format!("`{what}`"), &["type", "default", "range", "doc"]),
                }
            }
            let Some(ty) = ty else {
                if !t.contains_key("type") {
                    self.error(span.clone(), format!("parameter `{name}` has no `type`")).hint =
                        Some("give it `type = \"float\"` (or int, bool, vec2, vec3, vec4, color)".into());
                }
                continue;
            };
            let range = match range {
                Some(v) => match numbers_of(v) {
                    Some(r) if r.len() == 2 && r[0] <= r[1] && ty != EffectParamType::Bool => Some((r[0], r[1])),
                    _ => {
                        self.error(v.span(), format!("`{what}.range` must be [low, high] with low <= high")).label =
                            Some("not a range".into());
                        continue;
                    }
                },
                None => None,
            };
            let Some(default_value) = default else {
                self.error(span.clone(), format!("parameter `{name}` has no `default`")).hint =
                    Some("every parameter needs a default, used when the scene does not set it".into());
                continue;
            };
            let Some(default) = self.value_of(ty, range, default_value, &format!("{what}.default")) else { continue };
            out.push(EffectParam { name, ty, default, range, doc, span });
        }
        self.invalid_params.retain(|n| !out.iter().any(|p| p.name == *n));
        out
    }

    /// A value of type `ty` (and within `range`) from TOML, or a diagnostic.
    fn value_of(&mut self, ty: EffectParamType, range: Option<(f64, f64)>, v: &Value, what: &str) -> Option<Vec<f64>> {
        let values = parameter_value(ty, v);
        let Some(values) = values else {
            let expected = match ty {
                EffectParamType::Float => "a number".to_owned(),
                EffectParamType::Int => "an integer".to_owned(),
                EffectParamType::Bool => "a boolean".to_owned(),
                t => format!("an array of {} numbers", t.components()),
            };
            self.wrong_type(v, what, &expected);
            return None;
        };
        if let Some((lo, hi)) = range {
            if let Some(x) = values.iter().find(|x| **x < lo || **x > hi) {
                self.error(v.span(), format!("`{what}` is {x}, outside its range [{lo}, {hi}]")).label =
                    Some("out of range".into());
                return None;
            }
        }
        Some(values)
    }

    fn named_tables<T>(
        &mut self,
        value: &Value,
        what: &str,
        mut each: impl FnMut(&mut Self, String, &DeTable, Range<usize>) -> Option<T>,
    ) -> Vec<T> {
        let Some(table) = self.table(value, what) else { return Vec::new() };
        let mut out = Vec::new();
        for (key, value) in table.iter() {
            let name = key.get_ref().to_string();
            if !is_identifier(&name) {
                self.error(key.span(), format!("resource name `{name}` is not an identifier")).hint =
                    Some("use lower-case letters, digits and `_`, starting with a letter".into());
                continue;
            }
            let span = key.span().start..value.span().end;
            if let Some(t) = self.table(value, &format!("{what}.{name}")) {
                out.extend(each(self, name, t, span));
            }
        }
        out
    }

    fn target(&mut self, name: String, table: &DeTable, span: Range<usize>) -> Option<TargetDecl> {
        let what = format!("targets.{name}");
        let mut t = TargetDecl {
            name,
            format: TargetFormat::Rgba8,
            size: TargetSize::Output,
            mips: 1,
            layers: 1,
            cube: false,
            persistent: false,
            history: false,
            size_param: None,
            repeat: false,
            output: false,
            fallback: Fallback::Black,
            span: span.clone(),
        };
        let mut format = false;
        let mut ok = true;
        for (key, value) in table.iter() {
            let k = key.get_ref().as_ref();
            let field = format!("{what}.{k}");
            match k {
                "format" => {
                    if let Some(s) = self.string(value, &field) {
                        match TargetFormat::parse(&s) {
                            Some(f) => {
                                t.format = f;
                                format = true;
                            }
                            None => {
                                let names: Vec<&str> = TargetFormat::ALL.iter().map(|f| f.name()).collect();
                                let hint = match closest(&s, &names) {
                                    Some(b) => format!("did you mean `{b}`? formats: {}", names.join(", ")),
                                    None => format!("formats: {}", names.join(", ")),
                                };
                                self.error(value.span(), format!("unknown format `{s}`")).hint = Some(hint);
                                ok = false;
                            }
                        }
                    } else {
                        ok = false;
                    }
                }
                "size" => match value.get_ref() {
                    // A name that is no size: an int parameter's square, checked with the params.
                    DeValue::String(s) if !["output", "half", "quarter"].contains(&s.as_ref()) => {
                        t.size_param = Some(s.to_string());
                        t.size = TargetSize::Fixed(1, 1);
                    }
                    _ => match self.size(value, &field) {
                        Some(s) => t.size = s,
                        None => ok = false,
                    },
                },
                "mips" => t.mips = self.positive(value, &field, 16).unwrap_or(1),
                "layers" => t.layers = self.positive(value, &field, 2048).unwrap_or(1),
                "cube" => t.cube = self.boolean(value, &field).unwrap_or(false),
                "persistent" => t.persistent = self.boolean(value, &field).unwrap_or(false),
                "history" => t.history = self.boolean(value, &field).unwrap_or(false),
                "output" => t.output = self.boolean(value, &field).unwrap_or(false),
                "address" => match self.string(value, &field).as_deref() {
                    Some("clamp") => t.repeat = false,
                    Some("repeat") => t.repeat = true,
                    Some(other) => {
                        self.error(value.span(), format!("unknown address mode `{other}`")).hint =
                            Some("expected `clamp` (the default) or `repeat` (a map that tiles)".into());
                    }
                    None => {}
                },
                "fallback" => match self.string(value, &field).as_deref() {
                    Some("black") => t.fallback = Fallback::Black,
                    Some("white") => t.fallback = Fallback::White,
                    Some(other) => {
                        self.error(value.span(), format!("unknown fallback `{other}`")).hint =
                            Some("expected `black` or `white` (for a depth map: nothing occluded)".into());
                    }
                    None => {}
                },
                other => self.unknown_key(
                    key,
                    other,
                    &format!("`{what}`"),
                    &[
                        "format",
                        "size",
                        "mips",
                        "layers",
                        "cube",
                        "persistent",
                        "history",
                        "output",
                        "fallback",
                        "address",
                    ],
                ),
            }
        }
        if !format {
            if ok {
                self.error(span, format!("target `{}` has no `format`", t.name)).hint =
                    Some("give it `format = \"rgb10a2\"` (or another of the formats in the book)".into());
            }
            return None;
        }
        if t.cube {
            if t.layers == 1 {
                t.layers = 6;
            }
            if t.layers % 6 != 0 {
                self.error(
                    t.span.clone(),
                    format!("cube target `{}` has {} layers, not a multiple of 6", t.name, t.layers),
                );
            }
        }
        if t.history && t.format.is_depth() {
            self.error(t.span.clone(), format!("depth target `{}` cannot keep a history", t.name));
        }
        ok.then_some(t)
    }

    fn size(&mut self, value: &Value, what: &str) -> Option<TargetSize> {
        match value.get_ref() {
            DeValue::String(s) => match s.as_ref() {
                "output" => Some(TargetSize::Output),
                "half" => Some(TargetSize::Divided(2)),
                "quarter" => Some(TargetSize::Divided(4)),
                other => {
                    self.error(value.span(), format!("unknown size `{other}`")).hint =
                        Some("a size is \"output\", \"half\", \"quarter\", { divide = N } or [width, height]".into());
                    None
                }
            },
            DeValue::Array(_) => match numbers_of(value).as_deref() {
                Some([w, h]) if *w >= 1.0 && *h >= 1.0 && *w <= 16384.0 && *h <= 16384.0 && w.fract() == 0.0 => {
                    Some(TargetSize::Fixed(*w as u32, *h as u32))
                }
                _ => {
                    self.error(value.span(), format!("`{what}` must be [width, height], each in [1, 16384]"));
                    None
                }
            },
            DeValue::Table(t) => {
                let divide = t.get("divide");
                match (divide, t.len()) {
                    (Some(d), 1) => self.positive(d, &format!("{what}.divide"), 64).map(TargetSize::Divided),
                    _ => {
                        self.error(value.span(), format!("`{what}` as a table takes only `divide`"));
                        None
                    }
                }
            }
            _ => {
                self.wrong_type(value, what, "a size name, [width, height] or { divide = N }");
                None
            }
        }
    }

    fn buffer(&mut self, name: String, table: &DeTable, span: Range<usize>) -> Option<BufferDecl> {
        let what = format!("buffers.{name}");
        let (mut element, mut count) = (None, None);
        let mut element_span = span.clone();
        let (mut persistent, mut history) = (false, false);
        for (key, value) in table.iter() {
            let k = key.get_ref().as_ref();
            let field = format!("{what}.{k}");
            match k {
                "element" => {
                    element = self.string(value, &field);
                    element_span = value.span();
                }
                "count" => {
                    let one = |v: &Value| match v.get_ref() {
                        DeValue::String(s) => Some(Count::Param(s.to_string())),
                        _ => match integer_of(v) {
                            Some(n) if n >= 1 => Some(Count::Fixed(n as u64)),
                            _ => None,
                        },
                    };
                    count = match value.get_ref() {
                        DeValue::Array(items) if !items.is_empty() => {
                            items.iter().map(one).collect::<Option<Vec<_>>>().map(Count::Product)
                        }
                        _ => one(value),
                    };
                    if count.is_none() {
                        self.wrong_type(
                            value,
                            &field,
                            "a positive integer, an int parameter's name, or an array of them (their product)",
                        );
                    }
                }
                "persistent" => persistent = self.boolean(value, &field).unwrap_or(false),
                "history" => history = self.boolean(value, &field).unwrap_or(false),
                other => {
                    self.unknown_key(key, other, &format!("`{what}`"), &["element", "count", "persistent", "history"])
                }
            }
        }
        match (element, count) {
            (Some(element), Some(count)) => {
                Some(BufferDecl { name, element, count, persistent, history, stride: 0, element_span, span })
            }
            (None, _) => {
                self.error(span, format!("buffer `{name}` has no `element`")).hint =
                    Some("name the struct of the include library each element is".into());
                None
            }
            (_, None) => {
                if !table.contains_key("count") {
                    self.error(span, format!("buffer `{name}` has no `count`"));
                }
                None
            }
        }
    }

    fn check_param_type(
        &mut self,
        effect: &Effect,
        name: &str,
        types: &[EffectParamType],
        span: Range<usize>,
        what: &str,
    ) -> bool {
        let names: Vec<&str> = effect.params.iter().map(|p| p.name.as_str()).collect();
        match effect.param(name) {
            Some(p) if types.contains(&p.ty) => true,
            Some(p) => {
                let wanted: Vec<&str> = types.iter().map(|t| t.name()).collect();
                let fitting: Vec<&str> =
                    effect.params.iter().filter(|p| types.contains(&p.ty)).map(|p| p.name.as_str()).collect();
                let hint = if fitting.is_empty() {
                    format!("declare a {} parameter under [params] for it", wanted.join(" or "))
                } else {
                    format!("the effect's {} parameters: {}", wanted.join(" or "), fitting.join(", "))
                };
                self.error(
                    span,
                    format!(
                        "{what} names parameter `{name}`, {}; it needs {}",
                        article(p.ty.name()),
                        article(&wanted.join(" or "))
                    ),
                )
                .hint = Some(hint);
                false
            }
            None if self.invalid_params.iter().any(|n| n == name) => false,
            None => {
                let d = self.error(span, format!("{what} names `{name}`, which is not a parameter of the effect"));
                d.hint = Some(match closest(name, &names) {
                    Some(b) => format!("did you mean `{b}`?"),
                    None if names.is_empty() => "declare it under [params]".to_owned(),
                    None => format!("the effect's parameters: {}", names.join(", ")),
                });
                false
            }
        }
    }

    fn passes(&mut self, value: &Value, effect: &Effect) -> Vec<EffectPass> {
        let DeValue::Array(items) = value.get_ref() else {
            self.wrong_type(value, "passes", "an array of tables, written [[passes]]");
            return Vec::new();
        };
        let mut out: Vec<EffectPass> = Vec::new();
        for item in items.iter() {
            let Some(table) = self.table(item, "passes[]") else { continue };
            if let Some(pass) = self.pass(table, item.span(), effect) {
                if let Some(first) = out.iter().find(|p| p.name == pass.name) {
                    let (line, _) = self.file.line_col(first.span.start);
                    self.error(pass.span.clone(), format!("two passes are named `{}`", pass.name)).hint =
                        Some(format!("the first is at line {line}; pass names are unique within an effect"));
                } else {
                    out.push(pass);
                }
            }
        }
        out
    }

    fn pass(&mut self, table: &DeTable, span: Range<usize>, effect: &Effect) -> Option<EffectPass> {
        let mut fields: Vec<(&str, &Value)> = Vec::new();
        for (key, value) in table.iter() {
            let k = key.get_ref().as_ref();
            match PASS_KEYS.iter().find(|x| **x == k) {
                Some(known) => fields.push((known, value)),
                None => self.unknown_key(key, k, "[[passes]]", &PASS_KEYS),
            }
        }
        let get = |k: &str| fields.iter().find(|(n, _)| *n == k).map(|(_, v)| *v);
        let Some(name_value) = get("name") else {
            self.error(span, "a pass has no `name`").hint = Some("give each [[passes]] a `name`".into());
            return None;
        };
        let name = self.identifier(name_value, "passes.name")?;
        let Some(kind_value) = get("kind") else {
            self.error(span, format!("pass `{name}` has no `kind`")).hint =
                Some(format!("a pass is of one kind: {}", PassKind::NAMES.join(", ")));
            return None;
        };
        let kind_name = self.string(kind_value, "passes.kind")?;
        let material = |cx: &mut Self| match get("material") {
            Some(v) => cx.identifier(v, "passes.material"),
            None => {
                cx.error(span.clone(), format!("{kind_name} pass `{name}` has no `material`")).hint =
                    Some(format!("name the {kind_name} material it runs"));
                None
            }
        };
        let mut allowed: Vec<&str> = vec!["name", "kind", "when", "reads", "writes", "params", "optional"];
        let kind = match kind_name.as_str() {
            "scene" => {
                allowed.extend(["material_pass", "view", "clear", "inputs", "args", "update"]);
                let material_pass = match get("material_pass") {
                    Some(v) => {
                        let s = self.string(v, "passes.material_pass")?;
                        if !SCENE_MATERIAL_PASSES.contains(&s.as_str()) {
                            self.error(v.span(), format!("a scene pass cannot draw material pass `{s}`")).hint =
                                Some(format!("expected one of: {}", SCENE_MATERIAL_PASSES.join(", ")));
                            return None;
                        }
                        s
                    }
                    None => {
                        self.error(span.clone(), format!("scene pass `{name}` has no `material_pass`")).hint =
                            Some(format!("the objects' pass it draws: {}", SCENE_MATERIAL_PASSES.join(", ")));
                        return None;
                    }
                };
                let view = match get("view") {
                    Some(v) => {
                        let s = self.string(v, "passes.view")?;
                        match View::ALL.into_iter().find(|x| x.name() == s) {
                            Some(view) => view,
                            None => {
                                let names: Vec<&str> = View::ALL.iter().map(|v| v.name()).collect();
                                self.error(v.span(), format!("unknown view `{s}`")).hint =
                                    Some(format!("the views a scene pass draws from: {}", names.join(", ")));
                                return None;
                            }
                        }
                    }
                    None => View::Camera,
                };
                PassKind::Scene { material_pass, view }
            }
            "fullscreen" => {
                allowed.extend(["material", "inputs", "clear", "features"]);
                PassKind::Fullscreen { material: material(self)? }
            }
            "compute" => {
                allowed
                    .extend(["material", "threads", "inputs", "features", "repeat", "loop", "args", "outputs", "swap"]);
                let material = material(self)?;
                let threads = match get("threads") {
                    Some(v) => self.threads(v, effect)?,
                    None => {
                        self.error(span.clone(), format!("compute pass `{name}` has no `threads`")).hint = Some(
                            "give the dispatch size: a number, [x, y], an int parameter or a target's name".into(),
                        );
                        return None;
                    }
                };
                PassKind::Compute { material, threads }
            }
            "particles" => {
                allowed.extend(["material", "buffer", "inputs", "clear", "features"]);
                let material = material(self)?;
                let buffer = match get("buffer") {
                    Some(v) => {
                        let b = self.identifier(v, "passes.buffer")?;
                        if effect.buffer(&b).is_none() && effect.target(&b).is_some() {
                            self.error(v.span(), format!("`{b}` is a target; a particles pass draws a buffer"));
                            return None;
                        }
                        b
                    }
                    None => {
                        self.error(span.clone(), format!("particles pass `{name}` has no `buffer`")).hint =
                            Some("name the storage buffer whose elements it draws, one quad each".into());
                        return None;
                    }
                };
                PassKind::Particles { material, buffer }
            }
            "copy" => PassKind::Copy,
            other => {
                let hint = match closest(other, &PassKind::NAMES) {
                    Some(b) => format!("did you mean `{b}`? the pass kinds: {}", PassKind::NAMES.join(", ")),
                    None => format!("the pass kinds: {}", PassKind::NAMES.join(", ")),
                };
                self.error(kind_value.span(), format!("unknown pass kind `{other}`")).hint = Some(hint);
                return None;
            }
        };
        for (k, v) in &fields {
            if !allowed.contains(k) {
                self.error(v.span(), format!("a {kind_name} pass takes no `{k}`")).hint =
                    Some(format!("a {kind_name} pass takes: {}", allowed.join(", ")));
            }
        }
        let when = match get("when") {
            Some(v) => {
                let p = self.string(v, "passes.when")?;
                let condition = match PassCondition::parse(&p) {
                    Ok(c) => c,
                    Err(message) => {
                        self.error(v.span(), message).hint = Some(
                            "`when` names a bool parameter, or compares an int one with a whole number: \
                             `when = \"passes >= 4\"`"
                                .to_owned(),
                        );
                        return None;
                    }
                };
                let ty = if condition.compare.is_some() { EffectParamType::Int } else { EffectParamType::Bool };
                if !self.check_param_type(effect, condition.param, &[ty], v.span(), "`when`") {
                    return None;
                }
                Some(p)
            }
            None => None,
        };
        let mut reads: Vec<ResourceUse> = get("reads")
            .map(|v| self.names(v, "passes.reads"))
            .unwrap_or_default()
            .into_iter()
            .map(|(r, s)| ResourceUse { binding: r.clone(), resource: r, clear: None, span: s })
            .collect();
        if let Some(v) = get("inputs") {
            if let Some(t) = self.table(v, "passes.inputs") {
                for (binding, res) in t.iter() {
                    let Some(resource) = self.string(res, &format!("passes.inputs.{}", binding.get_ref())) else {
                        continue;
                    };
                    let binding = binding.get_ref().to_string();
                    if reads.iter().any(|r| r.binding == binding) {
                        self.error(res.span(), format!("binding `{binding}` is fed twice"));
                        continue;
                    }
                    reads.push(ResourceUse { resource, binding, clear: None, span: res.span() });
                }
            }
        }
        let mut writes: Vec<ResourceUse> = get("writes")
            .map(|v| self.names(v, "passes.writes"))
            .unwrap_or_default()
            .into_iter()
            .map(|(r, s)| ResourceUse { binding: r.clone(), resource: r, clear: None, span: s })
            .collect();
        if writes.is_empty() && get("outputs").is_none() {
            self.error(span.clone(), format!("pass `{name}` writes nothing")).hint = Some(
                "list the targets or buffers it writes in `writes`; a pass that writes nothing does nothing".into(),
            );
            return None;
        }
        if let Some(v) = get("clear") {
            if let Some(t) = self.table(v, "passes.clear") {
                for (res_key, value) in t.iter() {
                    let res = res_key.get_ref().to_string();
                    let Some(w) = writes.iter_mut().find(|w| w.resource == res) else {
                        self.error(res_key.span(), format!("pass `{name}` clears `{res}`, which it does not write"))
                            .hint = Some(format!("list `{res}` in the pass's `writes`, or remove it from `clear`"));
                        continue;
                    };
                    match numbers_of(value).as_deref() {
                        Some([d]) => w.clear = Some([*d as f32; 4]),
                        Some([r, g, b, a]) => w.clear = Some([*r as f32, *g as f32, *b as f32, *a as f32]),
                        _ => {
                            self.error(value.span(), format!("`clear.{res}` must be [r, g, b, a] or one depth number"));
                        }
                    }
                }
            }
        }
        if matches!(kind, PassKind::Fullscreen { .. }) {
            // A fullscreen pass overwrites every pixel: clearing spares a load.
            for w in &mut writes {
                w.clear.get_or_insert([0.0; 4]);
            }
        }
        if kind == PassKind::Copy && (reads.len() != 1 || writes.len() != 1) {
            self.error(span.clone(), format!("copy pass `{name}` must read one target and write one"));
            return None;
        }
        let mut params = Vec::new();
        if let Some(v) = get("params") {
            if let Some(t) = self.table(v, "passes.params") {
                for (k, value) in t.iter() {
                    let p = match value.get_ref() {
                        DeValue::String(s) => {
                            if !self.check_param_type(
                                effect,
                                s,
                                &EffectParamType::ALL,
                                value.span(),
                                "a pass parameter",
                            ) {
                                continue;
                            }
                            PassParam::Param(s.to_string())
                        }
                        DeValue::Boolean(b) => PassParam::Const(vec![f64::from(u8::from(*b))]),
                        _ => match numbers_of(value) {
                            Some(n) if !n.is_empty() => PassParam::Const(n),
                            _ => {
                                self.wrong_type(
                                    value,
                                    &format!("passes.params.{}", k.get_ref()),
                                    "a number, numbers or a parameter name",
                                );
                                continue;
                            }
                        },
                    };
                    params.push((k.get_ref().to_string(), p, k.span().start..value.span().end));
                }
            }
        }
        let repeat = match get("repeat") {
            Some(v) => match v.get_ref() {
                DeValue::String(s) => self
                    .check_param_type(effect, s, &[EffectParamType::Int], v.span(), "`repeat`")
                    .then(|| Size::Param(s.to_string())),
                _ => match integer_of(v) {
                    Some(n) if (0..=1 << 16).contains(&n) => Some(Size::Fixed(n as u32)),
                    _ => {
                        self.wrong_type(v, "passes.repeat", "a count in [0, 65536] or an int parameter");
                        None
                    }
                },
            },
            None => None,
        };
        let rounds = match get("loop") {
            Some(v) => {
                let p = self.string(v, "passes.loop")?;
                self.check_param_type(effect, &p, &[EffectParamType::Int], v.span(), "`loop`").then_some(p)
            }
            None => None,
        };
        let mut args = Vec::new();
        if let Some(v) = get("args") {
            let items: Vec<&Value> = match v.get_ref() {
                DeValue::Array(items) => items.iter().collect(),
                _ => vec![v],
            };
            if items.len() > 4 {
                self.error(v.span(), "`passes.args` holds at most four values (`dispatch.args`)");
            }
            for item in items.into_iter().take(4) {
                match item.get_ref() {
                    DeValue::String(s) => {
                        if self.check_param_type(effect, s, &EffectParamType::ALL, item.span(), "`args`") {
                            args.push(PassParam::Param(s.to_string()));
                        }
                    }
                    _ => match number_of(item).filter(|x| x.is_finite()) {
                        Some(x) => args.push(PassParam::Const(vec![x])),
                        None => self.wrong_type(item, "passes.args", "a number or a parameter name"),
                    },
                }
            }
        }
        let optional_named = get("optional").map(|v| self.names(v, "passes.optional")).unwrap_or_default();
        for (o, at) in &optional_named {
            if !reads.iter().any(|r| r.resource == *o) {
                self.error(at.clone(), format!("pass `{name}` lists `{o}` as optional but does not read it")).hint =
                    Some("an optional resource is one of the pass's `reads` or `inputs`".into());
            }
        }
        let optional: Vec<String> = optional_named.into_iter().map(|(r, _)| r).collect();
        if let Some(v) = get("outputs") {
            if let Some(t) = self.table(v, "passes.outputs") {
                for (binding, res) in t.iter() {
                    let Some(resource) = self.string(res, &format!("passes.outputs.{}", binding.get_ref())) else {
                        continue;
                    };
                    let binding = binding.get_ref().to_string();
                    match writes.iter_mut().find(|w| w.resource == resource && w.binding == w.resource) {
                        Some(w) => w.binding = binding,
                        None => writes.push(ResourceUse { resource, binding, clear: None, span: res.span() }),
                    }
                }
            }
        }
        let swap_named = get("swap").map(|v| self.names(v, "passes.swap")).unwrap_or_default();
        for (sw, at) in &swap_named {
            if !writes.iter().any(|w| w.resource == *sw) {
                self.error(at.clone(), format!("pass `{name}` swaps `{sw}`, which it does not write")).hint =
                    Some("a pass swaps the history targets it writes (under `writes` or `outputs`)".into());
            }
        }
        let swap: Vec<String> = swap_named.into_iter().map(|(r, _)| r).collect();
        let mut features = Vec::new();
        if let Some(v) = get("features") {
            if let Some(t) = self.table(v, "passes.features") {
                for (axis, value) in t.iter() {
                    let text = match value.get_ref() {
                        DeValue::String(s) => s.to_string(),
                        DeValue::Boolean(b) => b.to_string(),
                        _ => {
                            self.wrong_type(value, &format!("passes.features.{}", axis.get_ref()), "an axis value");
                            continue;
                        }
                    };
                    features.push((axis.get_ref().to_string(), text, axis.span().start..value.span().end));
                }
            }
        }
        let update = match get("update") {
            None => Update::EveryFrame,
            Some(v) => {
                let s = self.string(v, "passes.update")?;
                let Some(update) = Update::parse(&s) else {
                    self.error(v.span(), format!("unknown update `{s}`")).hint =
                        Some(format!("a pass updates: {}", Update::NAMES.join(", ")));
                    return None;
                };
                if update == Update::OnChange {
                    if !matches!(kind, PassKind::Scene { view: View::Cube, .. }) {
                        self.error(
                            v.span(),
                            format!("pass `{name}` updates on change, which only a cube view's pass can"),
                        )
                        .hint = Some("a cube pass's `args` are its centre: it redraws when they move".into());
                        return None;
                    }
                    for w in &writes {
                        if effect.target(&w.resource).is_some_and(|t| !t.persistent) {
                            self.error(
                                w.span.clone(),
                                format!(
                                "pass `{name}` updates on change, so `{}` must keep what it drew from frame to frame",
                                w.resource
                            ),
                            )
                            .hint = Some(format!("add `persistent = true` to [targets.{}]", w.resource));
                            return None;
                        }
                    }
                }
                update
            }
        };
        Some(EffectPass {
            name,
            kind,
            when,
            reads,
            writes,
            params,
            repeat,
            rounds,
            args,
            swap,
            optional,
            features,
            update,
            span,
        })
    }

    fn threads(&mut self, v: &Value, effect: &Effect) -> Option<[Size; 2]> {
        let one = |cx: &mut Self, v: &Value| -> Option<Size> {
            match v.get_ref() {
                DeValue::String(s) if effect.param(s).is_some() => cx
                    .check_param_type(effect, s, &[EffectParamType::Int], v.span(), "`threads`")
                    .then(|| Size::Param(s.to_string())),
                DeValue::String(s) => Some(Size::Resource(s.to_string())),
                _ => match integer_of(v) {
                    Some(n) if (1..=1 << 24).contains(&n) => Some(Size::Fixed(n as u32)),
                    _ => {
                        cx.wrong_type(v, "passes.threads", "a positive integer, a parameter or a target name");
                        None
                    }
                },
            }
        };
        match v.get_ref() {
            DeValue::Array(items) if items.len() == 2 => {
                let mut it = items.iter();
                let x = one(self, it.next()?)?;
                let y = one(self, it.next()?)?;
                Some([x, y])
            }
            DeValue::Array(_) => {
                self.error(v.span(), "`passes.threads` as an array is [x, y]");
                None
            }
            DeValue::String(s) if effect.param(s).is_none() => Some([Size::Resource(s.to_string()), Size::Fixed(0)]),
            _ => Some([one(self, v)?, Size::Fixed(1)]),
        }
    }
}

/// `a float`, `an int`.
fn article(noun: &str) -> String {
    let vowel = noun.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {noun}", if vowel { "an" } else { "a" })
}

/// A TOML value as `ty`'s numbers, if it has that shape.
pub fn parameter_value(ty: EffectParamType, v: &Value) -> Option<Vec<f64>> {
    match ty {
        EffectParamType::Bool => match v.get_ref() {
            DeValue::Boolean(b) => Some(vec![f64::from(u8::from(*b))]),
            _ => None,
        },
        EffectParamType::Int => integer_of(v).map(|n| vec![n as f64]),
        EffectParamType::Float => number_of(v).filter(|x| x.is_finite()).map(|x| vec![x]),
        t => numbers_of(v).filter(|n| n.len() == t.components()),
    }
}

fn integer_of(v: &Value) -> Option<i64> {
    match v.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok(),
        _ => None,
    }
}

fn number_of(v: &Value) -> Option<f64> {
    match v.get_ref() {
        DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
        DeValue::Integer(_) => integer_of(v).map(|x| x as f64),
        _ => None,
    }
}

/// A number or an array of finite numbers.
fn numbers_of(v: &Value) -> Option<Vec<f64>> {
    match v.get_ref() {
        DeValue::Array(items) => items.iter().map(|i| number_of(i).filter(|x| x.is_finite())).collect(),
        _ => number_of(v).filter(|x| x.is_finite()).map(|x| vec![x]),
    }
}
