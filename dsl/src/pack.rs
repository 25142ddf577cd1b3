//! The shader pack: one file holding every compiled permutation of a build.
//!
//! ```text
//! offset  size  field
//! 0       8     magic "DPOURPAK"
//! 8       4     format version (u32 LE), currently 4 (2 added the effect files, 4 the
//!               materials' texture parameters)
//! 12      4     blob count (u32 LE)
//! 16      8     manifest length in bytes (u64 LE)
//! 24      8     blob area length in bytes (u64 LE)
//! 32      n     manifest: UTF-8 JSON (see [`Manifest`])
//! ...     48·k  blob table: BLAKE3 hash (32), offset in blob area (u64 LE), length (u64 LE)
//! ...     m     blob area: SPIR-V modules, each 4-byte aligned, each stored once
//! end-32  32    BLAKE3 of every byte before it
//! ```
//!
//! The writer produces the same bytes for the same input (sorted manifest, no timestamps) and
//! writes atomically: a temporary file in the same folder, then a rename. The reader checks the
//! magic, the version, every length and the checksum before it trusts anything.

use std::fs;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::key::PermutationKey;
use crate::layout::Reflection;
use crate::material::Stage;

pub const MAGIC: &[u8; 8] = b"DPOURPAK";
pub const FORMAT_VERSION: u32 = 4;
/// Bytes of the header: magic, format version, module count (u32), manifest and blob-area
/// lengths (u64), little-endian.
pub const HEADER_LEN: usize = 32;
/// Bytes of a blob-table entry: the module's BLAKE3 hash, then its offset and length in the blob
/// area (u64 each).
pub const BLOB_ENTRY_LEN: usize = 48;
/// Bytes of the trailing BLAKE3 checksum of everything before it.
pub const CHECKSUM_LEN: usize = 32;

