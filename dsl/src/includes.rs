//! The include library: every `*.glsl` file under the includes folder is a module named by its
//! path without the extension (`fog`, `post/kawase`). Modules include each other with
//! `#include "name.glsl"`, paths relative to the library root. The library is checked as a
//! whole when loaded: an include that names no module, leaves the library, or closes a cycle is
//! an error at the line of the `#include`.
//!
//! The same resolver serves glslang's include callback ([`crate::compile`]) and the transitive
//! closure written into each generated header, so what is compiled and what is reviewed agree.

use std::collections::{BTreeMap, HashSet};
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::diagnostic::{Diagnostic, Diagnostics, SourceFile};

/// One module of the library.
#[derive(Debug, Clone)]
pub struct IncludeModule {
    pub name: String,
    pub file: Arc<SourceFile>,
    /// `(module included, span of the path in the directive)`, in file order.
    pub includes: Vec<(String, Range<usize>)>,
    /// First 8 hex digits of BLAKE3 of the file's text.
    pub hash: String,
}

/// The loaded, checked include library.
#[derive(Debug, Clone, Default)]
pub struct IncludeLibrary {
    /// Display prefix of the folder (`includes`), used in messages and `#line` names.
    pub prefix: String,
    modules: BTreeMap<String, IncludeModule>,
}

impl IncludeLibrary {
    /// Load and check every module under `dir`. `prefix` is how the folder is named in
    /// diagnostics (usually the path as given).
    pub fn load(dir: &Path, prefix: &str) -> Result<IncludeLibrary, Diagnostics> {
        let mut files = Vec::new();
        collect_glsl(dir, dir, &mut files).map_err(|e| {
            Diagnostics::from(Diagnostic::in_file(prefix, dir, format!("cannot read the include library: {e}")))
        })?;
        files.sort();
        let mut diags = Diagnostics::default();
        let mut modules = BTreeMap::new();
        let root = fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        for rel in files {
            let rel_text = rel.to_string_lossy().replace('\\', "/");
            let display = format!("{}/{}", prefix.trim_end_matches('/'), rel_text);
            let path = dir.join(&rel);
            // One path policy: what the library reads is inside it, symbolic links resolved, and
            // a regular file; nothing of a file outside is read, let alone shown.
            match fs::canonicalize(&path) {
                Ok(real) if !real.starts_with(&root) => {
                    diags.push(
                        Diagnostic::in_file(&display, &path, "include is a link to a file outside the include library")
                            .with_hint("an include module is a file of the library's folder; copy the file in instead of linking to it"),
                    );
                    continue;
                }
                Ok(real) if !real.is_file() => {
                    diags.push(Diagnostic::in_file(&display, &path, "include is not a regular file"));
                    continue;
                }
                _ => {}
            }
            let bytes = match crate::files::read_regular(&path, crate::files::MAX_SOURCE_BYTES) {
                Ok(b) => b,
                Err(e) => {
                    diags.push(Diagnostic::in_file(&display, &path, format!("cannot read include: {e}")));
                    continue;
                }
            };
            let Ok(text) = String::from_utf8(bytes) else {
                diags.push(Diagnostic::in_file(&display, &path, "include file is not UTF-8 text"));
                continue;
            };
            let name = rel_text.trim_end_matches(".glsl").to_string();
            let hash = blake3::hash(text.as_bytes()).to_hex()[..8].to_string();
            let file = Arc::new(SourceFile::new(display, path, text));
            let includes = scan_includes(&file, &mut diags);
            modules.insert(name.clone(), IncludeModule { name, file, includes, hash });
        }
        let library = IncludeLibrary { prefix: prefix.trim_end_matches('/').to_string(), modules };
        library.check(&mut diags);
        if diags.is_empty() {
            Ok(library)
        } else {
            Err(diags)
        }
    }

    /// Every module name, sorted.
    pub fn module_names(&self) -> Vec<String> {
        self.modules.keys().cloned().collect()
    }

