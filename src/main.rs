//! The `downpour` command line: a thin layer that parses arguments and calls the crates.
//! Exit codes: 0 success, 1 user error (bad input, with diagnostics on stderr), 2 internal error.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use downpour_dsl::build::{self, BuildOptions, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::pack::Pack;
use downpour_dsl::Diagnostics;

#[derive(Parser)]
#[command(name = "downpour", version, about = "Material compiler and headless renderer for real-time rain effects")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone)]
struct LibraryArgs {
    /// Folder of material files.
    #[arg(long, default_value = "materials")]
    materials: PathBuf,
    /// Folder of the GLSL include library.
    #[arg(long, default_value = "includes")]
    includes: PathBuf,
}

impl LibraryArgs {
    fn paths(&self) -> LibraryPaths {
        LibraryPaths::new(
            self.materials.clone(),
            &display(&self.materials),
            self.includes.clone(),
            &display(&self.includes),
        )
    }
}

fn display(p: &Path) -> String {
    p.to_string_lossy().trim_end_matches('/').to_string()
}

#[derive(Subcommand)]
enum Command {
    /// Compile the material library into a shader pack.
    Build {
        #[command(flatten)]
        library: LibraryArgs,
        /// Where to write the pack (default: target/downpour/library.pack, or
        /// target/downpour/<scene>.pack with --scene).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Build only the permutations this scene can reach.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Compile threads (default: all cores), at most 256.
        #[arg(long, value_parser = jobs_in_range)]
        jobs: Option<usize>,
        /// Cache folder for compiled SPIR-V.
        #[arg(long, default_value = "target/downpour/cache")]
        cache: PathBuf,
        /// Compile everything, reading and writing no cache.
        #[arg(long)]
        no_cache: bool,
        /// Largest number of permutations the pack may hold (at most 1048576).
        #[arg(long, default_value_t = DEFAULT_PACK_BUDGET,
              value_parser = clap::value_parser!(u64).range(1..=downpour_dsl::limits::MAX_PERMUTATIONS))]
        pack_budget: u64,
        /// Print the build report as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Validate material and effect files (`*.effect.toml`, checked against the library's
    /// materials) without building a pack.
    Check {
        /// Material and effect files to check (default: every material in --materials).
        files: Vec<PathBuf>,
        #[command(flatten)]
        library: LibraryArgs,
        /// Check the files only, not the GLSL of their permutations (which is compiled in
        /// process by default, through the build's cache, as `build` would).
        #[arg(long)]
        no_compile: bool,
        /// Cache folder for compiled SPIR-V.
        #[arg(long, default_value = "target/downpour/cache")]
        cache: PathBuf,
    },
    /// Describe a shader pack.
    Inspect {
        pack: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
        /// Print each material's permutations as a tree (pass, then each axis), or one
        /// material's with `--tree NAME`.
        #[arg(long, value_name = "MATERIAL", num_args = 0..=1, default_missing_value = "")]
        tree: Option<String>,
        /// Print the frame graph this scene (file or folder) resolves to with the pack's
        /// effects: passes in order, resources with format, size and memory, what was culled.
        #[arg(long, value_name = "SCENE")]
        graph: Option<PathBuf>,
        /// With --graph: the graph in Graphviz's dot language.
        #[arg(long, requires = "graph")]
        dot: bool,
    },
    /// Bake a scene's lightmaps (RGBS HDR and two-channel lightning) on the CPU.
    Bake {
        /// The scene file, or the folder holding its `scene.toml`.
        scene: PathBuf,
        /// Bake threads (default: all cores), at most 256; the output is the same for any number.
        #[arg(long, value_parser = jobs_in_range)]
        jobs: Option<usize>,
        /// Ambient-occlusion rays per texel.
        #[arg(long, default_value_t = 32)]
        ao_rays: u32,
    },
    /// Render a scene headless to PNG frames and a report (JSON and Markdown).
    Render {
        /// The scene file, or the folder holding its `scene.toml`.
        scene: PathBuf,
        /// Shader pack to use; without it the library is built first.
        #[arg(long)]
        pack: Option<PathBuf>,
        #[command(flatten)]
        library: LibraryArgs,
        /// Frames to render, at least one (default: the scene's).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..), conflicts_with = "shot")]
        frames: Option<u32>,
        /// Render the scene's `[[shots]]` entry NAME alone, into NAME.png (repeatable); `all`
        /// renders every shot and writes their index, shots.md.
        #[arg(long, value_name = "NAME")]
        shot: Vec<String>,
        /// Output size WIDTHxHEIGHT (default: the scene's resolution).
        #[arg(long)]
        size: Option<String>,
        /// Folder for frame_NNNN.png, report.json and report.md.
        #[arg(long, default_value = "target/downpour/render")]
        out: PathBuf,
        /// Device index or name substring (see `downpour devices`).
        #[arg(long)]
        device: Option<String>,
        /// Enable the Khronos validation layer; any message fails the render.
        #[arg(long)]
        validate: bool,
        /// Create every pass, render target, simulation and texture the frame graph knows, as
        /// if every effect were on (what is drawn does not change): device memory unpruned.
        #[arg(long)]
        keep_unused: bool,
        /// The device-memory budget in MiB instead of the scene's `memory_budget_mb` (the
        /// chapter's 256): an allocation past it fails the render, naming the largest holders.
        #[arg(long, value_name = "MIB", value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
        memory_budget: Option<u32>,
    },
    /// List the Vulkan devices.
    Devices {
        /// Load the validation layer too (checks that it is installed).
        #[arg(long)]
        validate: bool,
    },
    /// Measure and write a numerics report to the book (`accuracy`: error against run time).
    Report {
        /// Which report: `accuracy`.
        what: String,
        #[command(flatten)]
        library: LibraryArgs,
        /// Folder the report and its plots are written to.
        #[arg(long, default_value = "book/src/reports")]
        out: PathBuf,
        /// Run on the first device whose name contains this text (default: a GPU, else lavapipe).
        #[arg(long)]
        device: Option<String>,
    },
    /// Write the generated GLSL of every permutation, for review.
    Snapshot {
        #[command(flatten)]
        library: LibraryArgs,
        /// Output folder; its previous contents are replaced.
        #[arg(long, default_value = "tests/snapshots/glsl")]
        out: PathBuf,
        /// Inline the include modules, so each file compiles on its own (`glslangValidator`).
        #[arg(long)]
        flatten: bool,
        /// With --flatten: inline whole modules instead of the functions each stage reaches.
        #[arg(long, requires = "flatten")]
        whole_modules: bool,
        /// Only the permutations this scene can reach.
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Write the book's reference page: the domain interfaces, frame globals, include modules,
    /// materials and effects, from the tables the compiler uses.
    Reference {
        #[command(flatten)]
        library: LibraryArgs,
        #[arg(long, default_value = "book/src/reference.md")]
        out: PathBuf,
    },
}

