//! Parsing and validation of material files. The TOML is read with `toml`'s spanned document
//! parser so every key and value keeps its byte span; each table is then checked against the
//! keys it may hold, and every problem becomes a [`Diagnostic`] at the author's line. All
//! problems in a file are collected, not only the first.

use std::collections::HashSet;
use std::ops::Range;
use std::sync::Arc;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::diagnostic::{parse_toml, Diagnostic, Diagnostics, SourceFile};
use crate::material::*;

type Entry<'a, 'i> = (&'a Spanned<std::borrow::Cow<'i, str>>, &'a Spanned<DeValue<'i>>);

/// Parse and validate one material file. `known_modules` are the include modules that `uses`
/// may name.
pub fn parse_material(file: Arc<SourceFile>, known_modules: &[String]) -> Result<Material, Diagnostics> {
    let mut cx = Cx { file: file.clone(), diags: Diagnostics::default() };
    let doc = parse_toml(&file, "material", "a material needs at least a [material] table with `domain` and `passes`")
        .map_err(Diagnostics::from)?;
    let root = doc.get_ref();
    let stem =
        std::path::Path::new(&file.name).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();

    let mut header = None;
    let mut features = None;
    let mut excludes = None;
    let mut params = None;
    let mut blocks: [Option<Entry>; 3] = [None, None, None];
    for entry in root.iter() {
        match entry.0.get_ref().as_ref() {
            "material" => header = Some(entry),
            "features" => features = Some(entry),
            "exclude" => excludes = Some(entry),
            "params" => params = Some(entry),
            "vertex" => blocks[0] = Some(entry),
            "fragment" => blocks[1] = Some(entry),
            "compute" => blocks[2] = Some(entry),
            other => cx.unknown_key(
                entry.0,
                other,
                "at the top level",
                &["material", "features", "exclude", "params", "vertex", "fragment", "compute"],
            ),
        }
    }

    let Some(header) = header else {
        cx.diags.push(
            Diagnostic::at(&file, 0..0, "missing [material] table")
                .with_hint("start the file with [material], giving `domain` and `passes`"),
        );
        return Err(cx.diags);
    };
    let header = cx.material_header(header, &stem);
    let header_passes: Vec<Pass> = header.as_ref().map(|h| h.passes.clone()).unwrap_or_default();
    let axes = features.map(|f| cx.features(f, &header_passes)).unwrap_or_default();
    let param_list = params.map(|p| cx.params(p)).unwrap_or_default();
    let code_blocks: Vec<Option<(CodeBlock, Option<[u32; 3]>)>> =
        blocks.iter().enumerate().map(|(i, b)| b.and_then(|b| cx.code_block(b, i == 2, known_modules))).collect();

    let present = [blocks[0].is_some(), blocks[1].is_some(), blocks[2].is_some()];
    let Some(header) = header else { return Err(cx.diags) };
    let exclusions = excludes.map(|e| cx.exclusions(e, &axes, &header.passes)).unwrap_or_default();

    let mut blocks = code_blocks.into_iter();
    let vertex = blocks.next().flatten().map(|b| b.0);
    let fragment = blocks.next().flatten().map(|b| b.0);
    let compute = blocks.next().flatten();
    let local_size = compute.as_ref().and_then(|c| c.1).unwrap_or([8, 8, 1]);
    let compute = compute.map(|c| c.0);

    // Which code blocks a domain takes, and which it needs.
    let domain = header.domain;
    let blocks_span = header.domain_span.clone();
    match domain {
        Domain::Compute => {
            if !present[2] {
                cx.diags.push(
                    Diagnostic::at(&file, blocks_span.clone(), "a compute material needs a [compute] block")
                        .with_hint("add [compute] with `code` defining `void kernel(uvec3 id)`"),
                );
            }
            for (name, b) in [("vertex", present[0]), ("fragment", present[1])] {
                if b {
                    cx.diags.push(Diagnostic::at(
                        &file,
                        blocks_span.clone(),
                        format!("a compute material cannot have a [{name}] block"),
                    ));
                }
            }
        }
        _ => {
            if present[2] {
                cx.diags.push(Diagnostic::at(
                    &file,
                    blocks_span.clone(),
                    format!("a {} material cannot have a [compute] block", domain.name()),
                ));
            }
            if !present[1] {
                cx.diags.push(
                    Diagnostic::at(
                        &file,
                        blocks_span.clone(),
                        format!("a {} material needs a [fragment] block", domain.name()),
                    )
                    .with_hint(format!("its code defines `{}`", entry_point_signature(domain))),
                );
            }
            if domain == Domain::Fullscreen && present[0] {
                cx.diags.push(Diagnostic::at(
                    &file,
                    blocks_span.clone(),
                    "a fullscreen material has no [vertex] block: its vertex stage is the full-screen triangle",
                ));
            }
        }
    }
    for p in &param_list {
        if matches!(p.ty, ParamType::Image2d { .. }) && domain != Domain::Compute {
            cx.diags.push(Diagnostic::at(
                &file,
                p.span.clone(),
                format!("parameter `{}`: image2d is only allowed in compute materials", p.name),
            ));
        }
    }

    if !cx.diags.is_empty() {
        return Err(cx.diags);
    }
    Ok(Material {
        name: header.name,
        file,
        domain,
        passes: header.passes,
        passes_span: header.passes_span,
        blend: header.blend,
        description: header.description,
        budget: header.budget,
        budget_span: header.budget_span,
        axes,
        exclusions,
        params: param_list,
        vertex,
        fragment,
        compute,
        local_size,
    })
}

