//! The bodies of the fuzz targets: one function per input the tool reads from users, taking
//! the raw bytes of one input. Each runs the input as far as the tool would without a GPU or
//! glslang and checks what must hold of any input, valid or not:
//!
//! - it never panics, aborts or allocates past a limit (libFuzzer reports those);
//! - a refusal is a diagnostic with a message, whose span lies inside the file it points into,
//!   on character boundaries, and renders;
//! - what is accepted is sound: a material generates GLSL for each of its permutations, a pack's
//!   modules are well-formed SPIR-V, a mesh's vertices are finite and pack into 20 bytes each,
//!   an image has the texels its header announces and encodes into its mip chain.
//!
//! `fuzz/` runs these under libFuzzer (`scripts/fuzz.sh`); `tests/corpus.rs` replays the
//! committed corpus (`fuzz/corpus/TARGET.tar.gz`) through the same functions on stable, in CI.
//!
//! Where plain bytes rarely get past a checksum, the target forges one: [`pack`] also tries the
//! input with its module hashes and whole-file checksum recomputed ([`reseal_pack`]), and
//! [`image`] with every chunk's CRC recomputed ([`reseal_png`]), so mutations reach the manifest,
//! the SPIR-V checks and the decoder instead of stopping at the first checksum.

pub mod report;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use downpour_dsl::build::{self, Library, LibraryPaths};
use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::pack::{Pack, BLOB_ENTRY_LEN, CHECKSUM_LEN, HEADER_LEN, MAGIC};
use downpour_dsl::permutation::Permutation;
use downpour_dsl::{Diagnostics, SourceFile};
use downpour_runtime::scene_gpu::{self, block, BlockSupport, MeshData, Pixels, TextureEncoding, VertexPacking};

/// Permutations a fuzzed material may expand to and still be enumerated: past it the input is
/// only counted, which keeps one execution within milliseconds.
const ENUMERATE_BUDGET: u64 = 4096;

/// Texels of a decoded image past which it is not also encoded (mips and BC blocks).
const ENCODE_TEXELS: u64 = 1 << 10;

/// The repository, whose library and scenes the targets check inputs against.
pub fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The repository's library (its materials, effects and includes), loaded once.
fn library() -> &'static Library {
    static LIBRARY: OnceLock<Library> = OnceLock::new();
    LIBRARY.get_or_init(|| {
        build::load_library(&LibraryPaths::in_repository(&repository()))
            .unwrap_or_else(|d| panic!("the repository's library does not load: {d}"))
    })
}

fn includes() -> &'static IncludeLibrary {
    &library().includes
}

/// What must hold of any refusal: at least one diagnostic; each has a message; a span lies
/// inside the text of the file it names, on character boundaries; each renders.
pub fn check_diagnostics(diags: &Diagnostics) {
    assert!(!diags.is_empty(), "a refusal without a diagnostic");
    for d in &diags.0 {
        assert!(!d.message.trim().is_empty(), "a diagnostic without a message");
        if let (Some(file), Some(span)) = (&d.file, &d.span) {
            let text = &file.text;
            assert!(
                span.start <= span.end && span.end <= text.len(),
                "span {span:?} outside `{}` ({} bytes): {}",
                file.name,
                text.len(),
                d.message
            );
            assert!(
                text.is_char_boundary(span.start) && text.is_char_boundary(span.end),
                "span {span:?} splits a character of `{}`: {}",
                file.name,
                d.message
            );
        }
        assert!(!d.render().is_empty());
    }
}

/// A source file of the input's text; `None` for bytes that are not UTF-8 (which
/// [`build::read_source`] refuses before any parser sees them).
fn source(data: &[u8], name: &str) -> Option<Arc<SourceFile>> {
    let text = std::str::from_utf8(data).ok()?;
    Some(Arc::new(SourceFile::new(name, name, text)))
}

/// A material file: parsed against the library's modules and counted; within
/// [`ENUMERATE_BUDGET`] permutations, enumerated (as many as counted) and the stages of its
/// first, middle and last permutation generated.
pub fn material(data: &[u8]) {
    let Some(file) = source(data, "fuzz.toml") else { return };
    let modules = includes().module_names();
    let material = match downpour_dsl::parse::parse_material(file, &modules) {
        Ok(m) => m,
        Err(d) => return check_diagnostics(&d),
    };
    let library = Library { includes: includes().clone(), materials: vec![material], effects: Vec::new() };
    let count = match build::count_library(&library, u64::MAX) {
        Ok(c) => c,
        Err(d) => return check_diagnostics(&d),
    };
    if count.total > ENUMERATE_BUDGET {
        return;
    }
    let m = &library.materials[0];
    let all = downpour_dsl::permutation::enumerate(m);
    assert_eq!(all.len() as u64, count.total, "enumerated and counted permutations differ");
    let mut sample: Vec<&Permutation> =
        [all.first(), all.get(all.len() / 2), all.last()].into_iter().flatten().collect();
    sample.dedup_by_key(|p| p.key(m));
    for p in sample {
        let stages = downpour_dsl::codegen::generate(m, p, &library.includes);
        assert!(!stages.is_empty(), "permutation {} has no stages", p.key(m));
        for stage in &stages {
            assert!(stage.body.contains("void main"), "permutation {} generated no entry point", p.key(m));
        }
    }
}

