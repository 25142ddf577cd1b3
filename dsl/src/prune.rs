//! Function-level pruning of include modules. A module is split into its top-level function
//! definitions and everything else (structs, constants, preprocessor lines); a function is kept
//! when its name is reachable from the shader's own code (the generated prelude, the author's
//! block and `main`) through the call graph, across modules. Removed functions become blank
//! lines, so line numbers (and with them every diagnostic and `#line`) are unchanged.
//!
//! Overloads share a name and are kept or dropped together. Names are matched as identifier
//! tokens outside comments (contract comments name every function a module offers). A name in
//! a preprocessor branch that is not taken still keeps its function, which errs on the side of
//! keeping code.

use std::collections::HashSet;
use std::ops::Range;

/// A top-level function definition of a module.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FunctionDef {
    pub name: String,
    /// Byte range from the start of the definition's first line to the closing brace.
    pub span: Range<usize>,
}

/// Find the top-level function definitions of a GLSL text.
pub fn functions(text: &str) -> Vec<FunctionDef> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    // Where the current top-level item began: after the last `;`, `}` or preprocessor line.
    let mut item_start = 0;
    let mut last_close_paren: Option<usize> = None;
    while i < bytes.len() {
        let c = bytes[i];
        if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            i = text[i..].find('\n').map_or(bytes.len(), |n| i + n);
            continue;
        }
        if c == b'/' && bytes.get(i + 1) == Some(&b'*') {
            i = text[i + 2..].find("*/").map_or(bytes.len(), |n| i + 2 + n + 2);
            continue;
        }
        if c == b'#' && depth == 0 && line_is_blank_before(text, i) {
            i = text[i..].find('\n').map_or(bytes.len(), |n| i + n + 1);
            item_start = i;
            last_close_paren = None;
            continue;
        }
        match c {
            b')' if depth == 0 => last_close_paren = Some(i),
            b'{' => {
                if depth == 0 {
                    let between = last_close_paren.map(|p| text[p + 1..i].trim());
                    if between.is_some_and(str::is_empty) {
                        if let (Some(name), Some(end)) = (function_name(&text[item_start..i]), matching_brace(text, i))
                        {
                            // Whole lines where the definition starts a line, so comments
                            // above it stay and blanking keeps the layout.
                            let start = line_start(text, first_code(text, item_start)).max(item_start);
                            out.push(FunctionDef { name, span: start..end + 1 });
                            i = end + 1;
                            item_start = i;
                            last_close_paren = None;
                            continue;
                        }
                    }
                }
                depth += 1;
            }
            b'}' => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    item_start = i + 1;
                    last_close_paren = None;
                }
            }
            b';' if depth == 0 => {
                item_start = i + 1;
                last_close_paren = None;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

fn line_is_blank_before(text: &str, i: usize) -> bool {
    let start = line_start(text, i);
    text[start..i].trim().is_empty()
}

fn line_start(text: &str, i: usize) -> usize {
    text[..i].rfind('\n').map_or(0, |n| n + 1)
}

/// The first byte at or after `i` that is not whitespace or a comment.
fn first_code(text: &str, mut i: usize) -> usize {
    loop {
        let rest = &text[i..];
        let trimmed = rest.trim_start();
        i += rest.len() - trimmed.len();
        if trimmed.starts_with("//") {
            i += trimmed.find('\n').map_or(trimmed.len(), |n| n + 1);
        } else if trimmed.starts_with("/*") {
            i += trimmed.find("*/").map_or(trimmed.len(), |n| n + 2);
        } else {
            return i;
        }
    }
}

/// The name of the function whose header is `header` (`vec3 fog_apply(vec3 c, ...)`).
fn function_name(header: &str) -> Option<String> {
    let header = strip_comments(header);
    let open = header.find('(')?;
    let before = header[..open].trim_end();
    let name: String = before
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    let valid = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    // A definition has a return type before its name.
    (valid && before.len() > name.len() && !matches!(name.as_str(), "if" | "for" | "while" | "switch")).then_some(name)
}

fn matching_brace(text: &str, open: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = open;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                i = text[i..].find('\n').map_or(bytes.len(), |n| i + n);
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i = text[i + 2..].find("*/").map_or(bytes.len(), |n| i + 2 + n + 2);
                continue;
            }
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
        i += 1;
    }
    None
}

/// Identifier tokens of a text, outside comments.
pub fn identifiers(text: &str) -> HashSet<String> {
    let code = strip_comments(text);
    code.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|t| !t.is_empty())
        .map(str::to_string)
        .collect()
}

/// The text with `//` and `/* */` comments removed.
fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find('/') {
        let after = &rest[i..];
        if after.starts_with("//") {
            out.push_str(&rest[..i]);
            rest = after.find('\n').map_or("", |n| &after[n..]);
        } else if after.starts_with("/*") {
            out.push_str(&rest[..i]);
            out.push(' ');
            rest = after.find("*/").map_or("", |n| &after[n + 2..]);
        } else {
            out.push_str(&rest[..=i]);
            rest = &rest[i + 1..];
        }
    }
    out.push_str(rest);
    out
}

