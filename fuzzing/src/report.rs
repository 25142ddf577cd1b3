//! The generated tables of `book/src/reports/reliability.md`: the fuzz runs (from
//! `book/src/reports/data/fuzz.tsv`, which `scripts/fuzz.sh` writes, and the regression inputs
//! under `fuzz/regressions/`) and the limits the tool enforces (from the constants that
//! enforce them). `fuzzing/tests/report.rs` holds the page to them.

use std::path::Path;

use crate::TARGETS;

/// What each fuzz target reads, for the table.
pub const TARGET_INPUTS: [(&str, &str); 6] = [
    ("material", "a material file: parse, count, enumerate, generate"),
    ("effect", "an effect file: parse, link against the library"),
    ("scene", "a scene file: parse, validate, check against the library, reach"),
    ("pack", "a pack, as is and resealed (hashes and checksum recomputed)"),
    ("mesh", "an OBJ mesh: read, pack into 20-byte vertices"),
    ("image", "a PNG, as is and resealed (CRCs recomputed): decode, encode"),
];

/// One target's row of `fuzz.tsv`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FuzzRun {
    pub target: String,
    pub executions: u64,
    pub seconds: u64,
    pub corpus: u64,
    pub commit: String,
}

/// The rows of `fuzz.tsv` (a header, then target, executions, seconds, corpus, commit).
pub fn read_runs(tsv: &str) -> Result<Vec<FuzzRun>, String> {
    tsv.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let f: Vec<&str> = line.split('\t').collect();
            let number = |i: usize| f.get(i).and_then(|v| v.parse::<u64>().ok()).ok_or(format!("bad row `{line}`"));
            Ok(FuzzRun {
                target: f[0].to_owned(),
                executions: number(1)?,
                seconds: number(2)?,
                corpus: number(3)?,
                commit: f.get(4).ok_or(format!("bad row `{line}`"))?.to_string(),
            })
        })
        .collect()
}

/// Inputs under `dir` (a target's regression folder), sorted.
fn regressions(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    names.sort();
    names
}

/// The fuzz table: one row per target, in [`TARGETS`] order.
pub fn fuzz_table(runs: &[FuzzRun], fuzz_dir: &Path) -> String {
    let mut out = String::from(
        "| target | what one execution does | executions | seconds | corpus inputs | crashes found and fixed | commit |\n\
         |---|---|---:|---:|---:|---|---|\n",
    );
    for (name, _) in TARGETS {
        let what = TARGET_INPUTS.iter().find(|(t, _)| *t == name).map_or("", |(_, w)| w);
        let fixed = regressions(&fuzz_dir.join("regressions").join(name));
        let fixed = if fixed.is_empty() {
            "none".to_owned()
        } else {
            fixed.iter().map(|f| format!("`{f}`")).collect::<Vec<_>>().join(", ")
        };
        match runs.iter().find(|r| r.target == name) {
            Some(r) => out.push_str(&format!(
                "| `{name}` | {what} | {} | {} | {} | {fixed} | {} |\n",
                thousands(r.executions),
                r.seconds,
                r.corpus,
                r.commit
            )),
            None => out.push_str(&format!("| `{name}` | {what} | not run | | | {fixed} | |\n")),
        }
    }
    out
}

fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 && n % (1 << 30) == 0 => format!("{} GiB", n >> 30),
        n if n >= 1 << 20 && n % (1 << 20) == 0 => format!("{} MiB", n >> 20),
        n => format!("{n} bytes"),
    }
}

/// The limits table, from the constants the tool enforces.
pub fn limits_table() -> String {
    use downpour_dsl::{checks, files, frame, limits, scene};
    let rows: Vec<(&str, String, &str)> = vec![
        ("Side of a frame, render target or `--size`", format!("{} texels", limits::MAX_IMAGE_SIDE), "`dsl::limits::MAX_IMAGE_SIDE`"),
        ("Side of a texture file, read from its header before decoding", format!("{} texels", limits::MAX_TEXTURE_SIDE), "`dsl::limits::MAX_TEXTURE_SIDE`"),
        ("Compile and bake threads, `--jobs`", limits::MAX_JOBS.to_string(), "`dsl::limits::MAX_JOBS`"),
        ("Permutations of a material budget or `--pack-budget` (counts are checked arithmetic; overflow names the axes)", thousands(limits::MAX_PERMUTATIONS), "`dsl::limits::MAX_PERMUTATIONS`"),
        ("Parameters of a material", limits::MAX_MATERIAL_PARAMS.to_string(), "`dsl::limits::MAX_MATERIAL_PARAMS`"),
        ("Axes of a material", limits::MAX_AXES.to_string(), "`dsl::limits::MAX_AXES`"),
        ("Values of one axis", limits::MAX_AXIS_VALUES.to_string(), "`dsl::limits::MAX_AXIS_VALUES`"),
        ("Exclusions of one pass", downpour_dsl::permutation::MAX_EXCLUSIONS_PER_PASS.to_string(), "`dsl::permutation::MAX_EXCLUSIONS_PER_PASS`"),
        ("Material, effect, scene or include source", bytes(files::MAX_SOURCE_BYTES), "`dsl::files::MAX_SOURCE_BYTES`"),
        ("Pack file", bytes(files::MAX_PACK_BYTES), "`dsl::files::MAX_PACK_BYTES`"),
        ("Mesh file", bytes(files::MAX_MESH_BYTES), "`dsl::files::MAX_MESH_BYTES`"),
        ("Magnitude of an OBJ vertex or texture coordinate", format!("{:e}", limits::MAX_MESH_COORDINATE), "`dsl::limits::MAX_MESH_COORDINATE`"),
        ("An OBJ file's `# metres_per_uv`", format!("{:e}", limits::MAX_METRES_PER_UV), "`dsl::limits::MAX_METRES_PER_UV`"),
        ("PNG file", bytes(downpour_runtime::scene_gpu::MAX_PNG_BYTES), "`runtime::scene_gpu::MAX_PNG_BYTES`"),
        ("Dynamic point lights of a scene (a ninth is an error at its table)", scene::MAX_DYNAMIC_POINT_LIGHTS.to_string(), "`dsl::scene::MAX_DYNAMIC_POINT_LIGHTS`"),
        ("Ripple lattice-cell updates a frame", thousands(checks::MAX_RIPPLE_CELL_UPDATES), "`dsl::checks::MAX_RIPPLE_CELL_UPDATES`"),
        ("Device memory of a render, unless the scene's `memory_budget_mb` or `--memory-budget` says otherwise; enforced before each allocation", bytes(frame::DEFAULT_MEMORY_BUDGET), "`dsl::frame::DEFAULT_MEMORY_BUDGET`"),
    ];
    let mut out = String::from("| what | at most | constant |\n|---|---:|---|\n");
    for (what, value, constant) in rows {
        out.push_str(&format!("| {what} | {value} | {constant} |\n"));
    }
    out
}

/// `page` with the text between `<!-- NAME:begin -->` and `<!-- NAME:end -->` replaced by
/// `content`; `None` if the markers are missing.
pub fn fill(page: &str, name: &str, content: &str) -> Option<String> {
    let begin = format!("<!-- {name}:begin -->\n");
    let end = format!("<!-- {name}:end -->");
    let a = page.find(&begin)? + begin.len();
    let b = a + page[a..].find(&end)?;
    Some(format!("{}{content}{}", &page[..a], &page[b..]))
}
