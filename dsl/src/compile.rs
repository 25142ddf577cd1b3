//! In-process compilation of generated GLSL to SPIR-V (Vulkan 1.2, SPIR-V 1.5) with glslang.
//! `#include`s are resolved by glslang's include callback against the [`IncludeLibrary`];
//! a module reached twice in one shader is included once. glslang's messages name the file
//! given by the nearest `#line` (the material file, or the include file), so each error maps
//! back to a [`Diagnostic`] at the author's line.

use std::collections::HashSet;
use std::sync::Arc;

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderMessage, ShaderSource, ShaderStage, SourceLanguage, SpirvVersion,
    Target, VulkanVersion,
};

use crate::codegen::Included;
use crate::diagnostic::{Diagnostic, Diagnostics, SourceFile};
use crate::includes::IncludeLibrary;
use crate::material::Stage;

/// Identifies the compiler and its options in cache keys: a change here invalidates the cache.
pub const COMPILER_ID: &str = concat!(
    "downpour-dsl ",
    env!("CARGO_PKG_VERSION"),
    " / glslang-sys 0.9.2+e1b562a / vulkan1.2 spirv1.5 / messages default+vulkan+spv"
);

struct LibraryIncluder<'a> {
    library: &'a IncludeLibrary,
    /// The stage's pruned modules.
    modules: &'a [Included],
    seen: HashSet<String>,
}

impl IncludeHandler for LibraryIncluder<'_> {
    fn include(&mut self, _ty: IncludeType, header: &str, _includer: &str, _depth: usize) -> Option<IncludeResult> {
        let module = self.library.resolve(header)?;
        let pruned = self.modules.iter().find(|m| m.name == module.name)?;
        // Each module once per shader: a second `#include` of it expands to nothing.
        let data = if self.seen.insert(module.name.clone()) { pruned.text.clone() } else { String::new() };
        Some(IncludeResult { name: module.file.name.clone(), data })
    }
}

fn glslang_stage(stage: Stage) -> ShaderStage {
    match stage {
        Stage::Vertex => ShaderStage::Vertex,
        Stage::Fragment => ShaderStage::Fragment,
        Stage::Compute => ShaderStage::Compute,
    }
}

/// Compile one generated stage. `files` are the sources a message may point into (the
/// material file); include files are found through the library.
pub fn compile_glsl(
    source: &str,
    stage: Stage,
    library: &IncludeLibrary,
    modules: &[Included],
    files: &[Arc<SourceFile>],
) -> Result<Vec<u32>, Diagnostics> {
    let Some(compiler) = Compiler::acquire() else {
        return Err(Diagnostic::plain("the glslang compiler could not be initialised").into());
    };
    let source = ShaderSource::from(source);
    let options = CompilerOptions {
        source_language: SourceLanguage::GLSL,
        target: Target::Vulkan { version: VulkanVersion::Vulkan1_2, spirv_version: SpirvVersion::SPIRV1_5 },
        version_profile: None,
        messages: ShaderMessage::DEFAULT | ShaderMessage::VULKAN_RULES | ShaderMessage::SPV_RULES,
    };
    let mut includer = LibraryIncluder { library, modules, seen: HashSet::new() };
    let input =
        ShaderInput::new(&source, glslang_stage(stage), &options, None::<&[(&str, Option<&str>)]>, Some(&mut includer))
            .map_err(|e| Diagnostics::from(Diagnostic::plain(format!("glslang rejected the shader input: {e}"))))?;
    let shader = compiler.create_shader(input).map_err(|e| map_error(&e, library, files))?;
    shader.compile().map_err(|e| map_error(&e, library, files))
}

fn map_error(err: &glslang::error::GlslangError, library: &IncludeLibrary, files: &[Arc<SourceFile>]) -> Diagnostics {
    use glslang::error::GlslangError as E;
    let log = match err {
        E::PreprocessError(l) | E::ParseError(l) | E::LinkError(l) | E::MapIoError(l) => l.log.clone(),
        other => return Diagnostic::plain(format!("glslang: {other}")).into(),
    };
    map_log(&log, library, files)
}

