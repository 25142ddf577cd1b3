//! Building a shader pack from a material library: load and check every material and include
//! ([`load_library`]), count permutations and check budgets before enumerating anything
//! ([`plan`]), generate the GLSL of every stage, compile the distinct sources in parallel
//! through the cache ([`compile`]), and assemble the pack ([`assemble`]). Any error stops the
//! build before the pack is written; an existing pack is left as it was.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use crate::cache::{cache_key, Cache};
use crate::codegen::{generate, GeneratedStage};
use crate::compile::{compile_glsl, COMPILER_ID};
use crate::diagnostic::{Diagnostic, Diagnostics, SourceFile};
use crate::effect::Effect;
use crate::effect_parse::{parse_effect, EFFECT_SUFFIX};
use crate::frame::MaterialInfo;
use crate::includes::IncludeLibrary;
use crate::key::PermutationKey;
use crate::layout::{reflect, Reflection};
use crate::material::Material;
use crate::pack::{
    AxisEntry, EffectSource, Manifest, MaterialEntry, Pack, PackStats, PermutationEntry, StageEntry, FORMAT_VERSION,
};
use crate::parse::parse_material;
use crate::permutation::{check_budget, count, enumerate, Permutation, PermutationCount};
use crate::scene::Scene;

/// Default budget of a whole pack.
pub const DEFAULT_PACK_BUDGET: u64 = 1000;

/// A material library on disk: a folder of materials and a folder of includes, each with the
/// name it is shown under in messages.
#[derive(Debug, Clone)]
pub struct LibraryPaths {
    pub materials: PathBuf,
    pub materials_prefix: String,
    /// More folders of materials and effects (a scene's own), each with its display prefix.
    pub extra: Vec<(PathBuf, String)>,
    pub includes: PathBuf,
    pub includes_prefix: String,
}

impl LibraryPaths {
    /// The repository layout: `materials/` and `includes/` under `root`.
    pub fn in_repository(root: &Path) -> Self {
        Self::new(root.join("materials"), "materials", root.join("includes"), "includes")
    }

    /// These paths with a scene's own library folders added.
    pub fn with_scene(mut self, scene: &Scene) -> Self {
        for dir in &scene.library {
            if !self.extra.iter().any(|(d, _)| d == dir) {
                self.extra.push((dir.clone(), dir.to_string_lossy().into_owned()));
            }
        }
        self
    }

    pub fn new(materials: PathBuf, materials_prefix: &str, includes: PathBuf, includes_prefix: &str) -> Self {
        Self {
            materials,
            materials_prefix: materials_prefix.trim_end_matches('/').to_string(),
            extra: Vec::new(),
            includes,
            includes_prefix: includes_prefix.trim_end_matches('/').to_string(),
        }
    }
}

/// A loaded, validated library.
#[derive(Debug, Clone)]
pub struct Library {
    pub includes: IncludeLibrary,
    pub materials: Vec<Material>,
    /// The effect files (`*.effect.toml`) beside the materials.
    pub effects: Vec<Effect>,
}

impl Library {
    /// What the frame resolution needs of a material.
    pub fn material_info(&self, name: &str) -> Option<MaterialInfo> {
        self.materials.iter().find(|m| m.name == name).map(|m| MaterialInfo {
            domain: m.domain.name().to_owned(),
            passes: m.passes.iter().map(|p| p.name().to_owned()).collect(),
            blended: m.blend != crate::material::Blend::Opaque,
            axes: m.axes.iter().map(|a| (a.name.clone(), a.values.iter().map(|v| v.as_text()).collect())).collect(),
            textures: m.texture_params(),
        })
    }
}