    pub fn get(&self, name: &str) -> Option<&IncludeModule> {
        self.modules.get(name)
    }

    pub fn content_hash(&self, name: &str) -> &str {
        self.modules.get(name).map_or("missing", |m| m.hash.as_str())
    }

    /// The path written in an `#include` directive for a module.
    pub fn include_path(&self, name: &str) -> String {
        format!("{name}.glsl")
    }

    /// Resolve the path of an `#include` directive to a module.
    pub fn resolve(&self, header: &str) -> Option<&IncludeModule> {
        self.modules.get(header.trim_end_matches(".glsl"))
    }

    /// All modules reached from `roots`, each after the modules it includes.
    pub fn closure(&self, roots: &[String]) -> Vec<String> {
        let mut out = Vec::new();
        let mut seen = HashSet::new();
        for r in roots {
            self.visit(r, &mut seen, &mut out);
        }
        out
    }

    fn visit(&self, name: &str, seen: &mut HashSet<String>, out: &mut Vec<String>) {
        if !seen.insert(name.to_string()) {
            return;
        }
        if let Some(m) = self.modules.get(name) {
            for (dep, _) in &m.includes {
                self.visit(dep, seen, out);
            }
        }
        out.push(name.to_string());
    }

    /// The std430 layout of every struct the library declares, by name (modules after those
    /// they include, so a struct may hold one of an included module's).
    pub fn struct_layouts(&self) -> BTreeMap<String, crate::structs::StructLayout> {
        let mut known = BTreeMap::new();
        for name in self.closure(&self.module_names()) {
            if let Some(m) = self.modules.get(&name) {
                crate::structs::layouts(&m.file.text, &mut known);
            }
        }
        known
    }

    /// The source with every `#include` replaced by the module's text (each module once, with
    /// `#line` directives), as a standalone compiler that knows nothing of the library needs it.
    /// `text_of` gives the text to inline for a module (the pruned text of a stage), or `None`
    /// for the library's own.
    pub fn flatten(&self, source: &str, name: &str, text_of: &dyn Fn(&str) -> Option<String>) -> String {
        let mut out = String::with_capacity(source.len() * 2);
        let mut seen = HashSet::new();
        self.flatten_into(source, name, text_of, &mut seen, &mut out);
        out
    }

    fn flatten_into(
        &self,
        text: &str,
        name: &str,
        text_of: &dyn Fn(&str) -> Option<String>,
        seen: &mut HashSet<String>,
        out: &mut String,
    ) {
        for (i, line) in text.lines().enumerate() {
            let target = line
                .trim_start()
                .strip_prefix("#include")
                .map(str::trim)
                .and_then(|r| r.strip_prefix('"'))
                .and_then(|r| r.split('"').next());
            match target.and_then(|t| self.resolve(t)) {
                Some(module) => {
                    if seen.insert(module.name.clone()) {
                        out.push_str(&format!("#line 1 \"{}\"\n", module.file.name));
                        let text = text_of(&module.name).unwrap_or_else(|| module.file.text.clone());
                        self.flatten_into(&text, &module.file.name, text_of, seen, out);
                        out.push_str(&format!("#line {} \"{name}\"\n", i + 2));
                    } else {
                        // Already expanded: keep the line so the numbering stays right.
                        out.push('\n');
                    }
                }
                None => {
                    out.push_str(line);
                    out.push('\n');
                }
            }
        }
    }