/// The function a domain's fragment (or compute) code must define.
pub fn entry_point_signature(domain: Domain) -> &'static str {
    match domain {
        Domain::Surface => "SurfaceOut surface(SurfaceIn s)",
        Domain::Particle => "ParticleOut particle(ParticleIn p)",
        Domain::Fullscreen => "vec4 fullscreen(FullscreenIn f)",
        Domain::Compute => "void kernel(uvec3 id)",
    }
}

struct Header {
    name: String,
    domain: Domain,
    domain_span: Range<usize>,
    passes: Vec<Pass>,
    passes_span: Range<usize>,
    blend: Blend,
    description: Option<String>,
    budget: u64,
    budget_span: Option<Range<usize>>,
}

struct Cx {
    file: Arc<SourceFile>,
    diags: Diagnostics,
}

impl Cx {
    fn error(&mut self, span: Range<usize>, message: impl Into<String>) -> &mut Diagnostic {
        self.diags.push(Diagnostic::at(&self.file, span, message));
        self.diags.0.last_mut().expect("just pushed")
    }

    fn unknown_key(&mut self, key: &Spanned<std::borrow::Cow<str>>, name: &str, place: &str, known: &[&str]) {
        let hint = match closest(name, known) {
            Some(best) => format!("did you mean `{best}`? {} takes: {}", place_noun(place), known.join(", ")),
            None => format!("{} takes: {}", place_noun(place), known.join(", ")),
        };
        let d = self.error(key.span(), format!("unknown key `{name}` {place}"));
        d.label = Some("not a key of the material language".into());
        d.hint = Some(hint);
    }

    fn table<'a, 'i>(&mut self, entry: Entry<'a, 'i>, what: &str) -> Option<&'a DeTable<'i>> {
        match entry.1.get_ref() {
            DeValue::Table(t) => Some(t),
            other => {
                let d = self.error(entry.1.span(), format!("`{what}` must be a table, found {}", other.type_str()));
                d.hint = Some(format!("write it as [{what}]"));
                None
            }
        }
    }