/// Read one source file, or a diagnostic naming it.
pub fn read_source(path: &Path, name: &str) -> Result<Arc<SourceFile>, Diagnostic> {
    let bytes = crate::files::read_regular(path, crate::files::MAX_SOURCE_BYTES)
        .map_err(|e| Diagnostic::in_file(name, path, format!("cannot read file: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
        let file = Arc::new(SourceFile::new(name, path, text));
        Diagnostic::at(&file, offset..offset + 1, "the file is not UTF-8 text")
            .with_hint("material files are TOML, which is UTF-8; is this a binary file?")
    })?;
    if text.contains('\0') {
        let offset = text.find('\0').unwrap_or(0);
        let file = Arc::new(SourceFile::new(name, path, text));
        return Err(Diagnostic::at(&file, offset..offset + 1, "the file contains a NUL byte")
            .with_hint("material files are TOML text; is this a binary file?"));
    }
    Ok(Arc::new(SourceFile::new(name, path, text)))
}

/// The files of the library's folders whose names `keep` accepts, sorted within each folder,
/// with their display names.
fn library_files(paths: &LibraryPaths, keep: fn(&str) -> bool) -> Result<Vec<(PathBuf, String)>, Diagnostic> {
    fn walk(dir: &Path, rel: &str, keep: fn(&str) -> bool, out: &mut Vec<(PathBuf, String)>) -> std::io::Result<()> {
        for entry in fs::read_dir(dir)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let rel_name = if rel.is_empty() { name.clone() } else { format!("{rel}/{name}") };
            if entry.file_type()?.is_dir() {
                walk(&entry.path(), &rel_name, keep, out)?;
            } else if keep(&name) {
                out.push((entry.path(), rel_name));
            }
        }
        Ok(())
    }
    let mut all = Vec::new();
    let roots =
        std::iter::once((&paths.materials, &paths.materials_prefix)).chain(paths.extra.iter().map(|(d, p)| (d, p)));
    for (dir, prefix) in roots {
        let mut out = Vec::new();
        walk(dir, "", keep, &mut out)
            .map_err(|e| Diagnostic::in_file(prefix, dir, format!("cannot read the materials folder: {e}")))?;
        out.sort_by(|a, b| a.1.cmp(&b.1));
        all.extend(out.into_iter().map(|(p, rel)| (p, format!("{}/{rel}", prefix.trim_end_matches('/')))));
    }
    Ok(all)
}

/// The material files of the library's folders, sorted, with their display names.
pub fn material_files(paths: &LibraryPaths) -> Result<Vec<(PathBuf, String)>, Diagnostic> {
    library_files(paths, |name| name.ends_with(".toml") && !name.ends_with(EFFECT_SUFFIX))
}

/// The effect files (`*.effect.toml`) of the library's folders, sorted, with display names.
pub fn effect_files(paths: &LibraryPaths) -> Result<Vec<(PathBuf, String)>, Diagnostic> {
    library_files(paths, |name| name.ends_with(EFFECT_SUFFIX))
}

/// Parse effect files; two effects of one name are an error.
pub fn load_effects(files: &[(PathBuf, String)]) -> Result<Vec<Effect>, Diagnostics> {
    let mut diags = Diagnostics::default();
    let mut effects: Vec<Effect> = Vec::new();
    for (path, name) in files {
        let parsed = read_source(path, name).map_err(Diagnostics::from).and_then(parse_effect);
        match parsed {
            Ok(e) => match effects.iter().find(|p| p.name == e.name) {
                Some(prev) => diags.push(
                    Diagnostic::at(&e.file, 0..0, format!("effect `{}` is also defined in {}", e.name, prev.file.name))
                        .with_hint("effect names are unique in a library; rename one of the files"),
                ),
                None => effects.push(e),
            },
            Err(d) => diags.extend(d),
        }
    }
    if diags.is_empty() {
        Ok(effects)
    } else {
        Err(diags)
    }
}

/// Load the include library and parse the given material files against it.
pub fn load_files(includes: IncludeLibrary, files: &[(PathBuf, String)]) -> Result<Library, Diagnostics> {
    let modules = includes.module_names();
    let results: Vec<Result<Material, Diagnostics>> = files
        .par_iter()
        .map(|(path, name)| {
            let file = read_source(path, name)?;
            parse_material(file, &modules)
        })
        .collect();
    let mut diags = Diagnostics::default();
    let mut materials: Vec<Material> = Vec::new();
    for r in results {
        match r {
            Ok(m) => {
                if let Some(prev) = materials.iter().find(|p| p.name == m.name) {
                    diags.push(
                        Diagnostic::at(
                            &m.file,
                            0..0,
                            format!("material `{}` is also defined in {}", m.name, prev.file.name),
                        )
                        .with_hint(
                            "material names are unique in a library; set `name` in [material] or rename the file",
                        ),
                    );
                } else {
                    materials.push(m);
                }
            }
            Err(d) => diags.extend(d),
        }
    }
    if diags.is_empty() {
        Ok(Library { includes, materials, effects: Vec::new() })
    } else {
        Err(diags)
    }
}