/// Per-axis arithmetic of a material, as recorded in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisEntry {
    pub name: String,
    pub values: Vec<String>,
    /// The passes whose permutations vary along this axis; in the others it is not in the key.
    pub passes: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaterialEntry {
    pub name: String,
    pub file: String,
    pub domain: String,
    pub blend: String,
    pub passes: Vec<String>,
    /// Its texture parameters (see [`crate::frame::MaterialInfo::textures`]).
    pub textures: Vec<String>,
    pub axes: Vec<AxisEntry>,
    pub permutations: u64,
    /// Permutations per pass.
    pub per_pass: Vec<(String, u64)>,
    pub excluded: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageEntry {
    pub stage: Stage,
    /// BLAKE3 of the generated GLSL.
    pub source: String,
    /// Index into the blob table.
    pub module: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PermutationEntry {
    pub key: PermutationKey,
    pub material: String,
    pub pass: String,
    /// `(axis, value)` in the material's axis order.
    pub axes: Vec<(String, String)>,
    pub stages: Vec<StageEntry>,
    /// Index into [`Manifest::layouts`]: the reflection of this permutation.
    pub layout: u32,
    /// Why a scene build includes the permutation (`object street in pass main`); empty in a
    /// whole-library pack.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reasons: Vec<String>,
}

/// One effect file in a pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectSource {
    pub name: String,
    /// The file's display name (`materials/post/glow.effect.toml`).
    pub file: String,
    pub text: String,
    /// The std430 stride of each buffer element struct the effect names, from the include
    /// library the pack was built with (the runtime has no includes).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub strides: Vec<(String, u64)>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PackStats {
    pub stage_sources: u64,
    pub unique_sources: u64,
    pub stage_modules: u64,
    pub unique_modules: u64,
    pub spirv_bytes: u64,
    pub spirv_bytes_before_dedup: u64,
}

impl PackStats {
    /// Stage modules referenced per module stored: 1.0 means nothing was shared.
    pub fn dedup_ratio(&self) -> f64 {
        if self.unique_modules == 0 {
            1.0
        } else {
            self.stage_modules as f64 / self.unique_modules as f64
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format_version: u32,
    pub generator: String,
    pub compiler: String,
    pub materials: Vec<MaterialEntry>,
    /// Sorted by material, then pass, then key.
    pub permutations: Vec<PermutationEntry>,
    /// Distinct reflections; permutations refer to them by index.
    pub layouts: Vec<Reflection>,
    /// The library's effect files, as written: the runtime parses them again, so a problem
    /// is still reported at the effect file's line.
    pub effects: Vec<EffectSource>,
    pub stats: PackStats,
}

/// An effect family of the library: one folder under `materials/` (its effect files and their
/// materials), with its share of the pack.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Family {
    pub name: String,
    pub materials: Vec<String>,
    pub permutations: u64,
    pub effects: Vec<String>,
}

/// The family of a library file: the folder it sits in under the materials root
/// (`materials/rain/splash.toml` is `rain`), or `(root)` for a file directly in it.
fn family_of(file: &str) -> String {
    let parts: Vec<&str> = file.split('/').collect();
    match parts.len() {
        0..=2 => "(root)".to_owned(),
        n => parts[n - 2].to_owned(),
    }
}

impl Manifest {
    /// The pack's permutations as a tree: each material, its passes, then one level per axis
    /// that varies in the pass, in the material's axis order, down to the permutation keys.
    /// `material` keeps one material's.
    pub fn permutation_tree(&self, material: Option<&str>) -> String {
        let mut perms: Vec<&PermutationEntry> =
            self.permutations.iter().filter(|p| material.is_none_or(|m| p.material == m)).collect();
        // In the order the material declares its passes and each axis's values.
        let order = |p: &PermutationEntry| -> (String, usize, Vec<usize>) {
            let m = self.materials.iter().find(|m| m.name == p.material);
            let pass = m.and_then(|m| m.passes.iter().position(|x| *x == p.pass)).unwrap_or(usize::MAX);
            let values = p
                .axes
                .iter()
                .map(|(a, v)| {
                    m.and_then(|m| m.axes.iter().find(|x| x.name == *a))
                        .and_then(|x| x.values.iter().position(|y| y == v))
                        .unwrap_or(usize::MAX)
                })
                .collect();
            (p.material.clone(), pass, values)
        };
        perms.sort_by_cached_key(|p| order(p));
        let mut out = String::new();
        let mut i = 0;
        while i < perms.len() {
            let name = &perms[i].material;
            let end = i + perms[i..].iter().take_while(|p| p.material == *name).count();
            out.push_str(&format!("{name} ({} permutations)\n", end - i));
            let group: Vec<TreePath> = perms[i..end]
                .iter()
                .map(|p| {
                    let path = std::iter::once(format!("pass {}", p.pass))
                        .chain(p.axes.iter().map(|(a, v)| format!("{a} = {v}")))
                        .collect();
                    (path, p.key.to_string())
                })
                .collect();
            tree_level(&group, 0, "", &mut out);
            i = end;
        }
        out
    }

    /// The pack's materials and effects grouped by family, in name order.
    pub fn families(&self) -> Vec<Family> {
        let mut families: std::collections::BTreeMap<String, Family> = std::collections::BTreeMap::new();
        let new =
            |name: &String| Family { name: name.clone(), materials: Vec::new(), permutations: 0, effects: Vec::new() };
        for m in &self.materials {
            let f = families.entry(family_of(&m.file)).or_insert_with_key(new);
            f.materials.push(m.name.clone());
            f.permutations += m.permutations;
        }
        for e in &self.effects {
            families.entry(family_of(&e.file)).or_insert_with_key(new).effects.push(e.name.clone());
        }
        families.into_values().collect()
    }
}

/// A pack in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Pack {
    pub manifest: Manifest,
    /// SPIR-V modules, indexed by the blob table.
    pub modules: Vec<Vec<u32>>,
    pub module_hashes: Vec<[u8; 32]>,
}

#[derive(Debug, Error)]
pub enum PackError {
    #[error("cannot read pack {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path} is not a downpour shader pack (bad magic bytes)")]
    BadMagic { path: String },
    #[error("{path} is a shader pack of format version {found}; this build reads version {expected}. Rebuild it with `downpour build`")]
    Version { path: String, found: u32, expected: u32 },
    #[error("{path} is truncated: {what}")]
    Truncated { path: String, what: String },
    #[error("{path} is corrupt: its checksum does not match its contents")]
    Checksum { path: String },
    #[error("{path} is corrupt: {what}")]
    Corrupt { path: String, what: String },
}

impl Pack {
    pub fn to_bytes(&self) -> Vec<u8> {
        let manifest = serde_json::to_vec(&self.manifest).expect("the manifest is plain data");
        let mut table = Vec::with_capacity(self.modules.len() * BLOB_ENTRY_LEN);
        let mut blobs: Vec<u8> = Vec::new();
        for (words, hash) in self.modules.iter().zip(&self.module_hashes) {
            let offset = blobs.len() as u64;
            for w in words {
                blobs.extend_from_slice(&w.to_le_bytes());
            }
            table.extend_from_slice(hash);
            table.extend_from_slice(&offset.to_le_bytes());
            table.extend_from_slice(&((words.len() * 4) as u64).to_le_bytes());
        }
        let mut out = Vec::with_capacity(HEADER_LEN + manifest.len() + table.len() + blobs.len() + CHECKSUM_LEN);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(self.modules.len() as u32).to_le_bytes());
        out.extend_from_slice(&(manifest.len() as u64).to_le_bytes());
        out.extend_from_slice(&(blobs.len() as u64).to_le_bytes());
        out.extend_from_slice(&manifest);
        out.extend_from_slice(&table);
        out.extend_from_slice(&blobs);
        let checksum = blake3::hash(&out);
        out.extend_from_slice(checksum.as_bytes());
        out
    }

    pub fn from_bytes(bytes: &[u8], path: &str) -> Result<Pack, PackError> {
        let truncated = |what: &str| PackError::Truncated { path: path.into(), what: what.into() };
        let corrupt = |what: String| PackError::Corrupt { path: path.into(), what };
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(PackError::BadMagic { path: path.into() });
        }
        if bytes.len() < HEADER_LEN {
            return Err(truncated("the header is incomplete"));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(PackError::Version { path: path.into(), found: version, expected: FORMAT_VERSION });
        }
        let count = u32_at(12) as usize;
        let manifest_len = usize::try_from(u64_at(16)).map_err(|_| corrupt("manifest length overflows".into()))?;
        let blobs_len = usize::try_from(u64_at(24)).map_err(|_| corrupt("blob area length overflows".into()))?;
        let expected = HEADER_LEN
            .checked_add(manifest_len)
            .and_then(|n| n.checked_add(count.checked_mul(BLOB_ENTRY_LEN)?))
            .and_then(|n| n.checked_add(blobs_len))
            .and_then(|n| n.checked_add(CHECKSUM_LEN))
            .ok_or_else(|| corrupt("section lengths overflow".into()))?;
        if bytes.len() < expected {
            return Err(truncated(&format!("{} bytes, the header announces {expected}", bytes.len())));
        }
        if bytes.len() > expected {
            return Err(corrupt(format!("{} trailing bytes after the checksum", bytes.len() - expected)));
        }
        let body = &bytes[..expected - CHECKSUM_LEN];
        if blake3::hash(body).as_bytes() != &bytes[expected - CHECKSUM_LEN..] {
            return Err(PackError::Checksum { path: path.into() });
        }
        let manifest: Manifest = serde_json::from_slice(&bytes[HEADER_LEN..HEADER_LEN + manifest_len])
            .map_err(|e| corrupt(format!("manifest: {e}")))?;
        let table_start = HEADER_LEN + manifest_len;
        let blob_start = table_start + count * BLOB_ENTRY_LEN;
        let mut modules = Vec::with_capacity(count);
        let mut module_hashes = Vec::with_capacity(count);
        for i in 0..count {
            let e = table_start + i * BLOB_ENTRY_LEN;
            let hash: [u8; 32] = bytes[e..e + 32].try_into().expect("32 bytes");
            let offset = u64_at(e + 32) as usize;
            let len = u64_at(e + 40) as usize;
            if offset.checked_add(len).is_none_or(|end| end > blobs_len) || len % 4 != 0 {
                return Err(corrupt(format!("module {i} lies outside the blob area")));
            }
            let data = &bytes[blob_start + offset..blob_start + offset + len];
            let words: Vec<u32> =
                data.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
            modules.push(words);
            module_hashes.push(hash);
        }
        for p in &manifest.permutations {
            if p.layout as usize >= manifest.layouts.len() || p.stages.iter().any(|s| s.module as usize >= count) {
                return Err(corrupt(format!("permutation {} refers to a missing module or layout", p.key)));
            }
        }
        // The layout the runtime builds pipelines from is the manifest's: every descriptor a
        // module declares must be in it, or the driver would be handed a shader reading a
        // binding that is not there.
        for p in &manifest.permutations {
            let layout = &manifest.layouts[p.layout as usize];
            for s in &p.stages {
                for (set, binding) in module_bindings(&modules[s.module as usize]) {
                    if !layout.bindings.iter().any(|b| b.set == set && b.binding == binding) {
                        return Err(corrupt(format!(
                            "permutation {} of `{}` ({:?} stage, module {}) declares set {set} binding {binding}, \
                             which its layout in the manifest does not",
                            p.key, p.material, s.stage, s.module
                        )));
                    }
                }
            }
        }
        // The whole-file checksum says the file is what was written, not that what was written
        // is sound: every module must also be the one its hash names and well-formed SPIR-V
        // before anything of it reaches a driver.
        for i in 0..count {
            let user = || {
                manifest.permutations.iter().find(|p| p.stages.iter().any(|s| s.module as usize == i)).map_or_else(
                    || "no permutation".to_owned(),
                    |p| format!("permutation {} of `{}`", p.key, p.material),
                )
            };
            let data: Vec<u8> = modules[i].iter().flat_map(|w| w.to_le_bytes()).collect();
            if blake3::hash(&data).as_bytes() != &module_hashes[i] {
                return Err(corrupt(format!("module {i} ({}) does not match its hash in the blob table", user())));
            }
            if let Err(why) = check_spirv(&modules[i]) {
                return Err(corrupt(format!("module {i} ({}) is not valid SPIR-V: {why}", user())));
            }
        }
        Ok(Pack { manifest, modules, module_hashes })
    }

    pub fn read(path: &Path) -> Result<Pack, PackError> {
        let shown = path.display().to_string();
        let bytes = crate::files::read_regular(path, crate::files::MAX_PACK_BYTES)
            .map_err(|source| PackError::Io { path: shown.clone(), source })?;
        Pack::from_bytes(&bytes, &shown)
    }

    /// The permutation with a key.
    pub fn permutation(&self, key: PermutationKey) -> Option<&PermutationEntry> {
        self.manifest.permutations.iter().find(|p| p.key == key)
    }
}

