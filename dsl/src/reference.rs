//! The book's reference page, `book/src/reference.md`, generated from the tables the compiler
//! itself uses, so it cannot drift from the tool: the structs and fields a material's code sees
//! in each domain (the generated interface text), the frame globals, draw data and compute
//! dispatch block, every include module's contract (its header comment) and function
//! signatures, every material's parameters and axes, and every effect's parameters and passes.
//! `downpour reference` writes it; a test holds the committed page to it.

use std::fmt::Write as _;

use crate::build::Library;
use crate::codegen::reference_sources;
use crate::material::{Domain, ParamValue};

/// What a domain's material writes, and what the generated `main` calls.
const ENTRY_POINTS: [(Domain, &str); 4] = [
    (
        Domain::Surface,
        "`SurfaceOut surface(SurfaceIn s)` in `[fragment]`; optionally `void vertex(inout VertexData v)` in \
         `[vertex]`, called before the position is transformed",
    ),
    (
        Domain::Particle,
        "`ParticleOut particle(ParticleIn p)` in `[fragment]`; optionally `void particle_vertex(inout ParticleVertex v)` \
         in `[vertex]`",
    ),
    (Domain::Fullscreen, "`vec4 fullscreen(FullscreenIn f)` in `[fragment]`: rgb radiance (or data), a alpha"),
    (Domain::Compute, "`void kernel(uvec3 id)` in `[compute]`, once per invocation (`id` is `gl_GlobalInvocationID`)"),
];

/// The entry-point names the reference documents per domain, for the test that checks them
/// against generated code.
pub fn entry_point_names(domain: Domain) -> &'static [&'static str] {
    match domain {
        Domain::Surface => &["surface", "vertex"],
        Domain::Particle => &["particle", "particle_vertex"],
        Domain::Fullscreen => &["fullscreen"],
        Domain::Compute => &["kernel"],
    }
}

/// A member: its type, name and comment.
type Field = (String, String, String);

/// One `TYPE NAME; // comment` line of a struct or block, split.
fn field(line: &str) -> Option<Field> {
    let (code, comment) = match line.split_once("//") {
        Some((c, m)) => (c.trim(), m.trim()),
        None => (line.trim(), ""),
    };
    let code = code.strip_suffix(';')?.trim();
    let (ty, name) = code.rsplit_once(' ')?;
    Some((ty.trim().to_owned(), name.trim().to_owned(), comment.to_owned()))
}

/// The structs (`struct Name { … };`) and uniform blocks of `text`, with their fields.
fn blocks(text: &str) -> Vec<(String, Vec<Field>)> {
    let mut out = Vec::new();
    let mut current: Option<(String, Vec<Field>)> = None;
    for line in text.lines() {
        let trimmed = line.trim();
        if let Some((name, fields)) = current.as_mut() {
            if trimmed.starts_with('}') {
                out.push((std::mem::take(name), std::mem::take(fields)));
                current = None;
            } else if let Some(f) = field(trimmed) {
                fields.push(f);
            }
            continue;
        }
        if let Some(rest) = trimmed.strip_prefix("struct ") {
            current = Some((rest.trim_end_matches('{').trim().to_owned(), Vec::new()));
        } else if trimmed.contains(" uniform ") && trimmed.ends_with('{') {
            let name = trimmed.trim_end_matches('{').trim().rsplit(' ').next().unwrap_or_default().to_owned();
            current = Some((name, Vec::new()));
        }
    }
    out
}

fn table(md: &mut String, rows: &[Field]) {
    let _ = writeln!(md, "| field | type | meaning |\n|---|---|---|");
    for (ty, name, comment) in rows {
        let _ = writeln!(md, "| `{name}` | `{ty}` | {} |", escape(comment));
    }
    md.push('\n');
}

fn escape(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The header comment of an include module: its leading `//` lines.
fn header_comment(text: &str) -> Vec<String> {
    text.lines().take_while(|l| l.starts_with("//")).map(|l| l.trim_start_matches('/').trim().to_owned()).collect()
}

/// The signatures of the functions an include module defines at its top level.
fn signatures(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        if line.starts_with(char::is_whitespace) || line.starts_with('#') || line.starts_with("//") {
            continue;
        }
        let Some(open) = line.find('(') else { continue };
        let head = &line[..open];
        let words: Vec<&str> = head.split_whitespace().collect();
        let keyword = ["const", "struct", "layout", "return", "if", "for", "while", "else", "uniform", "buffer"];
        if words.len() < 2 || keyword.contains(&words[0]) || line.contains('=') && !line.contains("==") {
            continue;
        }
        if !(line.trim_end().ends_with('{') || line.trim_end().ends_with('}')) {
            continue;
        }
        let close = line.rfind(')').unwrap_or(line.len());
        out.push(line[..=close.min(line.len() - 1)].trim().to_owned());
    }
    out
}