/// Load the whole library.
pub fn load_library(paths: &LibraryPaths) -> Result<Library, Diagnostics> {
    let includes = IncludeLibrary::load(&paths.includes, &paths.includes_prefix)?;
    let files = material_files(paths)?;
    if files.is_empty() {
        return Err(
            Diagnostic::in_file(&paths.materials_prefix, &paths.materials, "no material files (*.toml) found").into()
        );
    }
    let effects = load_effects(&effect_files(paths)?);
    let library = load_files(includes, &files);
    match (library, effects) {
        (Ok(mut library), Ok(mut effects)) => {
            link_effects(&library, &mut effects)?;
            library.effects = effects;
            Ok(library)
        }
        (Err(mut a), Err(b)) => {
            a.extend(b);
            Err(a)
        }
        (Err(d), _) | (_, Err(d)) => Err(d),
    }
}

/// Parse the given effect files and check them against the library's materials and includes,
/// as a build would: their element structs linked, every pass's material found and of the
/// right domain. The library's own effects are not loaded, so a file may be one of them.
pub fn check_effect_files(library: &Library, files: &[(PathBuf, String)]) -> Result<Vec<Effect>, Diagnostics> {
    let mut effects = load_effects(files)?;
    link_effects(library, &mut effects)?;
    Ok(effects)
}

/// Links `effects` against `library`: their buffers' element structs from the includes, every
/// pass's material found in the library and of the pass's domain.
pub fn link_effects(library: &Library, effects: &mut [Effect]) -> Result<(), Diagnostics> {
    let layouts = library.includes.struct_layouts();
    let known: Vec<&str> = layouts.keys().map(String::as_str).collect();
    let mut diags = Diagnostics::default();
    for e in effects.iter_mut() {
        diags.extend(e.link_elements(&|name| layouts.get(name).map(|l| l.stride()), &known));
    }
    for e in effects.iter() {
        diags.extend(crate::frame::check_effect_materials(e, &|name| library.material_info(name)));
    }
    if diags.is_empty() {
        Ok(())
    } else {
        Err(diags)
    }
}

/// Whether a file is an effect file (`*.effect.toml`) rather than a material.
pub fn is_effect_file(path: &Path) -> bool {
    path.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with(".effect.toml"))
}

/// The arithmetic of a library, before enumeration.
#[derive(Debug, Clone, Serialize)]
pub struct LibraryCount {
    pub total: u64,
    pub materials: Vec<(String, PermutationCount)>,
}