/// An effect file: parsed, then linked against the library as a build links it.
pub fn effect(data: &[u8]) {
    let Some(file) = source(data, "fuzz.effect.toml") else { return };
    let effect = match downpour_dsl::effect_parse::parse_effect(file) {
        Ok(e) => e,
        Err(d) => return check_diagnostics(&d),
    };
    if let Err(d) = build::link_effects(library(), &mut [effect]) {
        check_diagnostics(&d);
    }
}

/// A scene file, read as if it lay in `scenes/toyshop/` (so its meshes and lightmaps resolve
/// there): parsed and validated, checked against the library, and its reachable permutations
/// found as a scene build finds them.
pub fn scene(data: &[u8]) {
    let Some(file) = source(data, "fuzz.scene.toml") else { return };
    let scene = match downpour_dsl::scene_parse::parse_scene(file, repository().join("scenes/toyshop")) {
        Ok(s) => s,
        Err(d) => return check_diagnostics(&d),
    };
    if let Err(d) = downpour_dsl::scene_parse::check_against_library(&scene, library()) {
        return check_diagnostics(&d);
    }
    if let Err(d) = downpour_dsl::reach::reachable(&scene, library()) {
        check_diagnostics(&d);
    }
}

/// A pack: the bytes as they are, then resealed ([`reseal_pack`]) so that altered modules and
/// manifests get past the checksum to the checks behind it. Whatever loads has only
/// well-formed modules, each matching its hash, and permutations naming modules and layouts
/// that exist.
pub fn pack(data: &[u8]) {
    check_pack(data);
    if let Some(resealed) = reseal_pack(data) {
        check_pack(&resealed);
    }
}

fn check_pack(bytes: &[u8]) {
    let Ok(pack) = Pack::from_bytes(bytes, "fuzz.pack") else { return };
    for (words, hash) in pack.modules.iter().zip(&pack.module_hashes) {
        let data: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        assert_eq!(blake3::hash(&data).as_bytes(), hash, "a module that does not match its hash loaded");
        downpour_dsl::pack::check_spirv(words).expect("a malformed module loaded");
    }
    for p in &pack.manifest.permutations {
        assert!((p.layout as usize) < pack.manifest.layouts.len(), "a permutation names a missing layout");
        assert!(p.stages.iter().all(|s| (s.module as usize) < pack.modules.len()), "a stage names a missing module");
    }
    // What loads writes a pack that loads as the same (the manifest's JSON may have been
    // spelled another way, so not necessarily the same bytes).
    let written = pack.to_bytes();
    let again = Pack::from_bytes(&written, "fuzz.pack").expect("a loaded pack, written again, does not load");
    assert_eq!(again.to_bytes(), written, "a loaded pack, written again, loads as another");
}