mod render_cmd;

enum Failure {
    User(Diagnostics),
    Internal(anyhow::Error),
}

impl From<Diagnostics> for Failure {
    fn from(d: Diagnostics) -> Self {
        Failure::User(d)
    }
}

/// `--jobs`: 1 to [`downpour_dsl::limits::MAX_JOBS`] threads.
fn jobs_in_range(text: &str) -> Result<usize, String> {
    let max = downpour_dsl::limits::MAX_JOBS;
    match text.parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!("expected a number of threads from 1 to {max}")),
    }
}

fn main() -> ExitCode {
    // Output piped into a reader that stops early (`downpour inspect PACK | head -1`) ends the
    // process quietly by SIGPIPE, as for any command-line tool, instead of a panic in `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A command line that does not parse is the user's mistake: exit 1, as for any bad input
    // (clap's own default is 2, the code for internal errors); help and version exit 0.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(1) } else { ExitCode::SUCCESS };
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::User(d)) => {
            eprint!("{}", d.render());
            let n = d.len();
            eprintln!("error: {n} problem{} found; nothing was written", if n == 1 { "" } else { "s" });
            ExitCode::from(1)
        }
        Err(Failure::Internal(e)) => {
            eprintln!("internal error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Build { library, out, scene, jobs, cache, no_cache, pack_budget, json } => {
            let scene = scene.map(|p| downpour_dsl::scene_parse::load_scene(&p)).transpose()?;
            let out = out.unwrap_or_else(|| match &scene {
                Some(s) => PathBuf::from(format!("target/downpour/{}.pack", s.name)),
                None => PathBuf::from("target/downpour/library.pack"),
            });
            let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
            let bar = std::io::stderr().is_terminal().then(|| {
                let bar = indicatif::ProgressBar::new(0);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} compiling {pos}/{len} shaders {wide_bar} {elapsed}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                bar
            });
            let progress = |done: usize, total: usize| {
                if let Some(b) = &bar {
                    b.set_length(total as u64);
                    b.set_position(done as u64);
                }
            };
            let started = std::time::Instant::now();
            let options = BuildOptions {
                out: out.clone(),
                cache: (!no_cache).then_some(cache),
                jobs,
                pack_budget,
                progress: &progress,
            };
            let report = match &scene {
                Some(scene) => build::build_scene_pack(&library.paths().with_scene(scene), scene, &options),
                None => build::build_pack(&library.paths(), &options),
            };
            if let Some(b) = &bar {
                b.finish_and_clear();
            }
            let report = report?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report).map_err(|e| Failure::Internal(e.into()))?);
            } else {
                eprintln!(
                    "built {} permutations of {} materials in {:.2} s: {} shader sources ({} distinct), {} compiled, {} from cache, {} unique SPIR-V modules, {} bytes{}",
                    report.permutations,
                    report.materials,
                    started.elapsed().as_secs_f64(),
                    report.compile.stage_sources,
                    report.compile.unique_sources,
                    report.compile.compiled,
                    report.compile.cache_hits,
                    report.unique_modules,
                    report.bytes,
                    if report.written { format!(" → {}", out.display()) } else { format!("; {} unchanged", out.display()) }
                );
            }
            Ok(())
        }
        Command::Check { files, library, no_compile, cache } => {
            let paths = library.paths();
            let includes = IncludeLibrary::load(&paths.includes, &paths.includes_prefix)?;
            let given: Vec<(PathBuf, String)> = files.iter().map(|f| (f.clone(), display(f))).collect();
            let (effect_files, material_files): (Vec<_>, Vec<_>) =
                given.into_iter().partition(|(path, _)| build::is_effect_file(path));
            let only_effects = !effect_files.is_empty() && material_files.is_empty();
            let files: Vec<(PathBuf, String)> = if material_files.is_empty() {
                // Effects alone are checked against the whole library's materials.
                build::material_files(&paths).map_err(Diagnostics::from)?
            } else {
                material_files
            };
            let lib = build::load_files(includes, &files)?;
            if !effect_files.is_empty() {
                // Effects run the library's materials, and the named ones where they are new.
                let with_library;
                let against = if only_effects {
                    &lib
                } else {
                    let mut all = build::material_files(&paths).map_err(Diagnostics::from)?;
                    let named = |p: &PathBuf| files.iter().any(|(f, _)| f.file_name() == p.file_name());
                    all.retain(|(p, _)| !named(p));
                    all.extend(files.iter().cloned());
                    let includes = IncludeLibrary::load(&paths.includes, &paths.includes_prefix)?;
                    with_library = build::load_files(includes, &all)?;
                    &with_library
                };
                let effects = build::check_effect_files(against, &effect_files)?;
                for e in &effects {
                    println!("{}: effect, {} passes, {} parameters", e.name, e.passes.len(), e.params.len());
                }
                if only_effects {
                    println!(
                        "ok: {} effect files, checked against the library's {} materials",
                        effect_files.len(),
                        lib.materials.len()
                    );
                    return Ok(());
                }
            }
            let counts = build::count_library(&lib, u64::MAX)?;
            for (name, c) in &counts.materials {
                let axes: Vec<String> = c.per_axis.iter().map(|(a, k)| format!("{a} ×{k}")).collect();
                println!(
                    "{name}: {} permutations ({} passes{}{})",
                    c.total,
                    c.per_pass.len(),
                    if axes.is_empty() { String::new() } else { format!(" · {}", axes.join(" · ")) },
                    if c.excluded > 0 { format!(", {} excluded", c.excluded) } else { String::new() }
                );
            }
            if !no_compile {
                let plan = build::plan(lib, u64::MAX)?;
                let cache = downpour_dsl::cache::Cache::new(cache);
                let jobs = std::thread::available_parallelism().map_or(2, |n| n.get());
                build::compile(&plan, Some(&cache), jobs, &|_, _| {})?;
            }
            let compiled = if no_compile { "not compiled" } else { "GLSL compiled" };
            let effects = if effect_files.is_empty() {
                String::new()
            } else {
                format!(" and {} effect files", effect_files.len())
            };
            println!("ok: {} files{effects}, {} permutations, {compiled}", files.len(), counts.total);
            Ok(())
        }
        Command::Inspect { pack, json, tree, graph, dot } => {
            let pack =
                Pack::read(&pack).map_err(|e| Failure::User(downpour_dsl::Diagnostic::plain(e.to_string()).into()))?;
            if let Some(name) = tree {
                let one = (!name.is_empty()).then_some(name.as_str());
                if let Some(m) = one.filter(|m| !pack.manifest.permutations.iter().any(|p| p.material == *m)) {
                    let message = format!("the pack has no permutations of material `{m}`");
                    return Err(Failure::User(downpour_dsl::Diagnostic::plain(message).into()));
                }
                print!("{}", pack.manifest.permutation_tree(one));
                return Ok(());
            }
            if let Some(scene) = graph {
                let path = if scene.is_dir() { scene.join("scene.toml") } else { scene };
                let scene = downpour_dsl::scene_parse::load_scene(&path)?;
                let library = downpour_runtime::shaders::PipelineLibrary::new(std::sync::Arc::new(pack), None);
                let frame = downpour_runtime::render::resolve_frame(&scene, &library, scene.resolution)
                    .map_err(|e| render_cmd::render_failure(e, &scene))?;
                print!("{}", if dot { frame.to_dot() } else { frame.describe() });
                return Ok(());
            }
            let bytes = pack.to_bytes().len();
            let m = &pack.manifest;
            if json {
                let value = serde_json::json!({
                    "format_version": m.format_version,
                    "generator": m.generator,
                    "compiler": m.compiler,
                    "materials": m.materials,
                    "permutations": m.permutations.len(),
                    "unique_modules": m.stats.unique_modules,
                    "stage_modules": m.stats.stage_modules,
                    "unique_sources": m.stats.unique_sources,
                    "stage_sources": m.stats.stage_sources,
                    "dedup_ratio": m.stats.dedup_ratio(),
                    "spirv_bytes": m.stats.spirv_bytes,
                    "bytes": bytes,
                    "families": m.families(),
                });
                println!("{}", serde_json::to_string_pretty(&value).map_err(|e| Failure::Internal(e.into()))?);
            } else {
                println!("shader pack format {} · {} · {}", m.format_version, m.generator, m.compiler);
                println!("{} materials, {} permutations, {} bytes", m.materials.len(), m.permutations.len(), bytes);
                println!(
                    "{} stage modules → {} unique SPIR-V modules (dedup ratio {:.2}); {} distinct generated sources",
                    m.stats.stage_modules,
                    m.stats.unique_modules,
                    m.stats.dedup_ratio(),
                    m.stats.unique_sources
                );
                println!("effect families (folders of the library):");
                for f in m.families() {
                    println!(
                        "  {:<10} {:>4} permutations of {:>2} materials  effects: {}",
                        f.name,
                        f.permutations,
                        f.materials.len(),
                        if f.effects.is_empty() { "none".to_owned() } else { f.effects.join(", ") }
                    );
                }
                println!("materials:");
                for mat in &m.materials {
                    let axes: Vec<String> =
                        mat.axes.iter().map(|a| format!("{} ×{}", a.name, a.values.len())).collect();
                    println!(
                        "  {:<24} {:<10} {:>4} permutations  passes {} ×{}{}",
                        mat.name,
                        mat.domain,
                        mat.permutations,
                        mat.passes.join("/"),
                        mat.passes.len(),
                        if axes.is_empty() { String::new() } else { format!("  · {}", axes.join(" · ")) }
                    );
                }
            }
            Ok(())
        }
        Command::Bake { scene, jobs, ao_rays } => {
            let path = if scene.is_dir() { scene.join("scene.toml") } else { scene };
            let scene = downpour_dsl::scene_parse::load_scene(&path)?;
            let started = std::time::Instant::now();
            let options = downpour_assets::bake::BakeOptions { threads: jobs, ao_rays };
            let report = downpour_assets::bake::bake_scene(&scene, &options)?;
            eprintln!(
                "baked {} objects ({} texels) of {} in {:.2} s: {} files",
                scene.objects.len(),
                report.texels,
                path.display(),
                started.elapsed().as_secs_f64(),
                report.files.len()
            );
            Ok(())
        }
        Command::Render {
            scene,
            pack,
            library,
            frames,
            shot,
            size,
            out,
            device,
            validate,
            keep_unused,
            memory_budget,
        } => render_cmd::render(render_cmd::RenderArgs {
            scene,
            pack,
            materials: library.materials,
            includes: library.includes,
            frames,
            shots: shot,
            size,
            out,
            device,
            validate,
            keep_unused,
            memory_budget,
        }),
        Command::Report { what, library, out, device } => report(&what, &library, &out, device),
        Command::Devices { validate } => render_cmd::devices(validate),
        Command::Snapshot { library, out, flatten, whole_modules, scene } => {
            let lib = build::load_library(&library.paths())?;
            let plan = match scene {
                Some(path) => build::plan_for_scene(lib, &downpour_dsl::scene_parse::load_scene(&path)?, u64::MAX)?,
                None => build::plan(lib, u64::MAX)?,
            };
            let files =
                if flatten { build::flattened_files(&plan, !whole_modules) } else { build::snapshot_files(&plan) };
            write_snapshot(&out, &files).map_err(|e| Failure::Internal(e.into()))?;
            eprintln!("wrote {} generated sources to {}", files.len(), out.display());
            Ok(())
        }
        Command::Reference { library, out } => {
            let lib = build::load_library(&library.paths())?;
            let text = downpour_dsl::reference::reference_markdown(&lib);
            std::fs::write(&out, text).map_err(|e| Failure::Internal(e.into()))?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
    }
}

