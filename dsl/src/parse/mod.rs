//! Parsing and validation of material files. The TOML is read with `toml`'s spanned document
//! parser so every key and value keeps its byte span; each table is then checked against the
//! keys it may hold, and every problem becomes a [`Diagnostic`] at the author's line. All
//! problems in a file are collected, not only the first.

use std::ops::Range;
use std::sync::Arc;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::diagnostic::{parse_toml, Diagnostic, Diagnostics, SourceFile};
use crate::material::*;

mod blocks;
mod features;
mod params;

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
    let entry_block = if domain == Domain::Compute { compute.as_ref() } else { fragment.as_ref() };
    if let Some(block) = entry_block {
        if let Some(d) = missing_entry_point(&file, domain, block) {
            cx.diags.push(d);
        }
    }
    for p in &param_list {
        if matches!(p.ty, ParamType::Image2d { .. } | ParamType::Buffer { .. }) && domain != Domain::Compute {
            cx.diags.push(Diagnostic::at(
                &file,
                p.span.clone(),
                format!("parameter `{}`: {} is only allowed in compute materials", p.name, p.ty.name()),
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

/// The return type and name of the function a domain's fragment (or compute) code must define.
fn entry_point(domain: Domain) -> (&'static str, &'static str) {
    match domain {
        Domain::Surface => ("SurfaceOut", "surface"),
        Domain::Particle => ("ParticleOut", "particle"),
        Domain::Fullscreen => ("vec4", "fullscreen"),
        Domain::Compute => ("void", "kernel"),
    }
}

/// `code` with its comments blanked out, byte for byte, so offsets stay.
fn without_comments(code: &str) -> String {
    let bytes = code.as_bytes();
    let mut out = bytes.to_vec();
    let mut i = 0;
    while i < bytes.len() {
        let end = if bytes[i..].starts_with(b"//") {
            bytes[i..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |n| i + n)
        } else if bytes[i..].starts_with(b"/*") {
            bytes[i + 2..].windows(2).position(|w| w == b"*/").map_or(bytes.len(), |n| i + 2 + n + 2)
        } else {
            i += 1;
            continue;
        };
        for b in &mut out[i..end] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
        i = end;
    }
    // Only ASCII bytes were replaced, by ASCII: still UTF-8 wherever a comment held other text
    // too, since every byte of a multi-byte character became a space.
    String::from_utf8(out).unwrap_or_default()
}

/// The functions `code` defines that return `ty`: (name, byte offset of the name).
fn functions_returning(code: &str, ty: &str) -> Vec<(String, usize)> {
    let code = without_comments(code);
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut words: Vec<(usize, &str)> = Vec::new();
    let mut start = None;
    for (i, c) in code.char_indices().chain(std::iter::once((code.len(), ' '))) {
        match (word(c), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                words.push((s, &code[s..i]));
                start = None;
            }
            _ => {}
        }
    }
    words
        .windows(2)
        .filter(|w| w[0].1 == ty && code[w[1].0 + w[1].1.len()..].trim_start().starts_with('('))
        .filter(|w| code[w[0].0 + ty.len()..w[1].0].chars().all(char::is_whitespace))
        .map(|w| (w[1].1.to_owned(), w[1].0))
        .collect()
}

/// An error if `block` does not define the domain's entry point, at a function of the same
/// return type and a near name where there is one (`surfce` for `surface`), else at the code's
/// first line. Without it the error would come from glslang, in the generated wrapper that
/// calls the entry point, not in the material.
fn missing_entry_point(file: &Arc<SourceFile>, domain: Domain, block: &CodeBlock) -> Option<Diagnostic> {
    let (ty, name) = entry_point(domain);
    let defined = functions_returning(&block.code, ty);
    if defined.iter().any(|(n, _)| n == name) {
        return None;
    }
    let stage = if domain == Domain::Compute { "compute" } else { "fragment" };
    let names: Vec<&str> = defined.iter().map(|(n, _)| n.as_str()).collect();
    let near = closest(name, &names).and_then(|n| defined.iter().find(|(d, _)| d == n));
    let first_line = file.line_offset(block.code_line);
    let span = match near {
        Some((found, offset)) => {
            // The line of the function in the file, and the name on it (exact for literal
            // strings, the code's usual form).
            let line = block.code_line + block.code[..*offset].matches('\n').count();
            let at = file.line_offset(line);
            let line_text = file.text[at..].lines().next().unwrap_or("");
            match line_text.find(found.as_str()) {
                Some(col) => at + col..at + col + found.len(),
                None => at..at + line_text.len(),
            }
        }
        None => first_line..first_line + file.text[first_line..].lines().next().map_or(0, str::len),
    };
    let message =
        format!("the [{stage}] code defines no `{name}` function, the entry point of a {} material", domain.name());
    let hint = match near {
        Some((found, _)) => format!("did you mean `{name}` for `{found}`? It is `{}`", entry_point_signature(domain)),
        None => format!("define `{}`", entry_point_signature(domain)),
    };
    Some(Diagnostic::at(file, span, message).with_label("the generated stage calls it").with_hint(hint))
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

pub(crate) struct Cx {
    file: Arc<SourceFile>,
    diags: Diagnostics,
}

impl Cx {
    pub(super) fn error(&mut self, span: Range<usize>, message: impl Into<String>) -> &mut Diagnostic {
        self.diags.push(Diagnostic::at(&self.file, span, message));
        self.diags.0.last_mut().expect("just pushed")
    }

    pub(super) fn unknown_key(
        &mut self,
        key: &Spanned<std::borrow::Cow<str>>,
        name: &str,
        place: &str,
        known: &[&str],
    ) {
        let hint = match closest(name, known) {
            Some(best) => format!("did you mean `{best}`? {} takes: {}", place_noun(place), known.join(", ")),
            None => format!("{} takes: {}", place_noun(place), known.join(", ")),
        };
        let d = self.error(key.span(), format!("unknown key `{name}` {place}"));
        d.label = Some("not a key of the material language".into());
        d.hint = Some(hint);
    }

    pub(super) fn table<'a, 'i>(&mut self, entry: Entry<'a, 'i>, what: &str) -> Option<&'a DeTable<'i>> {
        match entry.1.get_ref() {
            DeValue::Table(t) => Some(t),
            other => {
                let d = self.error(entry.1.span(), format!("`{what}` must be a table, found {}", other.type_str()));
                d.hint = Some(format!("write it as [{what}]"));
                None
            }
        }
    }

    pub(super) fn string<'a>(&mut self, value: &'a Spanned<DeValue>, what: &str) -> Option<&'a str> {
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
                        Ok(b) if b > 0 && b <= crate::limits::MAX_PERMUTATIONS => {
                            budget = b;
                            budget_span = Some(value.span());
                        }
                        _ => {
                            self.error(
                                value.span(),
                                format!(
                                    "`budget` must be a positive integer of at most {}",
                                    crate::limits::MAX_PERMUTATIONS
                                ),
                            )
                            .hint =
                                Some("each permutation is generated and compiled; a library has hundreds".to_owned());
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