/// A permutation's steps in [`Manifest::permutation_tree`] (its pass, then `axis = value`),
/// and its key.
type TreePath = (Vec<String>, String);

/// One level of [`Manifest::permutation_tree`]: `group`'s paths share their first `depth`
/// steps; each distinct next step is a branch, a path that ends is a leaf with its key.
fn tree_level(group: &[TreePath], depth: usize, indent: &str, out: &mut String) {
    let mut branches: Vec<(&str, Vec<TreePath>)> = Vec::new();
    for (path, key) in group {
        let step = path.get(depth).map_or("", String::as_str);
        match branches.iter_mut().find(|(s, _)| *s == step) {
            Some((_, members)) => members.push((path.clone(), key.clone())),
            None => branches.push((step, vec![(path.clone(), key.clone())])),
        }
    }
    for (b, (step, members)) in branches.iter().enumerate() {
        let last = b + 1 == branches.len();
        let (head, more) = if last { ("└─ ", "   ") } else { ("├─ ", "│  ") };
        // The end of a path: the permutation itself.
        if members.len() == 1 && members[0].0.len() == depth + 1 {
            out.push_str(&format!("{indent}{head}{step}  {}\n", members[0].1));
        } else if step.is_empty() {
            out.push_str(&format!("{indent}{head}{}\n", members[0].1));
        } else {
            out.push_str(&format!("{indent}{head}{step}\n"));
            tree_level(members, depth + 1, &format!("{indent}{more}"), out);
        }
    }
}