/// Replace `out` with exactly `files`: a fresh folder beside it, then a swap.
fn write_snapshot(out: &Path, files: &[(String, String)]) -> std::io::Result<()> {
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)?;
    let tmp = parent.join(format!(".snapshot.{}.tmp", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    for (rel, text) in files {
        let path = tmp.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, text)?;
    }
    if out.exists() {
        std::fs::remove_dir_all(out)?;
    }
    std::fs::rename(&tmp, out)
}

/// `downpour report accuracy`: builds the library's pack, then measures on the device (the drop
/// studies compile their kernel from `--includes`).
fn report(what: &str, library: &LibraryArgs, out: &Path, device: Option<String>) -> Result<(), Failure> {
    if what != "accuracy" {
        let message = format!("unknown report `{what}`; the reports are: accuracy");
        return Err(Failure::User(downpour_dsl::Diagnostic::plain(message).into()));
    }
    let pack_path = PathBuf::from("target/downpour/report.pack");
    let options = BuildOptions {
        out: pack_path.clone(),
        cache: Some(PathBuf::from("target/downpour/cache")),
        jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
        pack_budget: DEFAULT_PACK_BUDGET,
        progress: &|_, _| {},
    };
    build::build_pack(&library.paths(), &options)?;
    let pack = Pack::read(&pack_path).map_err(|e| Failure::Internal(e.into()))?;
    let selector = device.map_or(downpour_runtime::DeviceSelector::Default, downpour_runtime::DeviceSelector::Name);
    let mut command = String::from("downpour report accuracy");
    for arg in std::env::args().skip(3) {
        command.push(' ');
        command.push_str(&arg);
    }
    let options = downpour_studies::report::AccuracyOptions {
        pack: std::sync::Arc::new(pack),
        includes: library.includes.clone(),
        out_dir: out.to_owned(),
        command,
        device: downpour_runtime::DeviceOptions { selector, ..Default::default() },
    };
    let started = std::time::Instant::now();
    match downpour_studies::report::write_accuracy_report(&options) {
        Ok(path) => {
            eprintln!("wrote {} in {:.1} s", path.display(), started.elapsed().as_secs_f64());
            Ok(())
        }
        Err(downpour_studies::report::ReportError::Runtime(e)) => {
            Err(Failure::User(downpour_dsl::Diagnostic::plain(e.to_string()).into()))
        }
        Err(downpour_studies::report::ReportError::Shader(d)) => Err(Failure::User(d)),
        Err(e) => Err(Failure::Internal(e.into())),
    }
}