/// Turn glslang's info log into diagnostics. Lines look like
/// `ERROR: materials/x.toml:12: 'foo' : undeclared identifier`.
pub fn map_log(log: &str, library: &IncludeLibrary, files: &[Arc<SourceFile>]) -> Diagnostics {
    let mut diags = Diagnostics::default();
    // The lines already reported: glslang goes on past an error in a statement and reports
    // what follows from it (a `*` of the unknown field's type), at a column it cannot know.
    let mut reported: HashSet<(String, usize)> = HashSet::new();
    for line in log.lines() {
        let Some(rest) = line.strip_prefix("ERROR: ") else { continue };
        // glslang's closing remarks repeat the error before them.
        if rest.contains("compilation terminated") || rest.ends_with("compilation errors.  No code generated.") {
            continue;
        }
        if let Some(d) = locate(rest, library, files) {
            if let (Some(file), Some(span)) = (&d.file, &d.span) {
                if !reported.insert((file.name.clone(), file.line_col(span.start).0)) {
                    continue;
                }
            }
            diags.push(d);
        } else if !rest.trim().is_empty() {
            diags.push(Diagnostic::plain(format!("glslang: {rest}")));
        }
    }
    if diags.is_empty() {
        diags.push(Diagnostic::plain(format!("glslang failed: {}", log.trim())));
    }
    diags
}

fn locate(rest: &str, library: &IncludeLibrary, files: &[Arc<SourceFile>]) -> Option<Diagnostic> {
    // `name:line: message` or `name:line:col: message`.
    let mut parts = rest.splitn(3, ':');
    let name = parts.next()?.trim();
    let line: usize = parts.next()?.trim().parse().ok()?;
    let mut message = parts.next()?.trim().to_string();
    let file = files.iter().find(|f| f.name == name).cloned().or_else(|| {
        library
            .module_names()
            .iter()
            .filter_map(|m| library.get(m))
            .find(|m| m.file.name == name)
            .map(|m| m.file.clone())
    })?;
    // glslang quotes the offending token first: `'foo' : undeclared identifier`.
    let token = message.strip_prefix('\'').and_then(|m| m.split_once('\'')).map(|(t, _)| t.to_string());
    let line_start = file.line_offset(line);
    let line_text = file.text[line_start..].lines().next().unwrap_or("");
    let (start, len) =
        match token.as_deref().filter(|t| !t.is_empty()).and_then(|t| line_text.find(t).map(|i| (i, t.len()))) {
            Some((i, l)) => (line_start + i, l),
            None => {
                let indent = line_text.len() - line_text.trim_start().len();
                (line_start + indent, line_text.trim().len())
            }
        };
    if let Some((tok, tail)) = message.split_once(" : ") {
        if token.is_some() {
            message = format!("{tail}: {tok}");
        }
    }
    let d =
        Diagnostic::at(&file, start..start + len, format!("GLSL: {message}")).with_label("glslang reports this line");
    // A name the code cannot see that an include module defines: the module is missing from
    // `uses` (glslang calls an unknown function "no matching overloaded function").
    let unseen = message.contains("no matching overloaded function found") || message.contains("undeclared identifier");
    let home = token.as_deref().filter(|_| unseen).and_then(|t| defining_module(library, t));
    Some(match home {
        Some(module) => d.with_hint(format!(
            "`{}` is defined in the include module `{module}`: add \"{module}\" to the code block's `uses` (if it is there, the arguments do not match its signature)",
            token.unwrap_or_default()
        )),
        None => d,
    })
}

/// The include module whose top level defines the function or constant `name`, if one does.
fn defining_module(library: &IncludeLibrary, name: &str) -> Option<String> {
    let call = format!(" {name}(");
    let constant = format!(" {name} =");
    library.module_names().into_iter().find(|m| {
        library.get(m).is_some_and(|module| {
            module.file.text.lines().any(|line| {
                line.starts_with(|c: char| c.is_ascii_alphabetic())
                    && !line.starts_with("//")
                    && (line.contains(&call) || (line.starts_with("const ") && line.contains(&constant)))
            })
        })
    })
}