/// Count every material's permutations and check the material and pack budgets.
pub fn count_library(library: &Library, pack_budget: u64) -> Result<LibraryCount, Diagnostics> {
    let mut diags = Diagnostics::default();
    let mut materials = Vec::new();
    for m in &library.materials {
        match count(m) {
            Ok(c) => {
                if let Err(d) = check_budget(m, &c) {
                    diags.push(*d);
                }
                materials.push((m.name.clone(), c));
            }
            Err(d) => diags.push(*d),
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    // Each material's count is within its budget (at most MAX_PERMUTATIONS), so this sum fits.
    let total: u64 = materials.iter().map(|(_, c)| c.total).sum();
    if total > pack_budget {
        let mut biggest: Vec<&(String, PermutationCount)> = materials.iter().collect();
        biggest.sort_by(|a, b| b.1.total.cmp(&a.1.total).then(a.0.cmp(&b.0)));
        let top: Vec<String> = biggest.iter().take(4).map(|(n, c)| format!("{n} {}", c.total)).collect();
        return Err(Diagnostic::plain(format!(
            "the pack expands to {total} permutations, over its budget of {pack_budget}"
        ))
        .with_hint(format!("largest materials: {}; raise the budget with --pack-budget or trim axes", top.join(", ")))
        .into());
    }
    Ok(LibraryCount { total, materials })
}

/// One permutation with its generated stages.
#[derive(Debug, Clone)]
pub struct PlannedPermutation {
    pub material: usize,
    pub permutation: Permutation,
    pub key: PermutationKey,
    pub stages: Vec<GeneratedStage>,
    /// Why a scene build includes it (empty for a whole-library build).
    pub reasons: Vec<String>,
}

/// Everything a build will compile, generated but not yet compiled.
#[derive(Debug, Clone)]
pub struct Plan {
    pub library: Library,
    pub count: LibraryCount,
    pub permutations: Vec<PlannedPermutation>,
}

/// Count, check budgets, enumerate and generate.
pub fn plan(library: Library, pack_budget: u64) -> Result<Plan, Diagnostics> {
    let count = count_library(&library, pack_budget)?;
    let jobs: Vec<(usize, Permutation, Vec<String>)> = library
        .materials
        .iter()
        .enumerate()
        .flat_map(|(i, m)| enumerate(m).into_iter().map(move |p| (i, p, Vec::new())))
        .collect();
    Ok(generate_plan(library, count, jobs))
}

/// Plan only the permutations a scene can reach (see [`crate::reach`]), each with its reasons.
pub fn plan_for_scene(library: Library, scene: &Scene, pack_budget: u64) -> Result<Plan, Diagnostics> {
    crate::scene_parse::check_against_library(scene, &library)?;
    let needed = crate::reach::reachable(scene, &library)?;
    if needed.len() as u64 > pack_budget {
        return Err(Diagnostic::plain(format!(
            "scene `{}` needs {} permutations, over the pack budget of {pack_budget}",
            scene.name,
            needed.len()
        ))
        .with_hint("make fewer axes switchable, or raise --pack-budget")
        .into());
    }
    let mut materials: Vec<(String, PermutationCount)> = Vec::new();
    for n in &needed {
        let m = &library.materials[n.material];
        let pos = match materials.iter().position(|(name, _)| *name == m.name) {
            Some(p) => p,
            None => {
                materials.push((
                    m.name.clone(),
                    PermutationCount {
                        total: 0,
                        per_pass: m.passes.iter().map(|p| (p.name().to_string(), 0)).collect(),
                        per_axis: m.axes.iter().map(|a| (a.name.clone(), a.values.len() as u64)).collect(),
                        excluded: 0,
                    },
                ));
                materials.len() - 1
            }
        };
        let c = &mut materials[pos].1;
        c.total += 1;
        if let Some(pp) = c.per_pass.iter_mut().find(|(p, _)| p == n.permutation.pass.name()) {
            pp.1 += 1;
        }
    }
    for (_, c) in &mut materials {
        c.per_pass.retain(|(_, n)| *n > 0);
    }
    // Every object's material is listed, also one no running pass draws (its permutations are
    // pruned): the runtime knows from its passes that the object does not draw.
    for object in &scene.objects {
        if let Some(m) = library.materials.iter().find(|m| m.name == object.material) {
            if !materials.iter().any(|(name, _)| *name == m.name) {
                let per_axis = m.axes.iter().map(|a| (a.name.clone(), a.values.len() as u64)).collect();
                materials
                    .push((m.name.clone(), PermutationCount { total: 0, per_pass: Vec::new(), per_axis, excluded: 0 }));
            }
        }
    }
    let count = LibraryCount { total: needed.len() as u64, materials };
    let jobs = needed
        .into_iter()
        .map(|n| (n.material, n.permutation, n.reasons.iter().map(|r| r.describe()).collect()))
        .collect();
    Ok(generate_plan(library, count, jobs))
}

fn generate_plan(library: Library, count: LibraryCount, jobs: Vec<(usize, Permutation, Vec<String>)>) -> Plan {
    let permutations = jobs
        .into_par_iter()
        .map(|(i, p, reasons)| {
            let m = &library.materials[i];
            PlannedPermutation {
                material: i,
                key: p.key(m),
                stages: generate(m, &p, &library.includes),
                permutation: p,
                reasons,
            }
        })
        .collect();
    Plan { library, count, permutations }
}

/// Counters of one compile.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CompileStats {
    pub stage_sources: usize,
    pub unique_sources: usize,
    pub compiled: usize,
    pub cache_hits: usize,
}

type CompileResult = Result<Vec<u32>, Diagnostics>;

/// Compiled SPIR-V by source hash.
#[derive(Debug, Clone)]
pub struct Compiled {
    pub modules: HashMap<blake3::Hash, Vec<u32>>,
    pub stats: CompileStats,
}

/// Compile the plan's distinct sources on `jobs` threads through the cache. `progress` is told
/// `(done, total)` as sources finish.
pub fn compile(
    plan: &Plan,
    cache: Option<&Cache>,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Compiled, Diagnostics> {
    let mut unique: BTreeMap<[u8; 32], (&GeneratedStage, usize)> = BTreeMap::new();
    // The permutations each distinct source is a stage of, to say which ones an error fails.
    let mut users: HashMap<[u8; 32], Vec<usize>> = HashMap::new();
    let mut stage_sources = 0;
    for (i, p) in plan.permutations.iter().enumerate() {
        for s in &p.stages {
            stage_sources += 1;
            let key = cache_key(s.stage, &s.body, &s.includes);
            unique.entry(*key.as_bytes()).or_insert((s, p.material));
            users.entry(*key.as_bytes()).or_default().push(i);
        }
    }
    let total = unique.len();
    let done = AtomicUsize::new(0);
    let hits = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| Diagnostics::from(Diagnostic::plain(format!("cannot start {jobs} compile threads: {e}"))))?;
    let work: Vec<([u8; 32], &GeneratedStage, usize)> = unique.iter().map(|(k, (s, m))| (*k, *s, *m)).collect();
    let results: Vec<([u8; 32], CompileResult)> = pool.install(|| {
        work.par_iter()
            .map(|(key_bytes, stage, material)| {
                let key = blake3::Hash::from_bytes(*key_bytes);
                let result = match cache.and_then(|c| c.get(&key)) {
                    Some(words) => {
                        hits.fetch_add(1, Ordering::Relaxed);
                        Ok(words)
                    }
                    None => {
                        let file = plan.library.materials[*material].file.clone();
                        let r =
                            compile_glsl(&stage.body, stage.stage, &plan.library.includes, &stage.includes, &[file]);
                        if let (Ok(words), Some(c)) = (&r, cache) {
                            let _ = c.put(&key, words);
                        }
                        r
                    }
                };
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                (*key_bytes, result)
            })
            .collect()
    });
    // One mistake in a code block fails every permutation that includes it: say it once, with
    // the permutations it fails.
    let mut failed: Vec<(String, Diagnostic, Vec<usize>)> = Vec::new();
    let mut modules = HashMap::new();
    for (key, r) in results {
        match r {
            Ok(words) => {
                modules.insert(blake3::Hash::from_bytes(key), words);
            }
            Err(d) => {
                for d in d.0 {
                    let text = d.render();
                    let perms = users.get(&key).map_or(&[][..], Vec::as_slice);
                    match failed.iter_mut().find(|(t, _, _)| *t == text) {
                        Some((_, _, fails)) => fails.extend_from_slice(perms),
                        None => failed.push((text, d, perms.to_vec())),
                    }
                }
            }
        }
    }
    if !failed.is_empty() {
        let mut diags = Diagnostics::default();
        for (_, d, fails) in failed {
            diags.push(match only_in(plan, &fails) {
                Some(which) => {
                    let hint = d.hint.clone().map_or_else(|| which.clone(), |h| format!("{h}; {which}"));
                    d.with_hint(hint)
                }
                None => d,
            });
        }
        return Err(diags);
    }
    let cache_hits = hits.load(Ordering::Relaxed);
    Ok(Compiled {
        modules,
        stats: CompileStats { stage_sources, unique_sources: total, compiled: total - cache_hits, cache_hits },
    })
}

/// Which of a material's permutations an error fails, when not all of the plan's: the axis
/// values they share and the others do not, such as "only the permutations with fog = false
/// fail (3 of 7)". `None` when it fails them all, or they share no axis value that says.
fn only_in(plan: &Plan, fails: &[usize]) -> Option<String> {
    let first = plan.permutations.get(*fails.first()?)?;
    let material = &plan.library.materials[first.material];
    let all: Vec<&PlannedPermutation> = plan.permutations.iter().filter(|p| p.material == first.material).collect();
    let failing: Vec<&PlannedPermutation> = {
        let mut f: Vec<usize> = fails.to_vec();
        f.sort_unstable();
        f.dedup();
        f.iter().map(|&i| &plan.permutations[i]).collect()
    };
    if failing.len() == all.len() {
        return None;
    }
    let live = |p: &PlannedPermutation| p.permutation.live_axes(material);
    let mut shared: Vec<String> = Vec::new();
    for (axis, value) in live(failing[0]) {
        let in_all_failing = failing.iter().all(|p| live(p).iter().any(|(a, v)| *a == axis && *v == value));
        let elsewhere = all.iter().any(|p| live(p).iter().any(|(a, v)| *a == axis && *v != value));
        if in_all_failing && elsewhere {
            shared.push(format!("{axis} = {value}"));
        }
    }
    // Passes are not named: one that runs no code of the block (the depth pass's fragment
    // stage) cannot fail, which says nothing about where the mistake is.
    (!shared.is_empty())
        .then(|| format!("only the permutations with {} fail ({} of {})", shared.join(", "), failing.len(), all.len()))
}

/// Assemble the pack: deduplicate SPIR-V, sort the manifest, record reflection and counts.
pub fn assemble(plan: &Plan, compiled: &Compiled) -> Pack {
    let lib = &plan.library;
    let materials: Vec<MaterialEntry> = plan
        .count
        .materials
        .iter()
        .filter_map(|(name, c)| lib.materials.iter().find(|m| m.name == *name).map(|m| (m, c)))
        .map(|(m, c)| MaterialEntry {
            name: m.name.clone(),
            file: m.file.name.clone(),
            domain: m.domain.name().into(),
            blend: format!("{:?}", m.blend).to_ascii_lowercase(),
            passes: m.passes.iter().map(|p| p.name().into()).collect(),
            textures: m.texture_params(),
            axes: m
                .axes
                .iter()
                .map(|a| AxisEntry {
                    name: a.name.clone(),
                    values: a.values.iter().map(|v| v.as_text()).collect(),
                    passes: a.passes.as_ref().map_or_else(
                        || m.passes.iter().map(|p| p.name().to_string()).collect(),
                        |ps| ps.iter().map(|p| p.name().to_string()).collect(),
                    ),
                })
                .collect(),
            permutations: c.total,
            per_pass: c.per_pass.clone(),
            excluded: c.excluded,
        })
        .collect();

    // Blobs by SPIR-V content, in first-use order of the sorted permutations.
    let mut order: Vec<&PlannedPermutation> = plan.permutations.iter().collect();
    order.sort_by(|a, b| {
        let (ma, mb) = (&lib.materials[a.material].name, &lib.materials[b.material].name);
        ma.cmp(mb).then(a.permutation.pass.cmp(&b.permutation.pass)).then(a.key.cmp(&b.key))
    });
    let mut blob_index: HashMap<[u8; 32], u32> = HashMap::new();
    let mut modules: Vec<Vec<u32>> = Vec::new();
    let mut module_hashes: Vec<[u8; 32]> = Vec::new();
    let mut layouts: Vec<Reflection> = Vec::new();
    let mut layout_index: HashMap<(usize, crate::material::Pass), u32> = HashMap::new();
    let mut stats = PackStats::default();
    let mut sources = std::collections::HashSet::new();
    let mut entries = Vec::with_capacity(order.len());
    for p in order {
        let m = &lib.materials[p.material];
        let layout = *layout_index.entry((p.material, p.permutation.pass)).or_insert_with(|| {
            let r = reflect(m, p.permutation.pass);
            match layouts.iter().position(|l| *l == r) {
                Some(i) => i as u32,
                None => {
                    layouts.push(r);
                    (layouts.len() - 1) as u32
                }
            }
        });
        let mut stages = Vec::new();
        for s in &p.stages {
            let key = cache_key(s.stage, &s.body, &s.includes);
            let words = &compiled.modules[&key];
            let source_hash = blake3::hash(s.body.as_bytes());
            sources.insert(*source_hash.as_bytes());
            let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
            let module_hash = *blake3::hash(&bytes).as_bytes();
            stats.stage_modules += 1;
            stats.spirv_bytes_before_dedup += bytes.len() as u64;
            let index = *blob_index.entry(module_hash).or_insert_with(|| {
                modules.push(words.clone());
                module_hashes.push(module_hash);
                stats.spirv_bytes += bytes.len() as u64;
                (modules.len() - 1) as u32
            });
            stages.push(StageEntry { stage: s.stage, source: source_hash.to_hex().to_string(), module: index });
        }
        stats.stage_sources += p.stages.len() as u64;
        entries.push(PermutationEntry {
            key: p.key,
            material: m.name.clone(),
            pass: p.permutation.pass.name().into(),
            axes: p.permutation.live_axes(m).into_iter().map(|(a, v)| (a.to_string(), v)).collect(),
            stages,
            layout,
            reasons: p.reasons.clone(),
        });
    }
    stats.unique_sources = sources.len() as u64;
    stats.unique_modules = modules.len() as u64;
    Pack {
        manifest: Manifest {
            format_version: FORMAT_VERSION,
            generator: concat!("downpour-dsl ", env!("CARGO_PKG_VERSION")).into(),
            compiler: COMPILER_ID.into(),
            materials,
            permutations: entries,
            layouts,
            effects: lib
                .effects
                .iter()
                .map(|e| EffectSource {
                    name: e.name.clone(),
                    file: e.file.name.clone(),
                    text: e.file.text.clone(),
                    strides: e.buffers.iter().map(|b| (b.element.clone(), b.stride)).collect(),
                })
                .collect(),
            stats,
        },
        modules,
        module_hashes,
    }
}

/// What a build did.
#[derive(Debug, Clone, Serialize)]
pub struct BuildReport {
    pub materials: usize,
    pub permutations: usize,
    pub compile: CompileStats,
    pub unique_modules: u64,
    pub bytes: u64,
    /// False when the pack on disk already had these exact bytes.
    pub written: bool,
}

/// Options of [`build_pack`].
pub struct BuildOptions<'a> {
    pub out: PathBuf,
    pub cache: Option<PathBuf>,
    pub jobs: usize,
    pub pack_budget: u64,
    pub progress: &'a (dyn Fn(usize, usize) + Sync),
}