    fn string<'a>(&mut self, value: &'a Spanned<DeValue>, what: &str) -> Option<&'a str> {
        match value.get_ref() {
            DeValue::String(s) => Some(s.as_ref()),
            other => {
                self.error(value.span(), format!("`{what}` must be a string, found {}", other.type_str())).label =
                    Some("expected a string".into());
                None
            }
        }
    }

    fn material_header(&mut self, entry: Entry, stem: &str) -> Option<Header> {
        let table = self.table(entry, "material")?;
        let mut name = stem.to_string();
        let mut domain = None;
        let mut passes = None;
        let mut blend = Blend::Opaque;
        let mut description = None;
        let mut budget = DEFAULT_MATERIAL_BUDGET;
        let mut budget_span = None;
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "name" => {
                    if let Some(s) = self.string(value, "material.name") {
                        if is_identifier(s) {
                            name = s.to_string();
                        } else {
                            self.error(value.span(), format!("material name `{s}` is not an identifier")).hint =
                                Some("use lower-case letters, digits and `_`, starting with a letter".into());
                        }
                    }
                }
                "domain" => {
                    if let Some(s) = self.string(value, "material.domain") {
                        match Domain::parse(s) {
                            Some(d) => domain = Some((d, value.span())),
                            None => {
                                let d = self.error(value.span(), format!("unknown domain `{s}`"));
                                d.hint = Some("expected one of: surface, particle, fullscreen, compute".into());
                            }
                        }
                    }
                }
                "passes" => passes = Some(value),
                "blend" => {
                    if let Some(s) = self.string(value, "material.blend") {
                        match Blend::parse(s) {
                            Some(b) => blend = b,
                            None => {
                                self.error(value.span(), format!("unknown blend mode `{s}`")).hint =
                                    Some("expected one of: opaque, alpha, additive".into());
                            }
                        }
                    }
                }
                "description" => description = self.string(value, "material.description").map(str::to_string),
                "budget" => match value.get_ref() {
                    DeValue::Integer(i) => match i.as_str().parse::<u64>() {
                        Ok(b) if b > 0 => {
                            budget = b;
                            budget_span = Some(value.span());
                        }
                        _ => {
                            self.error(value.span(), "`budget` must be a positive integer");
                        }
                    },
                    other => {
                        self.error(value.span(), format!("`budget` must be an integer, found {}", other.type_str()));
                    }
                },
                other => self.unknown_key(
                    key,
                    other,
                    "in [material]",
                    &["name", "domain", "passes", "blend", "description", "budget"],
                ),
            }
        }
        let Some((domain, domain_span)) = domain else {
            if !self.diags.0.iter().any(|d| d.message.starts_with("unknown domain")) {
                self.error(entry.0.span(), "[material] has no `domain`").hint =
                    Some("add `domain = \"surface\"` (or particle, fullscreen, compute)".into());
            }
            return None;
        };
        let (passes, passes_span) = match passes {
            None => {
                // Single-pass domains default to their one pass.
                let allowed = domain.allowed_passes();
                if allowed.len() == 1 {
                    (allowed.to_vec(), domain_span.clone())
                } else {
                    self.error(entry.0.span(), "[material] has no `passes`").hint = Some(format!(
                        "a {} material lists the passes it takes part in, from: {}",
                        domain.name(),
                        pass_names(allowed)
                    ));
                    return None;
                }
            }
            Some(value) => (self.passes(value, domain)?, value.span()),
        };
        Some(Header { name, domain, domain_span, passes, passes_span, blend, description, budget, budget_span })
    }

    fn passes(&mut self, value: &Spanned<DeValue>, domain: Domain) -> Option<Vec<Pass>> {
        let DeValue::Array(items) = value.get_ref() else {
            self.error(
                value.span(),
                format!("`passes` must be an array of strings, found {}", value.get_ref().type_str()),
            );
            return None;
        };
        if items.is_empty() {
            self.error(value.span(), "`passes` is empty").hint = Some(format!(
                "a {} material takes part in at least one of: {}",
                domain.name(),
                pass_names(domain.allowed_passes())
            ));
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        for item in items.iter() {
            let Some(s) = self.string(item, "passes[]") else {
                ok = false;
                continue;
            };
            match Pass::parse(s) {
                Some(p) if domain.allowed_passes().contains(&p) => {
                    if out.contains(&p) {
                        self.error(item.span(), format!("pass `{s}` is listed twice"));
                        ok = false;
                    } else {
                        out.push(p);
                    }
                }
                _ => {
                    self.error(item.span(), format!("unknown pass `{s}` for a {} material", domain.name())).hint =
                        Some(format!("expected one of: {}", pass_names(domain.allowed_passes())));
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }

    fn features(&mut self, entry: Entry, material_passes: &[Pass]) -> Vec<Axis> {
        let Some(table) = self.table(entry, "features") else { return Vec::new() };
        let mut axes = Vec::new();
        for (key, value) in table.iter() {
            let name = key.get_ref().as_ref();
            if !is_identifier(name) {
                self.error(key.span(), format!("axis name `{name}` is not an identifier")).hint =
                    Some("use lower-case letters, digits and `_`, starting with a letter".into());
                continue;
            }
            if RESERVED_AXES.contains(&name) {
                self.error(key.span(), format!("`{name}` is reserved and cannot be an axis name")).hint =
                    Some(format!("reserved names: {}", RESERVED_AXES.join(", ")));
                continue;
            }
            // `axis = [values]`, or `axis = { values = [...], passes = [...] }` for an axis that
            // only some passes depend on.
            let (values_value, passes) = match value.get_ref() {
                DeValue::Table(t) => {
                    let mut values = None;
                    let mut passes = None;
                    let mut ok = true;
                    for (k, v) in t.iter() {
                        match k.get_ref().as_ref() {
                            "values" => values = Some(v),
                            "passes" => passes = Some(v),
                            other => {
                                self.unknown_key(k, other, &format!("in axis `{name}`"), &["values", "passes"]);
                                ok = false;
                            }
                        }
                    }
                    let Some(values) = values else {
                        if ok {
                            self.error(value.span(), format!("axis `{name}` has no `values`")).hint =
                                Some(format!("write `{name} = {{ values = [false, true], passes = [\"main\"] }}`"));
                        }
                        continue;
                    };
                    let passes = match passes {
                        None => None,
                        Some(p) => match self.axis_passes(p, name, material_passes) {
                            Some(p) => Some(p),
                            None => continue,
                        },
                    };
                    (values, passes)
                }
                _ => (value, None),
            };
            let DeValue::Array(items) = values_value.get_ref() else {
                self.error(
                    values_value.span(),
                    format!("axis `{name}` must be an array of values, found {}", values_value.get_ref().type_str()),
                )
                .hint = Some("write `[false, true]` for a switch or `[\"a\", \"b\"]` for a choice".into());
                continue;
            };
            if items.is_empty() {
                self.error(values_value.span(), format!("axis `{name}` has no values")).hint =
                    Some("an axis needs at least one value; remove it if it has none".into());
                continue;
            }
            let mut values = Vec::new();
            let mut ok = true;
            let bools = matches!(items[0].get_ref(), DeValue::Boolean(_));
            for item in items.iter() {
                let v = match (item.get_ref(), bools) {
                    (DeValue::Boolean(b), true) => AxisValue::Bool(*b),
                    (DeValue::String(s), false) if is_identifier(s) => AxisValue::Enum(s.to_string()),
                    (DeValue::String(s), false) => {
                        self.error(item.span(), format!("axis value `{s}` is not an identifier")).hint =
                            Some("axis values become GLSL macros: letters, digits and `_`".into());
                        ok = false;
                        continue;
                    }
                    (other, _) => {
                        let expected = if bools { "a boolean" } else { "a string" };
                        self.error(
                            item.span(),
                            format!("axis `{name}` mixes value types: expected {expected}, found {}", other.type_str()),
                        );
                        ok = false;
                        continue;
                    }
                };
                if values.contains(&v) {
                    self.error(item.span(), format!("value `{}` appears twice in axis `{name}`", v.as_text()));
                    ok = false;
                } else {
                    values.push(v);
                }
            }
            if ok {
                axes.push(Axis { name: name.to_string(), values, passes, span: key.span().start..value.span().end });
            }
        }
        axes
    }

    fn axis_passes(&mut self, value: &Spanned<DeValue>, axis: &str, material_passes: &[Pass]) -> Option<Vec<Pass>> {
        let DeValue::Array(items) = value.get_ref() else {
            self.error(value.span(), format!("`passes` of axis `{axis}` must be an array of pass names"));
            return None;
        };
        let mut out = Vec::new();
        for item in items.iter() {
            let s = self.string(item, "passes[]")?;
            match Pass::parse(s).filter(|p| material_passes.contains(p)) {
                Some(p) if !out.contains(&p) => out.push(p),
                Some(_) => {
                    self.error(item.span(), format!("pass `{s}` is listed twice"));
                    return None;
                }
                None => {
                    self.error(
                        item.span(),
                        format!("axis `{axis}` names pass `{s}`, which the material does not have"),
                    )
                    .hint = Some(format!("the material's passes: {}", pass_names(material_passes)));
                    return None;
                }
            }
        }
        if out.is_empty() {
            self.error(value.span(), format!("axis `{axis}` applies to no pass")).hint =
                Some("list the passes whose shaders depend on it, or remove the axis".into());
            return None;
        }
        Some(out)
    }

    fn exclusions(&mut self, entry: Entry, axes: &[Axis], passes: &[Pass]) -> Vec<Exclusion> {
        let DeValue::Array(items) = entry.1.get_ref() else {
            self.error(entry.1.span(), "`exclude` must be an array of tables").hint =
                Some("write each rule as [[exclude]] followed by `axis = value` lines".into());
            return Vec::new();
        };
        let mut out = Vec::new();
        for item in items.iter() {
            let DeValue::Table(rule) = item.get_ref() else {
                self.error(item.span(), "each exclusion must be a table");
                continue;
            };
            if rule.is_empty() {
                self.error(item.span(), "an empty exclusion would exclude every permutation").hint =
                    Some("name at least one axis (or `pass`) and the values to exclude".into());
                continue;
            }
            let mut rule_passes = None;
            let mut constraints = Vec::new();
            let mut ok = true;
            for (key, value) in rule.iter() {
                let name = key.get_ref().as_ref();
                let values: Vec<&Spanned<DeValue>> = match value.get_ref() {
                    DeValue::Array(a) => a.iter().collect(),
                    _ => vec![value],
                };
                if name == "pass" {
                    let mut ps = Vec::new();
                    for v in values {
                        let Some(s) = self.string(v, "exclude.pass") else {
                            ok = false;
                            continue;
                        };
                        match Pass::parse(s).filter(|p| passes.contains(p)) {
                            Some(p) => ps.push(p),
                            None => {
                                self.error(
                                    v.span(),
                                    format!("exclusion names pass `{s}`, which the material does not have"),
                                )
                                .hint = Some(format!("the material's passes: {}", pass_names(passes)));
                                ok = false;
                            }
                        }
                    }
                    rule_passes = Some(ps);
                    continue;
                }
                let Some((index, axis)) = axes.iter().enumerate().find(|(_, a)| a.name == name) else {
                    let known: Vec<&str> = axes.iter().map(|a| a.name.as_str()).chain(["pass"]).collect();
                    self.unknown_key(key, name, "in [[exclude]]", &known);
                    ok = false;
                    continue;
                };
                let mut matched = Vec::new();
                for v in values {
                    let parsed = match v.get_ref() {
                        DeValue::Boolean(b) => Some(AxisValue::Bool(*b)),
                        DeValue::String(s) => Some(AxisValue::Enum(s.to_string())),
                        _ => None,
                    };
                    match parsed.and_then(|p| axis.index_of(&p)) {
                        Some(i) => matched.push(i),
                        None => {
                            let shown = match v.get_ref() {
                                DeValue::String(s) => s.to_string(),
                                other => format!("{other:?}").chars().take(24).collect(),
                            };
                            let d = self.error(v.span(), format!("`{shown}` is not a value of axis `{name}`"));
                            d.label = Some("unknown axis value".into());
                            d.hint = Some(format!(
                                "axis `{name}` has: {}",
                                axis.values.iter().map(AxisValue::as_text).collect::<Vec<_>>().join(", ")
                            ));
                            ok = false;
                        }
                    }
                }
                matched.sort_unstable();
                matched.dedup();
                constraints.push((index, matched));
            }
            constraints.sort_by_key(|c| c.0);
            if let Some(ps) = &rule_passes {
                for (axis, _) in &constraints {
                    if let Some(p) = ps.iter().find(|p| !axes[*axis].applies_to(**p)) {
                        self.error(
                            item.span(),
                            format!(
                                "this exclusion names axis `{}`, which does not apply to pass `{}`",
                                axes[*axis].name,
                                p.name()
                            ),
                        )
                        .hint = Some(format!(
                            "pass `{}` has no permutations along `{}`: drop the axis from the rule",
                            p.name(),
                            axes[*axis].name
                        ));
                        ok = false;
                    }
                }
            }
            if ok {
                out.push(Exclusion { passes: rule_passes, constraints, span: item.span() });
            }
        }
        out
    }

    fn params(&mut self, entry: Entry) -> Vec<Param> {
        let Some(table) = self.table(entry, "params") else { return Vec::new() };
        let mut out = Vec::new();
        for (key, value) in table.iter() {
            let name = key.get_ref().as_ref();
            if !is_identifier(name) || name.starts_with("dp_") {
                self.error(key.span(), format!("parameter name `{name}` is not allowed")).hint =
                    Some("use an identifier of lower-case letters, digits and `_` not starting with `dp_`".into());
                continue;
            }
            if GLSL_RESERVED.contains(&name) {
                self.error(key.span(), format!("parameter name `{name}` is a GLSL keyword"));
                continue;
            }
            if let Some(p) = self.param(name, key.span(), value) {
                out.push(p);
            }
        }
        out
    }

    fn param(&mut self, name: &str, key_span: Range<usize>, value: &Spanned<DeValue>) -> Option<Param> {
        let DeValue::Table(t) = value.get_ref() else {
            self.error(
                value.span(),
                format!("parameter `{name}` must be a table, found {}", value.get_ref().type_str()),
            )
            .hint = Some(format!("write `{name} = {{ type = \"float\", default = 0.5 }}`"));
            return None;
        };
        let span = key_span.start..value.span().end;
        let mut ty_value = None;
        let mut default = None;
        let mut range = None;
        let mut doc = None;
        let mut format = None;
        for (k, v) in t.iter() {
            match k.get_ref().as_ref() {
                "type" => ty_value = Some(v),
                "default" => default = Some(v),
                "range" => range = Some(v),
                "doc" => doc = self.string(v, "doc").map(str::to_string),
                "format" => format = Some(v),
                other => self.unknown_key(
                    k,
                    other,
                    &format!("in parameter `{name}`"),
                    &["type", "default", "range", "doc", "format"],
                ),
            }
        }
        let Some(ty_value) = ty_value else {
            self.error(span, format!("parameter `{name}` has no `type`")).hint =
                Some(format!("types: {}", ParamType::NAMES.join(", ")));
            return None;
        };
        let ty_name = self.string(ty_value, "type")?;
        let ty = match ty_name {
            "float" => ParamType::Float,
            "int" => ParamType::Int,
            "bool" => ParamType::Bool,
            "vec2" => ParamType::Vec2,
            "vec3" => ParamType::Vec3,
            "vec4" => ParamType::Vec4,
            "color" => ParamType::Color,
            "angle" => ParamType::Angle,
            "texture2d" => ParamType::Texture2d,
            "texture_cube" => ParamType::TextureCube,
            "image2d" => {
                let Some(f) = format else {
                    self.error(span, format!("image2d parameter `{name}` needs a `format`")).hint =
                        Some(format!("formats: {}", ImageFormat::ALL.map(|f| f.name()).join(", ")));
                    return None;
                };
                let fs = self.string(f, "format")?;
                match ImageFormat::parse(fs) {
                    Some(format) => ParamType::Image2d { format },
                    None => {
                        self.error(f.span(), format!("unknown image format `{fs}`")).hint =
                            Some(format!("formats: {}", ImageFormat::ALL.map(|f| f.name()).join(", ")));
                        return None;
                    }
                }
            }
            other => {
                let d = self.error(ty_value.span(), format!("unknown parameter type `{other}`"));
                d.hint = Some(match closest(other, &ParamType::NAMES) {
                    Some(best) => format!("did you mean `{best}`? types: {}", ParamType::NAMES.join(", ")),
                    None => format!("types: {}", ParamType::NAMES.join(", ")),
                });
                return None;
            }
        };
        if format.is_some() && !matches!(ty, ParamType::Image2d { .. }) {
            self.error(format.map(|f| f.span()).unwrap_or(span.clone()), "`format` is only for image2d parameters");
            return None;
        }

        let range = match range {
            None => None,
            Some(r) => {
                if ty.components() != Some(1) || ty == ParamType::Bool {
                    self.error(
                        r.span(),
                        format!("a `range` is only for float, int and angle parameters, not {}", ty.name()),
                    );
                    return None;
                }
                let nums = self.numbers(r, "range")?;
                if nums.len() != 2 || nums[0] > nums[1] {
                    self.error(r.span(), "`range` must be `[min, max]` with min <= max");
                    return None;
                }
                Some((nums[0], nums[1]))
            }
        };

        let default = match (&ty, default) {
            (ParamType::Image2d { .. }, Some(d)) => {
                self.error(d.span(), "an image2d parameter has no default: the runtime binds it");
                return None;
            }
            (ParamType::Image2d { .. }, None) => ParamValue::None,
            (ParamType::Texture2d | ParamType::TextureCube, d) => {
                let Some(d) = d else {
                    return Some(Param {
                        name: name.into(),
                        ty,
                        default: ParamValue::Texture("black".into()),
                        range,
                        doc,
                        span,
                    });
                };
                let s = self.string(d, "default")?;
                if s.is_empty() || s.contains("..") || s.starts_with('/') || s.contains('\\') {
                    self.error(
                        d.span(),
                        format!("texture `{s}` must be a built-in or a relative path inside the textures folder"),
                    )
                    .hint = Some("built-ins: black, white, gray, flat_normal".into());
                    return None;
                }
                ParamValue::Texture(s.to_string())
            }
            (_, None) => {
                self.error(span, format!("parameter `{name}` has no `default`"));
                return None;
            }
            (ParamType::Bool, Some(d)) => match d.get_ref() {
                DeValue::Boolean(b) => ParamValue::Scalars(vec![if *b { 1.0 } else { 0.0 }]),
                other => {
                    self.error(
                        d.span(),
                        format!("parameter `{name}` is a bool, but its default is {}", other.type_str()),
                    );
                    return None;
                }
            },
            (ParamType::Int, Some(d)) => match d.get_ref() {
                DeValue::Integer(i) => match i.as_str().replace('_', "").parse::<i32>() {
                    Ok(v) => ParamValue::Scalars(vec![v as f64]),
                    Err(_) => {
                        self.error(d.span(), format!("default of `{name}` does not fit a 32-bit int"));
                        return None;
                    }
                },
                other => {
                    self.error(
                        d.span(),
                        format!("parameter `{name}` is an int, but its default is {}", other.type_str()),
                    );
                    return None;
                }
            },
            (_, Some(d)) => {
                let n = ty.components().unwrap_or(1);
                let scalar = n == 1;
                let nums = if scalar {
                    match self.number(d) {
                        Some(x) => vec![x],
                        None => {
                            self.error(
                                d.span(),
                                format!(
                                    "parameter `{name}` is a {}, but its default is {}",
                                    ty.name(),
                                    d.get_ref().type_str()
                                ),
                            )
                            .label = Some("expected a number".into());
                            return None;
                        }
                    }
                } else {
                    self.numbers(d, "default")?
                };
                let want_ok = match ty {
                    ParamType::Color => nums.len() == 3 || nums.len() == 4,
                    _ => nums.len() == n,
                };
                if !want_ok {
                    let want = if ty == ParamType::Color { "3 or 4".to_string() } else { n.to_string() };
                    self.error(
                        d.span(),
                        format!("default of {} `{name}` needs {want} components, found {}", ty.name(), nums.len()),
                    );
                    return None;
                }
                let mut nums = nums;
                if ty == ParamType::Color && nums.len() == 3 {
                    nums.push(1.0);
                }
                ParamValue::Scalars(nums)
            }
        };
        if let (Some((lo, hi)), ParamValue::Scalars(v)) = (range, &default) {
            let x = v[0];
            if x < lo || x > hi {
                let d = self.error(span.clone(), format!("default {x} of `{name}` is outside its range [{lo}, {hi}]"));
                d.label = Some("out of range".into());
                d.hint = Some("change the default or widen the range".into());
                return None;
            }
        }
        if let ParamValue::Scalars(v) = &default {
            if v.iter().any(|x| !x.is_finite()) {
                self.error(span, format!("default of `{name}` is not a finite number"));
                return None;
            }
        }
        Some(Param { name: name.into(), ty, default, range, doc, span })
    }

    fn number(&mut self, v: &Spanned<DeValue>) -> Option<f64> {
        match v.get_ref() {
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            DeValue::Integer(i) => i.as_str().replace('_', "").parse::<i64>().ok().map(|x| x as f64),
            _ => None,
        }
    }

    fn numbers(&mut self, v: &Spanned<DeValue>, what: &str) -> Option<Vec<f64>> {
        let DeValue::Array(items) = v.get_ref() else {
            self.error(v.span(), format!("`{what}` must be an array of numbers, found {}", v.get_ref().type_str()));
            return None;
        };
        let mut out = Vec::new();
        for item in items.iter() {
            match self.number(item) {
                Some(x) => out.push(x),
                None => {
                    self.error(item.span(), format!("`{what}` must hold numbers, found {}", item.get_ref().type_str()));
                    return None;
                }
            }
        }
        Some(out)
    }

    fn code_block(
        &mut self,
        entry: Entry,
        is_compute: bool,
        known: &[String],
    ) -> Option<(CodeBlock, Option<[u32; 3]>)> {
        let block = entry.0.get_ref().to_string();
        let table = self.table(entry, &block)?;
        let mut uses = Vec::new();
        let mut code = None;
        let mut local_size = None;
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "uses" => {
                    let DeValue::Array(items) = value.get_ref() else {
                        self.error(value.span(), "`uses` must be an array of include module names");
                        continue;
                    };
                    let mut seen = HashSet::new();
                    for item in items.iter() {
                        let Some(s) = self.string(item, "uses[]") else {
                            continue;
                        };
                        if s.contains("..") || s.starts_with('/') || s.contains('\\') {
                            self.error(item.span(), format!("include `{s}` leaves the include library")).hint =
                                Some("name a module of the library, such as `fog` or `shadow`".into());
                        } else if !known.iter().any(|k| k == s) {
                            let names: Vec<&str> = known.iter().map(String::as_str).collect();
                            let d = self.error(item.span(), format!("unknown include module `{s}`"));
                            d.label = Some("no such module in the include library".into());
                            d.hint = Some(match closest(s, &names) {
                                Some(best) => format!("did you mean `{best}`?"),
                                None => format!("modules: {}", names.join(", ")),
                            });
                        } else if !seen.insert(s.to_string()) {
                            self.error(item.span(), format!("include `{s}` is listed twice"));
                        } else {
                            uses.push((s.to_string(), item.span()));
                        }
                    }
                }
                "code" => {
                    if let Some(s) = self.string(value, &format!("{block}.code")) {
                        code = Some((s.to_string(), self.code_start_line(value.span())));
                    }
                }
                "local_size" if is_compute => match self.numbers(value, "local_size") {
                    Some(n)
                        if n.len() == 3
                            && n.iter().all(|x| *x >= 1.0 && x.fract() == 0.0)
                            && n.iter().product::<f64>() <= 1024.0 =>
                    {
                        local_size = Some([n[0] as u32, n[1] as u32, n[2] as u32]);
                    }
                    _ => {
                        self.error(
                            value.span(),
                            "`local_size` must be three positive integers with a product of at most 1024",
                        );
                    }
                },
                other => {
                    let known_keys: &[&str] =
                        if is_compute { &["uses", "code", "local_size"] } else { &["uses", "code"] };
                    self.unknown_key(key, other, &format!("in [{block}]"), known_keys);
                }
            }
        }
        let Some((code, code_line)) = code else {
            self.error(entry.0.span(), format!("[{block}] has no `code`")).hint =
                Some("add `code = '''...'''` with the stage's GLSL".into());
            return None;
        };
        // Problems in `uses` are already reported; the block is still returned so that later
        // checks do not report it missing as well.
        Some((CodeBlock { uses, code, code_line }, local_size))
    }

    /// The 1-based line of the first character of a string value's contents. TOML drops a
    /// newline straight after an opening `'''` or `"""`.
    fn code_start_line(&self, span: Range<usize>) -> usize {
        let text = &self.file.text;
        let rest = &text[span.start.min(text.len())..];
        let mut start = span.start;
        if rest.starts_with("'''") || rest.starts_with("\"\"\"") {
            start += 3;
            let after = &text[start.min(text.len())..];
            if after.starts_with("\r\n") {
                start += 2;
            } else if after.starts_with('\n') {
                start += 1;
            }
        } else {
            start += 1;
        }
        self.file.line_col(start).0
    }
}

fn place_noun(place: &str) -> String {
    let p = place.trim_start_matches("in ").trim_start_matches("at ");
    if p == "the top level" {
        "a material file".into()
    } else {
        p.to_string()
    }
}

fn pass_names(passes: &[Pass]) -> String {
    passes.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
}

/// Names that the generated code uses as macros or that collide with the pass/domain defines.
pub const RESERVED_AXES: &[&str] = &["pass", "domain", "stage", "material"];

const GLSL_RESERVED: &[&str] = &[
    "in",
    "out",
    "inout",
    "uniform",
    "buffer",
    "shared",
    "float",
    "int",
    "uint",
    "bool",
    "vec2",
    "vec3",
    "vec4",
    "mat2",
    "mat3",
    "mat4",
    "void",
    "return",
    "if",
    "else",
    "for",
    "while",
    "do",
    "discard",
    "struct",
    "layout",
    "const",
    "true",
    "false",
    "sampler",
    "texture",
    "input",
    "output",
    "precision",
    "highp",
    "lowp",
    "mediump",
    "frame",
    "draw",
    "params",
];

pub fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// The known name nearest to `name` by edit distance, if it is near enough to be a typo.
pub fn closest<'a>(name: &str, known: &[&'a str]) -> Option<&'a str> {
    known
        .iter()
        .map(|k| (edit_distance(name, k), *k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur.push((prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}