    /// Unknown targets and cycles, each reported once at the directive that causes it.
    fn check(&self, diags: &mut Diagnostics) {
        for m in self.modules.values() {
            for (dep, span) in &m.includes {
                if !self.modules.contains_key(dep) {
                    let names: Vec<&str> = self.modules.keys().map(String::as_str).collect();
                    let mut d =
                        Diagnostic::at(&m.file, span.clone(), format!("`#include` names unknown module `{dep}`"))
                            .with_label("no such file in the include library");
                    if let Some(best) = crate::parse::closest(dep, &names) {
                        d = d.with_hint(format!("did you mean `{best}.glsl`?"));
                    }
                    diags.push(d);
                }
            }
        }
        // Depth-first search with colours; a back edge is a cycle.
        #[derive(Clone, Copy, PartialEq)]
        enum Colour {
            White,
            Grey,
            Black,
        }
        let mut colour: BTreeMap<&str, Colour> = self.modules.keys().map(|k| (k.as_str(), Colour::White)).collect();
        let mut stack: Vec<&str> = Vec::new();
        fn dfs<'a>(
            lib: &'a IncludeLibrary,
            name: &'a str,
            colour: &mut BTreeMap<&'a str, Colour>,
            stack: &mut Vec<&'a str>,
            diags: &mut Diagnostics,
        ) {
            colour.insert(name, Colour::Grey);
            stack.push(name);
            let m = &lib.modules[name];
            for (dep, span) in &m.includes {
                match colour.get(dep.as_str()).copied() {
                    Some(Colour::Grey) => {
                        let start = stack.iter().position(|s| *s == dep).unwrap_or(0);
                        let mut cycle: Vec<String> = stack[start..].iter().map(|s| format!("{s}.glsl")).collect();
                        cycle.push(format!("{dep}.glsl"));
                        diags.push(
                            Diagnostic::at(&m.file, span.clone(), format!("include cycle: {}", cycle.join(" → ")))
                                .with_label("this include closes the cycle")
                                .with_hint("move what both files need into a third module that neither includes back"),
                        );
                    }
                    Some(Colour::White) => dfs(lib, &lib.modules[dep].name, colour, stack, diags),
                    _ => {}
                }
            }
            stack.pop();
            colour.insert(name, Colour::Black);
        }
        for name in self.modules.keys() {
            if colour[name.as_str()] == Colour::White {
                dfs(self, name, &mut colour, &mut stack, diags);
            }
        }
    }
}

fn collect_glsl(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let path = entry.path();
        if entry.file_type()?.is_dir() {
            collect_glsl(root, &path, out)?;
        } else if path.extension().is_some_and(|e| e == "glsl") {
            if let Ok(rel) = path.strip_prefix(root) {
                out.push(rel.to_path_buf());
            }
        }
    }
    Ok(())
}

