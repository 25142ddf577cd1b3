//! downpour-dsl: the material language and shader-pack compiler.
//!
//! Technical artists describe materials in TOML files (see the book's language reference).
//! This crate turns a folder of them into a shader pack:
//!
//! 1. [`parse`] validates each file against the language, with every error at `file:line:col`;
//! 2. [`includes`] loads and checks the GLSL include library;
//! 3. [`permutation`] counts each material's permutations arithmetically, checks budgets and
//!    enumerates them; [`key`] gives each one its stable key;
//! 4. [`codegen`] writes one GLSL source per permutation and stage, with [`layout`] deciding
//!    the descriptor layout and parameter block;
//! 5. [`compile`] runs glslang in-process, [`cache`] keeps its results by content;
//! 6. [`pack`] stores the result in one checked, versioned, deduplicated file.
//!
//! [`build`] strings these together. Nothing here knows about Vulkan: a build step needs only
//! this crate.

pub mod build;
pub mod cache;
pub mod checks;
pub mod codegen;
pub mod compile;
pub mod diagnostic;
pub mod effect;
pub mod effect_parse;
pub mod files;
pub mod frame;
pub mod includes;
pub mod key;
pub mod layout;
pub mod limits;
pub mod material;
pub mod mesh;
pub mod narrow;
pub mod pack;
pub mod parse;
pub mod permutation;
pub mod prune;
pub mod reach;
pub mod reference;
pub mod scene;
pub mod scene_parse;
pub mod stability;
pub mod structs;

pub use diagnostic::{Diagnostic, Diagnostics, SourceFile};
pub use key::PermutationKey;