/// The whole build: load, plan, compile, write. Nothing is written unless every step succeeds.
pub fn build_pack(paths: &LibraryPaths, options: &BuildOptions) -> Result<BuildReport, Diagnostics> {
    let library = load_library(paths)?;
    build_library(library, options)
}

/// Plan, compile and write a loaded library.
pub fn build_library(library: Library, options: &BuildOptions) -> Result<BuildReport, Diagnostics> {
    let plan = plan(library, options.pack_budget)?;
    build_plan(plan, options)
}

/// Build only what a scene can reach.
pub fn build_scene_pack(
    paths: &LibraryPaths,
    scene: &Scene,
    options: &BuildOptions,
) -> Result<BuildReport, Diagnostics> {
    let library = load_library(paths)?;
    let plan = plan_for_scene(library, scene, options.pack_budget)?;
    build_plan(plan, options)
}

/// Compile and write a plan.
pub fn build_plan(plan: Plan, options: &BuildOptions) -> Result<BuildReport, Diagnostics> {
    let cache = options.cache.as_ref().map(Cache::new);
    let compiled = compile(&plan, cache.as_ref(), options.jobs, options.progress)?;
    let pack = assemble(&plan, &compiled);
    let bytes = pack.to_bytes();
    let unchanged = fs::read(&options.out).is_ok_and(|old| old == bytes);
    if !unchanged {
        crate::pack::write_atomic(&options.out, &bytes).map_err(|e| {
            Diagnostics::from(Diagnostic::plain(format!("cannot write pack {}: {e}", options.out.display())))
        })?;
    }
    Ok(BuildReport {
        materials: plan.count.materials.len(),
        permutations: plan.permutations.len(),
        compile: compiled.stats,
        unique_modules: pack.manifest.stats.unique_modules,
        bytes: bytes.len() as u64,
        written: !unchanged,
    })
}