/// Find `#include "x.glsl"` directives. Escaping paths are reported here, as they are found.
fn scan_includes(file: &Arc<SourceFile>, diags: &mut Diagnostics) -> Vec<(String, Range<usize>)> {
    let mut out = Vec::new();
    let mut offset = 0;
    let mut in_block_comment = false;
    for line in file.text.split_inclusive('\n') {
        let line_start = offset;
        offset += line.len();
        let trimmed = line.trim_start();
        if in_block_comment {
            if line.contains("*/") {
                in_block_comment = false;
            }
            continue;
        }
        if trimmed.starts_with("/*") && !trimmed.contains("*/") {
            in_block_comment = true;
            continue;
        }
        let Some(rest) = trimmed.strip_prefix('#') else { continue };
        let Some(rest) = rest.trim_start().strip_prefix("include") else { continue };
        let lead = line.len() - trimmed.len();
        let after = rest.trim_start();
        let quote_pos = line_start + lead + 1 + (trimmed.len() - 1 - after.len());
        let Some(body) = after.strip_prefix('"') else {
            diags.push(
                Diagnostic::at(
                    file,
                    quote_pos..line_start + line.trim_end().len(),
                    "`#include` must name a file in double quotes",
                )
                .with_hint("write `#include \"math.glsl\"`"),
            );
            continue;
        };
        let Some(end) = body.find('"') else {
            diags.push(Diagnostic::at(
                file,
                quote_pos..line_start + line.trim_end().len(),
                "unterminated `#include` path",
            ));
            continue;
        };
        let target = &body[..end];
        let span = quote_pos..quote_pos + end + 2;
        if target.contains("..") || target.starts_with('/') || target.contains('\\') || target.contains(':') {
            diags.push(
                Diagnostic::at(file, span, format!("include path `{target}` leaves the include library"))
                    .with_label("paths are relative to the library root and stay inside it")
                    .with_hint("name a module of the library, such as `math.glsl`"),
            );
            continue;
        }
        if !target.ends_with(".glsl") {
            diags.push(Diagnostic::at(file, span, format!("include path `{target}` must end in .glsl")));
            continue;
        }
        out.push((target.trim_end_matches(".glsl").to_string(), span));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn library(files: &[(&str, &str)]) -> Result<IncludeLibrary, Diagnostics> {
        let dir = tempfile::tempdir().unwrap();
        for (name, text) in files {
            let path = dir.path().join(name);
            fs::create_dir_all(path.parent().unwrap()).unwrap();
            fs::write(path, text).unwrap();
        }
        IncludeLibrary::load(dir.path(), "includes")
    }

    #[test]
    fn commented_includes_are_not_followed() {
        let lib = library(&[
            ("a.glsl", "// #include \"missing.glsl\"\n/*\n#include \"missing.glsl\"\n*/\n#include \"b.glsl\"\n"),
            ("b.glsl", "float b() { return 1.0; }\n"),
        ])
        .unwrap();
        assert_eq!(lib.closure(&["a".into()]), vec!["b".to_string(), "a".to_string()]);
    }

    #[test]
    fn closure_lists_dependencies_first_and_once() {
        let lib = library(&[
            ("math.glsl", ""),
            ("fog.glsl", "#include \"math.glsl\"\n"),
            ("post/glow.glsl", "#include \"math.glsl\"\n#include \"fog.glsl\"\n"),
        ])
        .unwrap();
        assert_eq!(lib.closure(&["post/glow".into(), "fog".into()]), vec!["math", "fog", "post/glow"]);
    }

    #[test]
    fn cycles_are_reported_at_the_closing_include() {
        let err = library(&[("a.glsl", "#include \"b.glsl\"\n"), ("b.glsl", "\n\n#include \"a.glsl\"\n")]).unwrap_err();
        assert_eq!(err.len(), 1);
        assert_eq!(err.0[0].location().unwrap(), "includes/b.glsl:3:10");
        assert!(err.0[0].message.contains("a.glsl → b.glsl → a.glsl"), "{}", err.0[0].message);
    }

    #[test]
    fn escapes_and_unknown_targets_are_errors() {
        let err = library(&[("a.glsl", "#include \"../x.glsl\"\n#include \"/etc/y.glsl\"\n#include \"nope.glsl\"\n")])
            .unwrap_err();
        let messages: Vec<String> = err.0.iter().map(|d| format!("{} {}", d.location().unwrap(), d.message)).collect();
        assert_eq!(
            messages,
            vec![
                "includes/a.glsl:1:10 include path `../x.glsl` leaves the include library",
                "includes/a.glsl:2:10 include path `/etc/y.glsl` leaves the include library",
                "includes/a.glsl:3:10 `#include` names unknown module `nope`",
            ]
        );
    }

    #[test]
    fn flatten_inlines_each_module_once_with_line_directives() {
        let lib = library(&[("math.glsl", "float m;\n"), ("fog.glsl", "#include \"math.glsl\"\nfloat f;\n")]).unwrap();
        let flat = lib.flatten(
            "#version 450\n#include \"fog.glsl\"\n#include \"math.glsl\"\nvoid main() {}\n",
            "top.frag",
            &|_| None,
        );
        assert_eq!(
            flat,
            "#version 450\n#line 1 \"includes/fog.glsl\"\n#line 1 \"includes/math.glsl\"\nfloat m;\n#line 2 \"includes/fog.glsl\"\nfloat f;\n#line 3 \"top.frag\"\n\nvoid main() {}\n"
        );
    }
}