/// `bytes` with every blob-table hash recomputed over the module it points at and the
/// whole-file checksum recomputed: what someone altering a pack on purpose would write. `None`
/// where the header does not describe a file of this length.
pub fn reseal_pack(bytes: &[u8]) -> Option<Vec<u8>> {
    if bytes.len() < HEADER_LEN + CHECKSUM_LEN || &bytes[..8] != MAGIC {
        return None;
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
    let count = u32_at(12) as usize;
    let manifest = usize::try_from(u64_at(16)).ok()?;
    let blobs = usize::try_from(u64_at(24)).ok()?;
    let table = HEADER_LEN.checked_add(manifest)?;
    let blob_start = table.checked_add(count.checked_mul(BLOB_ENTRY_LEN)?)?;
    let end = blob_start.checked_add(blobs)?;
    if end.checked_add(CHECKSUM_LEN)? != bytes.len() {
        return None;
    }
    let mut out = bytes[..end].to_vec();
    for i in 0..count {
        let e = table + i * BLOB_ENTRY_LEN;
        let (offset, len) = (u64_at(e + 32), u64_at(e + 40));
        let Some(range) = usize::try_from(offset).ok().zip(usize::try_from(len).ok()).and_then(|(o, l)| {
            let end = o.checked_add(l)?;
            (end <= blobs).then(|| blob_start + o..blob_start + end)
        }) else {
            continue;
        };
        let hash = *blake3::hash(&bytes[range]).as_bytes();
        out[e..e + 32].copy_from_slice(&hash);
    }
    let checksum = *blake3::hash(&out).as_bytes();
    out.extend_from_slice(&checksum);
    Some(out)
}

/// An OBJ mesh: read as the renderer reads it, then packed into its 20-byte vertices as the
/// upload packs them. What is accepted has triangles, finite vertices and unit-length normals.
pub fn mesh(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let mesh = match MeshData::parse_obj(&text) {
        Ok(m) => m,
        Err(e) => {
            assert!(!e.reason.is_empty(), "a mesh refused without a reason");
            return;
        }
    };
    assert!(mesh.vertex_count() > 0 && mesh.vertex_count() % 3 == 0, "a mesh of {} vertices", mesh.vertex_count());
    assert!(mesh.vertices.iter().all(|v| v.is_finite()), "a mesh with a vertex attribute that is not finite");
    let packing = VertexPacking::of(&mesh);
    let bytes = packing.pack(&mesh);
    assert_eq!(bytes.len(), mesh.vertex_count() as usize * 20, "20 bytes a vertex");
    assert!(packing.position_error().is_finite(), "the packing's position error is not finite");
}

/// A PNG image: decoded as a texture is (its size checked from the header before its texels
/// are allocated), then, if small, encoded into its mip chain as each kind of texture. Tried as
/// it is and with every chunk's CRC recomputed ([`reseal_png`]).
pub fn image(data: &[u8]) {
    check_image(data);
    if let Some(resealed) = reseal_png(data) {
        check_image(&resealed);
    }
}

fn check_image(bytes: &[u8]) {
    let Ok(pixels) = scene_gpu::decode_png(Path::new("fuzz.png"), bytes) else { return };
    let max = downpour_dsl::limits::MAX_TEXTURE_SIDE;
    assert!(pixels.width <= max && pixels.height <= max, "a {}x{} texture loaded", pixels.width, pixels.height);
    assert_eq!(pixels.rgba.len() as u64, 4 * u64::from(pixels.width) * u64::from(pixels.height), "texels");
    if u64::from(pixels.width) * u64::from(pixels.height) <= ENCODE_TEXELS {
        encode_all(&pixels);
    }
}

fn encode_all(pixels: &Pixels) {
    let support = BlockSupport::all();
    for encoding in [TextureEncoding::Color, TextureEncoding::Linear, TextureEncoding::Mask, TextureEncoding::Normal] {
        let format = scene_gpu::texture_format(encoding, pixels, &support);
        let encoded = block::encode(pixels, encoding, format);
        let (mut w, mut h) = (pixels.width, pixels.height);
        for level in &encoded.levels {
            assert_eq!(level.len(), block::level_bytes(format, w, h), "a {w}x{h} level of {format:?}");
            (w, h) = ((w / 2).max(1), (h / 2).max(1));
        }
    }
}

/// `bytes` with the CRC of every complete chunk recomputed, `None` if they do not start with
/// the PNG signature.
pub fn reseal_png(bytes: &[u8]) -> Option<Vec<u8>> {
    const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    if !bytes.starts_with(&SIGNATURE) {
        return None;
    }
    let mut out = bytes.to_vec();
    let mut at = SIGNATURE.len();
    while at + 12 <= out.len() {
        let len = u32::from_be_bytes(out[at..at + 4].try_into().expect("4 bytes")) as usize;
        let Some(crc_at) = (at + 8).checked_add(len).filter(|&c| c + 4 <= out.len()) else { break };
        let crc = crc32fast::hash(&out[at + 4..crc_at]);
        out[crc_at..crc_at + 4].copy_from_slice(&crc.to_be_bytes());
        at = crc_at + 4;
    }
    Some(out)
}

/// The inputs of a corpus archive (`fuzz/corpus/TARGET.tar.gz`, which `scripts/fuzz.sh`
/// writes: the minimised corpus, a few megabytes of small files, kept as one compressed file),
/// by name. Reads the ustar archives GNU tar writes: regular files, names under 100 bytes.
pub fn read_corpus(path: &Path) -> std::io::Result<Vec<(String, Vec<u8>)>> {
    use std::io::Read;
    let invalid =
        |why: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, format!("{}: {why}", path.display()));
    let mut bytes = Vec::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path)?).read_to_end(&mut bytes)?;
    let mut inputs = Vec::new();
    let mut at = 0;
    while at + 512 <= bytes.len() {
        let header = &bytes[at..at + 512];
        if header.iter().all(|&b| b == 0) {
            break;
        }
        let field = |from: usize, to: usize| {
            let f = &header[from..to];
            String::from_utf8_lossy(&f[..f.iter().position(|&b| b == 0).unwrap_or(f.len())]).into_owned()
        };
        let name = field(0, 100);
        let size = usize::from_str_radix(field(124, 136).trim(), 8).map_err(|_| invalid("a header without a size"))?;
        at += 512;
        let data = bytes.get(at..at + size).ok_or_else(|| invalid("truncated"))?;
        if matches!(header[156], b'0' | 0) {
            inputs.push((name, data.to_vec()));
        }
        at += size.div_ceil(512) * 512;
    }
    Ok(inputs)
}

/// A fuzz target's body: the bytes of one input.
pub type Target = fn(&[u8]);

/// The targets by name, as `fuzz/fuzz_targets/` and the corpus archives name them.
pub const TARGETS: [(&str, Target); 6] =
    [("material", material), ("effect", effect), ("scene", scene), ("pack", pack), ("mesh", mesh), ("image", image)];