fn value_text(v: &ParamValue) -> String {
    match v {
        ParamValue::Scalars(s) if s.len() == 1 => format!("{}", s[0]),
        ParamValue::Scalars(s) => format!("[{}]", s.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ")),
        ParamValue::Texture(t) => format!("`{t}`"),
        ParamValue::None => "—".to_owned(),
    }
}

fn range_text(r: Option<(f64, f64)>) -> String {
    r.map_or_else(|| "—".to_owned(), |(lo, hi)| format!("[{lo}, {hi}]"))
}

/// The reference page for `library` (see the module docs).
pub fn reference_markdown(library: &Library) -> String {
    let sources = reference_sources();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Reference\n\nGenerated by `downpour reference` from the tables the compiler uses; do not edit (a test holds \
         this page to the tool). The tutorial and the language chapter explain; this page lists.\n"
    );

    let _ = writeln!(md, "## Domain interfaces\n");
    let _ = writeln!(
        md,
        "What a material's code receives and returns in each domain: the structs every permutation of the domain is \
         generated with, and the function it writes.\n"
    );
    for (domain, entry) in ENTRY_POINTS {
        let _ = writeln!(md, "### {}\n\nEntry points: {entry}.\n", domain.name());
        if let Some((_, text)) = sources.interfaces.iter().find(|(d, _)| *d == domain) {
            for (name, fields) in blocks(text) {
                let _ = writeln!(md, "`{name}`:\n");
                table(&mut md, &fields);
            }
        }
        if domain == Domain::Compute {
            for (name, fields) in blocks(sources.dispatch) {
                let _ = writeln!(md, "`{name}` (push constants, as `dispatch`):\n");
                table(&mut md, &fields);
            }
        }
    }

    let _ = writeln!(md, "## Frame globals and draw data\n");
    for (what, text) in [
        ("the frame's globals, `frame` (set 0, binding 0), in every domain", sources.frame_globals),
        ("each object's draw data, `draw` (set 2, binding 0), in the surface domain", sources.draw_data),
    ] {
        for (name, fields) in blocks(text) {
            let _ = writeln!(md, "`{name}`: {what}.\n");
            table(&mut md, &fields);
        }
    }

    let _ = writeln!(md, "## Include modules\n");
    let _ = writeln!(
        md,
        "A material names the modules it calls in `uses`; each module's contract is its header comment, and the \
         functions below are what it defines at its top level.\n"
    );
    let mut names = library.includes.module_names();
    names.sort();
    for name in names {
        let Some(module) = library.includes.get(&name) else { continue };
        let _ = writeln!(md, "### `{name}`\n");
        let header = header_comment(&module.file.text);
        if !header.is_empty() {
            let _ = writeln!(md, "```text\n{}\n```\n", header.join("\n"));
        }
        let sigs = signatures(&module.file.text);
        if !sigs.is_empty() {
            let _ = writeln!(md, "```glsl");
            for s in sigs {
                let _ = writeln!(md, "{s}");
            }
            let _ = writeln!(md, "```\n");
        }
    }

    let _ = writeln!(md, "## Materials\n");
    let mut materials: Vec<_> = library.materials.iter().collect();
    materials.sort_by(|a, b| a.name.cmp(&b.name));
    for m in materials {
        let passes: Vec<&str> = m.passes.iter().map(|p| p.name()).collect();
        let _ = writeln!(md, "### `{}`\n", m.name);
        let _ = writeln!(
            md,
            "{}: domain `{}`, passes {}.\n",
            m.description.as_deref().unwrap_or("(no description)"),
            m.domain.name(),
            passes.iter().map(|p| format!("`{p}`")).collect::<Vec<_>>().join(", ")
        );
        if !m.axes.is_empty() {
            let _ = writeln!(md, "| axis | values |\n|---|---|");
            for a in &m.axes {
                let values: Vec<String> = a.values.iter().map(|v| format!("`{}`", v.as_text())).collect();
                let _ = writeln!(md, "| `{}` | {} |", a.name, values.join(", "));
            }
            md.push('\n');
        }
        if !m.params.is_empty() {
            let _ = writeln!(md, "| parameter | type | default | range | meaning |\n|---|---|---|---|---|");
            for p in &m.params {
                let _ = writeln!(
                    md,
                    "| `{}` | `{}` | {} | {} | {} |",
                    p.name,
                    p.ty.name(),
                    value_text(&p.default),
                    range_text(p.range),
                    escape(p.doc.as_deref().unwrap_or(""))
                );
            }
            md.push('\n');
        }
    }

    let _ = writeln!(md, "## Effects\n");
    let mut effects: Vec<_> = library.effects.iter().collect();
    effects.sort_by(|a, b| a.name.cmp(&b.name));
    for e in effects {
        let _ = writeln!(md, "### `{}`\n", e.name);
        let _ = writeln!(
            md,
            "{}: stage `{}`{}.\n",
            e.description.as_deref().unwrap_or("(no description)"),
            e.stage.name(),
            if e.checks.is_empty() { String::new() } else { format!(", checks {}", e.checks.join(", ")) }
        );
        if !e.params.is_empty() {
            let _ = writeln!(md, "| parameter | type | default | range | meaning |\n|---|---|---|---|---|");
            for p in &e.params {
                let default = if p.default.len() == 1 {
                    p.default[0].to_string()
                } else {
                    format!("[{}]", p.default.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "))
                };
                let _ = writeln!(
                    md,
                    "| `{}` | `{}` | {default} | {} | {} |",
                    p.name,
                    p.ty.name(),
                    range_text(p.range),
                    escape(p.doc.as_deref().unwrap_or(""))
                );
            }
            md.push('\n');
        }
        let _ = writeln!(md, "| pass | kind | runs when |\n|---|---|---|");
        for p in &e.passes {
            let _ = writeln!(
                md,
                "| `{}` | {} | {} |",
                p.name,
                p.kind.name(),
                p.when.as_deref().map_or("always".into(), |w| format!("`{w}`"))
            );
        }
        md.push('\n');
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_and_signatures_are_read_from_glsl() {
        assert_eq!(
            field("    vec3 normal;       // world space, unit length"),
            Some(("vec3".into(), "normal".into(), "world space, unit length".into()))
        );
        let b = blocks("struct A {\n    float x; // one\n    vec2 y;\n};\n");
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].0, "A");
        assert_eq!(b[0].1.len(), 2);
        let s = signatures("// header\nfloat f(float x) {\n    return x;\n}\nconst float K = 1.0;\nvec3 g(vec3 a, float b) { return a; }\n");
        assert_eq!(s, vec!["float f(float x)".to_owned(), "vec3 g(vec3 a, float b)".to_owned()]);
    }
}