/// The file name of a stage in snapshots: `material/pass.values.ext`.
fn snapshot_name(plan: &Plan, p: &PlannedPermutation, s: &GeneratedStage) -> String {
    let m = &plan.library.materials[p.material];
    let slug = p.permutation.live_axes(m).into_iter().map(|(_, v)| v).collect::<Vec<_>>().join("-");
    let slug = if slug.is_empty() { "default".to_string() } else { slug };
    format!("{}/{}.{}.{}", m.name, p.permutation.pass.name(), slug, s.stage.extension())
}

/// The generated sources of a plan, as `(relative path, text)`: `material/pass.values.stage`.
pub fn snapshot_files(plan: &Plan) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = plan
        .permutations
        .iter()
        .flat_map(|p| p.stages.iter().map(move |s| (snapshot_name(plan, p, s), s.source())))
        .collect();
    out.sort();
    out
}

/// Like [`snapshot_files`], with each stage's (pruned) include modules inlined, so every file
/// compiles on its own. With `pruned = false`, the whole modules are inlined instead.
pub fn flattened_files(plan: &Plan, pruned: bool) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = plan
        .permutations
        .iter()
        .flat_map(|p| {
            p.stages.iter().map(move |s| {
                let name = snapshot_name(plan, p, s);
                let text_of = |module: &str| {
                    pruned.then(|| s.includes.iter().find(|i| i.name == module).map(|i| i.text.clone())).flatten()
                };
                let flat = plan.library.includes.flatten(&s.source(), &name, &text_of);
                (name, flat)
            })
        })
        .collect();
    out.sort();
    out
}
