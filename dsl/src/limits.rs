//! The limits the tool enforces on what its inputs ask for, each with a clear error where the
//! input asks for more: a size, a count or a thread pool beyond these is a mistake (or hostile),
//! and allocating it would end in an abort or a machine that never finishes.

/// The longest side of a render target, an output frame (`scene.resolution`, `--size`) or an
/// effect's fixed-size target, texels: Vulkan's guaranteed minimum of `maxImageDimension2D` is
/// 4096 and every device here supports 16384.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The longest side of a texture file, texels, checked from its header before it is decoded
/// (8192² RGBA is 256 MiB of host memory, with its mip chain a third more).
pub const MAX_TEXTURE_SIDE: u32 = 8192;

/// Compile and bake threads (`--jobs`).
pub const MAX_JOBS: usize = 256;

/// The most permutations a material's `budget` or a pack's `--pack-budget` may allow: each one
/// is generated GLSL and a compile (the library has about 300), so a budget beyond this would
/// enumerate for hours or exhaust memory before the first shader is written.
pub const MAX_PERMUTATIONS: u64 = 1 << 20;

/// The most parameters a material declares: each is a member of its parameter block and a line
/// of every permutation's generated GLSL (the library's largest has about 30).
pub const MAX_MATERIAL_PARAMS: usize = 256;

/// The most axes a material declares, and values one axis takes: every value is a define of
/// every permutation, and checking values against one another is quadratic (the library's
/// widest axis has 4 values).
pub const MAX_AXES: usize = 32;
pub const MAX_AXIS_VALUES: usize = 64;

/// The largest magnitude of an OBJ file's vertex coordinate (`v`, metres) and texture
/// coordinate (`vt`): ten thousand kilometres. Beyond it, the edges' cross products on the way to
/// normals and tangents, and the mesh's bounds, overflow f32.
pub const MAX_MESH_COORDINATE: f32 = 1.0e7;

/// The largest `# metres_per_uv` of an OBJ file: uv0 is `vt` times it, and must stay finite.
pub const MAX_METRES_PER_UV: f32 = 1.0e4;