/// The instructions of a SPIR-V module after its five-word header: (opcode, operands), or the
/// error of the first whose word count is 0 or runs past the module's end (the walk ends there).
fn instructions(words: &[u32]) -> impl Iterator<Item = Result<(u32, &[u32]), String>> {
    let mut at = 5;
    std::iter::from_fn(move || {
        let first = *words.get(at)?;
        let (count, opcode) = ((first >> 16) as usize, first & 0xffff);
        if count == 0 || at + count > words.len() {
            let error = format!("instruction at word {at} (opcode {opcode}) has word count {count}");
            at = words.len();
            return Some(Err(error));
        }
        let operands = &words[at + 1..at + count];
        at += count;
        Some(Ok((opcode, operands)))
    })
}

/// The (descriptor set, binding) pairs a SPIR-V module decorates its variables with
/// (`OpDecorate` with `DescriptorSet` and `Binding`), sorted. Instructions that do not tile the
/// module end the scan; [`check_spirv`] refuses such a module anyway.
pub fn module_bindings(words: &[u32]) -> Vec<(u32, u32)> {
    const OP_DECORATE: u32 = 71;
    const BINDING: u32 = 33;
    const DESCRIPTOR_SET: u32 = 34;
    let mut sets: std::collections::BTreeMap<u32, (Option<u32>, Option<u32>)> = Default::default();
    for (opcode, operands) in instructions(words).map_while(Result::ok) {
        if let (OP_DECORATE, [target, decoration, value, ..]) = (opcode, operands) {
            let entry = sets.entry(*target).or_default();
            match *decoration {
                DESCRIPTOR_SET => entry.0 = Some(*value),
                BINDING => entry.1 = Some(*value),
                _ => {}
            }
        }
    }
    let mut pairs: Vec<(u32, u32)> = sets.into_values().filter_map(|(s, b)| Some((s?, b?))).collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// The structure of a SPIR-V module (SPIR-V 1.x, section 2.3 and 2.4 of the specification):
/// the magic number, a version of 1.0 to 1.6, a non-zero id bound, schema 0, then instructions
/// whose word counts are at least 1 and tile the module exactly, one `OpMemoryModel` and at
/// least one `OpEntryPoint`. This is not the Khronos validator (the runtime's tests run with the validation
/// layer), but nothing that fails it is handed to a driver.
pub fn check_spirv(words: &[u32]) -> Result<(), String> {
    const MAGIC: u32 = 0x0723_0203;
    const OP_ENTRY_POINT: u32 = 15;
    const OP_MEMORY_MODEL: u32 = 14;
    if words.len() < 5 {
        return Err(format!("{} words, shorter than the header", words.len()));
    }
    if words[0] != MAGIC {
        return Err(format!("magic number {:#010x}", words[0]));
    }
    let (major, minor) = ((words[1] >> 16) & 0xff, (words[1] >> 8) & 0xff);
    if major != 1 || minor > 6 || words[1] & 0xff00_00ff != 0 {
        return Err(format!("version word {:#010x}", words[1]));
    }
    let bound = words[3];
    if bound == 0 || bound > 1 << 22 {
        return Err(format!("id bound {bound}"));
    }
    if words[4] != 0 {
        return Err(format!("schema {}", words[4]));
    }
    let (mut entry_points, mut memory_model) = (0, 0);
    for instruction in instructions(words) {
        match instruction?.0 {
            OP_ENTRY_POINT => entry_points += 1,
            OP_MEMORY_MODEL => memory_model += 1,
            _ => {}
        }
    }
    if memory_model != 1 || entry_points == 0 {
        return Err(format!("{memory_model} OpMemoryModel and {entry_points} OpEntryPoint instructions"));
    }
    Ok(())
}

/// Removes the temporary files beside `dir/name` that writers killed mid-write left
/// (`.NAME.PID.tmp` of a process that no longer runs). Only where `/proc` says which processes
/// run; a file of a live process, or of a PID taken again, is left alone.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(dir) else { return };
    let prefix = format!(".{name}.");
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file.to_str().and_then(|f| f.strip_prefix(&prefix)).and_then(|r| r.strip_suffix(".tmp")) else {
            continue;
        };
        if pid.parse::<u32>().is_ok() && pid != std::process::id().to_string() && !proc.join(pid).exists() {
            let _ = fs::remove_file(entry.path());
        }
    }
}

/// Write `bytes` to `path` atomically: a temporary file beside it, synced, then renamed over
/// it. An interrupted write leaves the old file (or none), never a partial one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "pack".into());
    remove_stale_temporaries(dir, &name);
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}