/// Which function names of `modules` are reachable from `roots` (the shader's own code).
pub fn reachable(roots: &str, modules: &[&str]) -> HashSet<String> {
    let defs: Vec<(usize, FunctionDef)> =
        modules.iter().enumerate().flat_map(|(m, text)| functions(text).into_iter().map(move |f| (m, f))).collect();
    // Code outside function bodies (constants, struct fields) can call functions too.
    let mut frontier: Vec<String> = identifiers(roots).into_iter().collect();
    for (m, text) in modules.iter().enumerate() {
        let mut last = 0;
        for (_, f) in defs.iter().filter(|(dm, _)| *dm == m) {
            frontier.extend(identifiers(&text[last..f.span.start]));
            last = f.span.end;
        }
        frontier.extend(identifiers(&text[last..]));
    }
    let mut keep: HashSet<String> = HashSet::new();
    while let Some(name) = frontier.pop() {
        if keep.contains(&name) {
            continue;
        }
        let mut found = false;
        // Every overload of the name, and everything each of them calls.
        for (m, f) in defs.iter().filter(|(_, f)| f.name == name) {
            found = true;
            let body = &modules[*m][f.span.clone()];
            frontier.extend(identifiers(body).into_iter().filter(|id| *id != name));
        }
        if found {
            keep.insert(name);
        }
    }
    keep
}

/// `text` with the definitions of functions not in `keep` replaced by blank lines.
pub fn prune(text: &str, keep: &HashSet<String>) -> String {
    let mut out = String::with_capacity(text.len());
    let mut last = 0;
    for f in functions(text) {
        if keep.contains(&f.name) {
            continue;
        }
        out.push_str(&text[last..f.span.start]);
        out.extend(std::iter::repeat_n('\n', text[f.span.clone()].matches('\n').count()));
        last = f.span.end;
    }
    out.push_str(&text[last..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const MATH: &str = "// math (helpers)\nconst float PI = 3.14159;\n\nfloat saturate(float x) { return clamp(x, 0.0, 1.0); }\nvec3 saturate(vec3 x) {\n    return clamp(x, vec3(0.0), vec3(half_one()));\n}\nfloat half_one() { return 1.0; }\n\n// Luminance, Rec. 709.\nfloat luminance(vec3 c) {\n    return dot(c, vec3(0.2126, 0.7152, 0.0722)); // { not a block }\n}\nstruct Unused { float a; };\nfloat unused_helper(float x) { return x * PI; }\n";

    #[test]
    fn finds_functions_and_skips_structs_and_comments() {
        let names: Vec<String> = functions(MATH).into_iter().map(|f| f.name).collect();
        assert_eq!(names, vec!["saturate", "saturate", "half_one", "luminance", "unused_helper"]);
        let lum = functions(MATH).into_iter().find(|f| f.name == "luminance").unwrap();
        assert!(MATH[lum.span.clone()].starts_with("float luminance"));
        assert!(MATH[lum.span.clone()].ends_with('}'));
    }

    #[test]
    fn keeps_what_is_reachable_across_modules_and_keeps_line_numbers() {
        let fog = "#include \"math.glsl\"\nvec4 fog_apply(vec3 c) {\n    return vec4(c, saturate(luminance(c)));\n}\nfloat fog_unused() { return 0.0; }\n";
        let keep = reachable("void main() { fog_apply(vec3(1.0)); }", &[MATH, fog]);
        let mut kept: Vec<&str> = keep.iter().map(String::as_str).collect();
        kept.sort();
        // `half_one` is reached only through the second overload of `saturate`.
        assert_eq!(kept, vec!["fog_apply", "half_one", "luminance", "saturate"]);
        let pruned = prune(MATH, &keep);
        assert_eq!(pruned.lines().count(), MATH.lines().count());
        assert!(!pruned.contains("unused_helper"));
        assert!(pruned.contains("struct Unused"), "non-function items stay");
        assert!(pruned.contains("vec3 saturate"), "overloads stay together");
        assert!(pruned.contains("const float PI"));
        let pruned_fog = prune(fog, &keep);
        assert!(!pruned_fog.contains("fog_unused") && pruned_fog.contains("fog_apply"));
    }

    #[test]
    fn preprocessor_guards_survive() {
        let text = "#if DOMAIN_SURFACE\nfloat a() { return 1.0; }\n#endif\nfloat b() { return 2.0; }\n";
        let keep: HashSet<String> = ["b".to_string()].into_iter().collect();
        assert_eq!(prune(text, &keep), "#if DOMAIN_SURFACE\n\n#endif\nfloat b() { return 2.0; }\n");
    }
}
