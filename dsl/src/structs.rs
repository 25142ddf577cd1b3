//! The std430 layout of the structs the include library declares: the element of a storage
//! buffer an effect declares (`[buffers.drops] element = "Particle"`) is one of them, and its
//! stride times the count is the buffer's size. Only what std430 buffers of the library need
//! is understood: scalars, vectors, square matrices, arrays of fixed length and structs
//! declared earlier in the same text.

use std::collections::BTreeMap;

/// Size and alignment of one struct under std430, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StructLayout {
    pub size: u64,
    pub align: u64,
}

impl StructLayout {
    /// The distance between consecutive elements of an array of this struct.
    pub fn stride(self) -> u64 {
        self.size.div_ceil(self.align) * self.align
    }
}

fn basic(ty: &str) -> Option<StructLayout> {
    let l = |size, align| Some(StructLayout { size, align });
    match ty {
        "float" | "int" | "uint" | "bool" => l(4, 4),
        "vec2" | "ivec2" | "uvec2" | "bvec2" => l(8, 8),
        "vec3" | "ivec3" | "uvec3" | "bvec3" => l(12, 16),
        "vec4" | "ivec4" | "uvec4" | "bvec4" => l(16, 16),
        "mat2" => l(16, 8),
        "mat3" => l(48, 16),
        "mat4" => l(64, 16),
        _ => None,
    }
}

fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("//") {
            let end = r.find('\n').unwrap_or(r.len());
            rest = &r[end..];
        } else if let Some(r) = rest.strip_prefix("/*") {
            let end = r.find("*/").map_or(r.len(), |e| e + 2);
            rest = &r[end..];
            out.push(' ');
        } else {
            let c = rest.chars().next().unwrap_or(' ');
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// The struct declarations of one GLSL text, in order, each laid out with the structs before
/// it (`known`, from modules included first, and those of this text). A struct with a member
/// this layout does not understand is left out with a reason.
pub fn layouts(text: &str, known: &mut BTreeMap<String, StructLayout>) -> Vec<(String, Result<StructLayout, String>)> {
    let text = strip_comments(text);
    let mut out = Vec::new();
    let mut rest = text.as_str();
    while let Some(at) = find_word(rest, "struct") {
        rest = &rest[at + "struct".len()..];
        let Some(open) = rest.find('{') else { break };
        let name = rest[..open].trim().to_string();
        let Some(close) = rest[open..].find('}') else { break };
        let body = &rest[open + 1..open + close];
        rest = &rest[open + close + 1..];
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue;
        }
        let layout = lay_out(body, known);
        if let Ok(l) = layout {
            known.insert(name.clone(), l);
        }
        out.push((name, layout));
    }
    out
}

fn find_word(text: &str, word: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = text[from..].find(word) {
        let at = from + i;
        let before = text[..at].chars().next_back();
        let after = text[at + word.len()..].chars().next();
        let ident = |c: Option<char>| c.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ident(before) && !ident(after) {
            return Some(at);
        }
        from = at + word.len();
    }
    None
}

fn lay_out(body: &str, known: &BTreeMap<String, StructLayout>) -> Result<StructLayout, String> {
    let (mut offset, mut align) = (0u64, 1u64);
    for member in body.split(';').map(str::trim).filter(|m| !m.is_empty()) {
        let mut words = member.split_whitespace();
        let ty = words.next().unwrap_or_default();
        let names: String = words.collect::<Vec<_>>().join(" ");
        let t = basic(ty)
            .or_else(|| known.get(ty).copied())
            .ok_or_else(|| format!("member type `{ty}` is not laid out"))?;
        for name in names.split(',').map(str::trim) {
            let count = match (name.find('['), name.find(']')) {
                (Some(a), Some(b)) if b > a => name[a + 1..b]
                    .trim()
                    .parse::<u64>()
                    .map_err(|_| format!("array `{name}` needs a number as its length"))?,
                _ => 1,
            };
            let (size, a) = if name.contains('[') { (t.stride() * count, t.align) } else { (t.size, t.align) };
            offset = offset.div_ceil(a) * a + size;
            align = align.max(a);
        }
    }
    Ok(StructLayout { size: offset.div_ceil(align) * align, align })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(text: &str) -> StructLayout {
        let mut known = BTreeMap::new();
        layouts(text, &mut known).pop().expect("a struct").1.expect("laid out")
    }

    #[test]
    fn vectors_align_to_their_std430_boundaries() {
        assert_eq!(one("struct P { vec4 a; vec4 b; };").stride(), 32);
        // vec3 aligns to 16; a float fits in its fourth component.
        assert_eq!(one("struct P { vec3 a; float b; };").stride(), 16);
        assert_eq!(one("struct P { float b; vec3 a; };").stride(), 32);
        assert_eq!(one("struct P { vec2 a; float b; };").stride(), 16);
        assert_eq!(one("struct P { float a; float b; float c; };").stride(), 12);
        assert_eq!(one("struct P { mat4 m; uint id; };").stride(), 80);
        // std430 arrays of scalars are tightly packed.
        assert_eq!(one("struct P { float w[3]; };").stride(), 12);
        assert_eq!(one("struct P { vec3 w[2]; };").stride(), 32);
    }

    #[test]
    fn comments_are_ignored_and_earlier_structs_nest() {
        let mut known = BTreeMap::new();
        let text = "// struct Fake { vec4 x; };\nstruct A { vec2 p; }; /* struct B */\nstruct C { A a; float t; };";
        let all = layouts(text, &mut known);
        let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["A", "C"]);
        assert_eq!(known["C"].stride(), 16);
    }

    #[test]
    fn an_unknown_member_type_is_a_reason_not_a_size() {
        let mut known = BTreeMap::new();
        let all = layouts("struct P { sampler2D s; };", &mut known);
        assert!(all[0].1.as_ref().unwrap_err().contains("sampler2D"));
        assert!(known.is_empty());
    }
}
