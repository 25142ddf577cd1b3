//! Scene resources on the device: meshes from OBJ files (read by `downpour_dsl::mesh`), textures from PNG (via
//! `png`) with the built-ins materials name (`black`, `white`, `gray`, `flat_normal`), mip
//! chains, RGBS lightmaps packed into 10-10-10-2 texels as the chapter stores them, and the
//! small fixed textures every frame binds (PCF rotations, the stand-in shadow map of a scene
//! without shadows).
//!
//! Textures are block-compressed where the device samples BC formats: what a texture holds
//! ([`TextureEncoding`]: colour, mask, normal map, data, RGBS) picks its format by one rule
//! ([`texture_format`]: BC1/BC3 sRGB, BC4, BC5, or uncompressed), its mips are filtered for
//! what it holds ([`mips`]) and every level is compressed ([`block`]); encoded textures are
//! kept in a disk cache ([`encoded_cache`]) so a second render does not encode them again.
//!
//! Meshes are expanded to plain triangle lists of float vertices ([`MeshData`]: position,
//! normal, uv0, uv1, tangent, 14 floats) and packed for the device into the surface domain's
//! 20-byte vertex ([`VertexPacking`]: 16-bit positions within the mesh's bounds, 10-10-10-2
//! normals and tangents, one 16-bit uv), the layout [`crate::shaders::vertex_layout`] takes
//! from the reflection; each object's draw data carries what unpacks them. OBJ files carry one set of
//! texture coordinates, the lightmap layout: uv1 is `vt` as stored, and the detail coordinates
//! uv0 are `vt` times the file's `# metres_per_uv` header (the mesh convention of
//! `downpour-assets`), texture coordinates in metres; a file without the header has uv0 = uv1.

pub mod block;
pub mod encoded_cache;
pub mod mips;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub use block::{texture_format, BlockSupport, EncodedTexture};
pub use encoded_cache::EncodedCache;
pub use mips::mip_chain;

use crate::math::Vec3;
use crate::vulkan::{
    vk, Access, Buffer, BufferDesc, BufferLocation, ColorAttachment, DepthAttachment, Device, Image, ImageDesc,
    RenderingDesc, Result, RuntimeError, ViewDesc,
};

/// Floats per vertex of the surface domain.
pub const SURFACE_VERTEX_FLOATS: usize = 14;

/// Why a scene asset could not be loaded; the renderer reports these as user errors.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    #[error("mesh {}: {reason}", path.display())]
    Mesh { path: PathBuf, reason: String },
    #[error("texture {}: {reason}", path.display())]
    Texture { path: PathBuf, reason: String },
    #[error(transparent)]
    Device(#[from] RuntimeError),
}

/// One triangle corner as read from a file: position, normal if given, uv0.
pub type Corner = (Vec3, Option<Vec3>, [f32; 2]);

/// Triangle-list vertices as floats (position, normal, uv0, uv1, tangent), with their bounds
/// and the ratio of uv0 to uv1; [`VertexPacking`] packs them for the device.
#[derive(Clone, Debug)]
pub struct MeshData {
    pub vertices: Vec<f32>,
    pub bounds: (Vec3, Vec3),
    /// uv0 = uv1 × this: the OBJ's metres per uv.
    pub detail_scale: f32,
}

impl MeshData {
    pub fn vertex_count(&self) -> u32 {
        (self.vertices.len() / SURFACE_VERTEX_FLOATS) as u32
    }

    /// Reads an OBJ file through [`downpour_dsl::mesh::parse_obj`], whose errors (at their
    /// line where one is to blame) it passes on.
    pub fn load_obj(path: &Path) -> Result<Self, AssetError> {
        let bad = |reason: String| AssetError::Mesh { path: path.to_owned(), reason };
        let text = downpour_dsl::files::read_regular(path, downpour_dsl::files::MAX_MESH_BYTES)
            .map_err(|e| bad(e.to_string()))?;
        Self::parse_obj(&String::from_utf8_lossy(&text)).map_err(|e| bad(e.to_string()))
    }

    /// The vertex stream of an OBJ file's text.
    pub fn parse_obj(text: &str) -> Result<Self, downpour_dsl::mesh::ObjError> {
        let mesh = downpour_dsl::mesh::parse_obj(text)?;
        let corner = |(p, n, uv): downpour_dsl::mesh::Corner| (Vec3(p), n.map(Vec3), uv.unwrap_or([0.0, 0.0]));
        let triangles: Vec<[Corner; 3]> = mesh.triangles.into_iter().map(|t| t.map(corner)).collect();
        Ok(Self::from_triangles(&triangles, mesh.metres_per_uv))
    }

    /// Builds the vertex stream; missing normals become face normals, tangents follow uv0.
    /// uv1 is each corner's uv, uv0 the same times `detail_scale`.
    pub fn from_triangles(triangles: &[[Corner; 3]], detail_scale: f32) -> Self {
        let mut vertices = Vec::with_capacity(triangles.len() * 3 * SURFACE_VERTEX_FLOATS);
        let mut lo = Vec3::new(f32::MAX, f32::MAX, f32::MAX);
        let mut hi = Vec3::new(f32::MIN, f32::MIN, f32::MIN);
        for tri in triangles {
            let [(p0, _, t0), (p1, _, t1), (p2, _, t2)] = *tri;
            let (e1, e2) = (p1 - p0, p2 - p0);
            let face = e1.cross(e2).normalize_or(Vec3::new(0.0, 1.0, 0.0));
            let (du1, dv1, du2, dv2) = (t1[0] - t0[0], t1[1] - t0[1], t2[0] - t0[0], t2[1] - t0[1]);
            let det = du1 * dv2 - du2 * dv1;
            let tangent = if det.abs() > 1e-12 { (e1 * dv2 - e2 * dv1) * (1.0 / det) } else { e1 };
            let tangent = tangent.normalize_or(Vec3::new(1.0, 0.0, 0.0));
            for &(p, n, uv) in tri {
                let n = n.map_or(face, |n| n.normalize_or(face));
                lo = lo.min(p);
                hi = hi.max(p);
                vertices.extend_from_slice(&p.0);
                vertices.extend_from_slice(&n.0);
                vertices.extend_from_slice(&[uv[0] * detail_scale, uv[1] * detail_scale]);
                vertices.extend_from_slice(&uv);
                vertices.extend_from_slice(&[tangent.0[0], tangent.0[1], tangent.0[2], 1.0]);
            }
        }
        Self { vertices, bounds: (lo, hi), detail_scale }
    }
}

/// How a mesh's vertices are packed into the surface domain's 20-byte vertex
/// (`downpour_dsl::layout::SURFACE_VERTEX`), and the draw data that unpacks them.
///
/// Error bounds, each the half step of its quantisation: a position is within
/// `size / 65535 / 2` of the float on each axis ([`VertexPacking::position_error`]: 0.35 mm
/// over the corner's 45 m road), a uv within `range / 65535 / 2`, and a unit normal or tangent
/// within 1/1023 on each component before the shader normalises it (0.1° at most).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexPacking {
    pub position_lo: [f32; 3],
    pub position_size: [f32; 3],
    pub detail_scale: f32,
    pub uv_lo: [f32; 2],
    pub uv_size: [f32; 2],
}

impl VertexPacking {
    /// Unpacks to the packed values themselves: for draws that have no mesh.
    pub const IDENTITY: Self =
        Self { position_lo: [0.0; 3], position_size: [1.0; 3], detail_scale: 1.0, uv_lo: [0.0; 2], uv_size: [1.0; 2] };

    /// The packing of `data`'s vertices: its bounds and its uv1's.
    pub fn of(data: &MeshData) -> Self {
        let (lo, hi) = data.bounds;
        let mut uv_lo = [f32::MAX; 2];
        let mut uv_hi = [f32::MIN; 2];
        for v in data.vertices.chunks_exact(SURFACE_VERTEX_FLOATS) {
            for k in 0..2 {
                uv_lo[k] = uv_lo[k].min(v[8 + k]);
                uv_hi[k] = uv_hi[k].max(v[8 + k]);
            }
        }
        if data.vertices.is_empty() {
            return Self::IDENTITY;
        }
        Self {
            position_lo: lo.0,
            position_size: [hi.0[0] - lo.0[0], hi.0[1] - lo.0[1], hi.0[2] - lo.0[2]],
            detail_scale: data.detail_scale,
            uv_lo,
            uv_size: [uv_hi[0] - uv_lo[0], uv_hi[1] - uv_lo[1]],
        }
    }

    /// The largest distance of a packed position from its float, per axis, world units of
    /// the mesh's file.
    pub fn position_error(&self) -> f32 {
        self.position_size.iter().fold(0.0f32, |m, &s| m.max(s)) / 65535.0 / 2.0
    }

    /// `data`'s vertices packed, 20 bytes each.
    pub fn pack(&self, data: &MeshData) -> Vec<u8> {
        let unorm16 = |v: f32, lo: f32, size: f32| {
            if size > 0.0 {
                (((v - lo) / size).clamp(0.0, 1.0) * 65535.0).round() as u16
            } else {
                0
            }
        };
        let unit10 = |v: &[f32], w: u32| {
            let q = |c: f32| ((c.clamp(-1.0, 1.0) * 0.5 + 0.5) * 1023.0).round() as u32;
            q(v[0]) | q(v[1]) << 10 | q(v[2]) << 20 | w << 30
        };
        let mut out = Vec::with_capacity(data.vertices.len() / SURFACE_VERTEX_FLOATS * 20);
        for v in data.vertices.chunks_exact(SURFACE_VERTEX_FLOATS) {
            for ((&p, &lo), &size) in v[..3].iter().zip(&self.position_lo).zip(&self.position_size) {
                out.extend_from_slice(&unorm16(p, lo, size).to_le_bytes());
            }
            out.extend_from_slice(&0u16.to_le_bytes());
            out.extend_from_slice(&unit10(&v[3..6], 0).to_le_bytes());
            for k in 0..2 {
                out.extend_from_slice(&unorm16(v[8 + k], self.uv_lo[k], self.uv_size[k]).to_le_bytes());
            }
            out.extend_from_slice(&unit10(&v[10..13], if v[13] < 0.0 { 0 } else { 3 }).to_le_bytes());
        }
        out
    }

    /// What the vertex stage reads back from `bytes` (as [`Self::pack`] wrote them), as the
    /// float vertices of [`MeshData`]: the generated `main()`'s arithmetic, for tests.
    pub fn unpack(&self, bytes: &[u8]) -> Vec<f32> {
        let word = |b: &[u8], at: usize| u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]);
        let half = |b: &[u8], at: usize| f32::from(u16::from_le_bytes([b[at], b[at + 1]])) / 65535.0;
        let unit = |w: u32, k: u32| ((w >> (10 * k)) & 1023) as f32 / 1023.0 * 2.0 - 1.0;
        let mut out = Vec::with_capacity(bytes.len() / 20 * SURFACE_VERTEX_FLOATS);
        for b in bytes.chunks_exact(20) {
            for k in 0..3 {
                out.push(self.position_lo[k] + half(b, 2 * k) * self.position_size[k]);
            }
            let n = word(b, 8);
            out.extend((0..3).map(|k| unit(n, k)));
            let uv: Vec<f32> = (0..2).map(|k| self.uv_lo[k] + half(b, 12 + 2 * k) * self.uv_size[k]).collect();
            out.extend(uv.iter().map(|u| u * self.detail_scale));
            out.extend_from_slice(&uv);
            let t = word(b, 16);
            out.extend((0..3).map(|k| unit(t, k)));
            out.push(if t >> 30 > 1 { 1.0 } else { -1.0 });
        }
        out
    }
}

/// A mesh's vertex buffer on the device.
pub struct GpuMesh {
    pub buffer: Buffer,
    pub vertex_count: u32,
    pub bounds: (Vec3, Vec3),
    /// How its vertices are packed: the draw data of every object drawing it unpacks them.
    pub packing: VertexPacking,
}

impl GpuMesh {
    // The buffer stays host-visible: scenes are small, and the raw layer has no buffer copy.
    pub fn upload(device: &Device, name: &str, data: &MeshData) -> Result<Self> {
        let packing = VertexPacking::of(data);
        let bytes = packing.pack(data);
        let desc = BufferDesc::new(bytes.len() as u64, vk::BufferUsageFlags::VERTEX_BUFFER, BufferLocation::Upload);
        let mut buffer = Buffer::new(device, name, desc)?;
        buffer.write(0, &bytes)?;
        Ok(Self { buffer, vertex_count: data.vertex_count(), bounds: data.bounds, packing })
    }
}

/// What a texture's texels hold, which decides how its mips are filtered ([`mip_chain`]) and
/// how it is stored ([`texture_format`], the rule per kind).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TextureEncoding {
    /// Colour, stored sRGB and decoded to linear when sampled; mips filtered in linear light.
    /// BC1 (BC3 where alpha is not all 255).
    Color,
    /// Data read as stored, every channel (rotations, flipbooks, built-ins): RGBA8.
    Linear,
    /// One channel of data in r (height, chipping, rain streaks, puddle depth): BC4, whose
    /// views repeat r into g and b as the grey RGBA8 upload stored it.
    Mask,
    /// A tangent-space normal map, x and y in r and g (0.5 = 0): BC5, which keeps those two;
    /// `normal_from_map` rebuilds z. Mips renormalised.
    Normal,
    /// An RGBS HDR lightmap: 10-10-10-2 texels, alpha the 2-bit scale (section 3.3.2). One
    /// level, bound to a nearest sampler: texels with different scales do not blend into valid
    /// ones, so `rgbs_decode_bilinear` (`includes/hdr.glsl`) decodes four and blends those.
    Rgbs,
}

/// Decoded RGBA8 pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pixels {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Pixels {
    /// Every alpha is 255.
    pub fn is_opaque(&self) -> bool {
        self.rgba.chunks_exact(4).all(|t| t[3] == 255)
    }

    /// Opaque and grey (r = g = b everywhere): one channel of data, however the PNG stored it.
    pub fn is_grey(&self) -> bool {
        self.rgba.chunks_exact(4).all(|t| t[0] == t[1] && t[1] == t[2] && t[3] == 255)
    }
}

/// The built-in textures materials may name instead of a file.
pub fn builtin(name: &str) -> Option<[u8; 4]> {
    Some(match name {
        "black" => [0, 0, 0, 255],
        "white" => [255, 255, 255, 255],
        "gray" | "grey" => [128, 128, 128, 255],
        "flat_normal" => [128, 128, 255, 255],
        _ => return None,
    })
}

/// The largest PNG file read: an 8192² RGBA image of 16-bit channels, incompressible, is
/// 512 MiB; the decoded size is held to [`downpour_dsl::limits::MAX_TEXTURE_SIDE`] separately.
pub const MAX_PNG_BYTES: u64 = 1 << 30;

pub fn read_png(path: &Path) -> Result<Pixels, AssetError> {
    let fail = |reason: String| AssetError::Texture { path: path.to_owned(), reason };
    let bytes = downpour_dsl::files::read_regular(path, MAX_PNG_BYTES).map_err(|e| fail(e.to_string()))?;
    decode_png(path, &bytes)
}

/// Decodes the PNG file `bytes` (read from `path`, which errors name).
pub fn decode_png(path: &Path, bytes: &[u8]) -> Result<Pixels, AssetError> {
    let fail = |reason: String| AssetError::Texture { path: path.to_owned(), reason };
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| fail(e.to_string()))?;
    // From the header, before a byte of the image is allocated.
    let (width, height) = (reader.info().width, reader.info().height);
    let max = downpour_dsl::limits::MAX_TEXTURE_SIDE;
    if width > max || height > max {
        return Err(fail(format!("{width}x{height} texels, larger than {max} on a side, the largest texture")));
    }
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| fail(e.to_string()))?;
    let data = &buf[..info.buffer_size()];
    let rgba: Vec<u8> = match info.color_type {
        png::ColorType::Rgba => data.to_vec(),
        png::ColorType::Rgb => data.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect(),
        png::ColorType::Grayscale => data.iter().flat_map(|&g| [g, g, g, 255]).collect(),
        png::ColorType::GrayscaleAlpha => data.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0], p[1]]).collect(),
        png::ColorType::Indexed => return Err(fail("indexed PNG was not expanded".to_owned())),
    };
    Ok(Pixels { width: info.width, height: info.height, rgba })
}

/// Packs RGBA8 RGBS texels into `A2B10G10R10` words: rgb widened to 10 bits, the scale
/// quantised to the 2 bits the chapter's lightmaps keep.
pub fn pack_rgbs(rgba: &[u8]) -> Vec<u8> {
    rgba.chunks_exact(4)
        .flat_map(|p| {
            let widen = |v: u8| (u32::from(v) * 1023 + 127) / 255;
            let a = (u32::from(p[3]) * 3 + 127) / 255;
            (widen(p[0]) | widen(p[1]) << 10 | widen(p[2]) << 20 | a << 30).to_le_bytes()
        })
        .collect()
}

/// Creates a sampled image from `pixels` with a full mip chain (one level for RGBS), in the
/// format [`texture_format`] gives on this device, and leaves it in
/// [`Access::FragmentShaderRead`].
pub fn upload_texture(device: &Device, name: &str, pixels: &Pixels, encoding: TextureEncoding) -> Result<Image> {
    let format = texture_format(encoding, pixels, &BlockSupport::of(device));
    upload_encoded(device, name, &block::encode(pixels, encoding, format))
}

/// Creates a sampled image holding `texture`'s levels and leaves it in
/// [`Access::FragmentShaderRead`].
pub fn upload_encoded(device: &Device, name: &str, texture: &EncodedTexture) -> Result<Image> {
    let mut staging_bytes = Vec::with_capacity(texture.bytes() as usize);
    let mut offsets = Vec::with_capacity(texture.levels.len());
    for level in &texture.levels {
        offsets.push(staging_bytes.len() as u64);
        staging_bytes.extend_from_slice(level);
    }
    let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
    let desc = ImageDesc::flat(texture.format, texture.width, texture.height, usage)
        .with_mip_levels(texture.levels.len() as u32);
    let image = Image::new(device, name, desc)?;
    let mut staging = Buffer::new(device, "texture staging", BufferDesc::upload(staging_bytes.len() as u64))?;
    staging.write(0, &staging_bytes)?;
    device.submit_and_wait("texture upload", |rec| {
        rec.transition(&image, Access::Nothing, Access::TransferWrite);
        // `mip_chain` halves each level down to 1×1, the extents the copy expects; block levels
        // are whole blocks (8 or 16 bytes each), so every offset is a multiple of a block.
        for (level, &offset) in offsets.iter().enumerate() {
            rec.copy_buffer_to_image_mip(&staging, offset, &image, level as u32);
        }
        rec.transition(&image, Access::TransferWrite, Access::FragmentShaderRead);
        Ok(())
    })?;
    Ok(image)
}

/// A 1×1 depth texture cleared to the far plane: bound as the shadow map when a scene (or the
/// shadow pass itself) has none, so every lookup reads "lit".
pub fn unshadowed_map(device: &Device, format: vk::Format) -> Result<Image> {
    let image = Image::new(device, "no shadow map", ImageDesc::depth_target(format, 1, 1))?;
    device.submit_and_wait("clear stand-in shadow map", |rec| {
        rec.transition(&image, Access::Nothing, Access::DepthAttachmentWrite);
        rec.begin_rendering(&RenderingDesc {
            extent: image.extent(),
            color: &[],
            depth: Some(DepthAttachment { view: image.view(), clear: Some(1.0) }),
        });
        rec.end_rendering();
        rec.transition(&image, Access::DepthAttachmentWrite, Access::FragmentShaderRead);
        Ok(())
    })?;
    Ok(image)
}

/// A 1×1 cube map of one colour on every face: what a `texture_cube` binding gets where no
/// cube target feeds it (its built-in default, such as `black`, is one colour).
pub fn solid_cube(device: &Device, name: &str, rgba: [f32; 4]) -> Result<Image> {
    let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::COLOR_ATTACHMENT;
    let image = Image::new(device, name, ImageDesc::cube(vk::Format::R8G8B8A8_UNORM, 1, usage))?;
    let faces = (0..6).map(|i| image.create_view(ViewDesc::layer(i))).collect::<Result<Vec<_>>>()?;
    device.submit_and_wait("clear a solid cube map", |rec| {
        rec.transition(&image, Access::Nothing, Access::ColorAttachmentWrite);
        for face in &faces {
            let color = [ColorAttachment { view: face.raw(), clear: Some(rgba) }];
            rec.begin_rendering(&RenderingDesc { extent: image.extent(), color: &color, depth: None });
            rec.end_rendering();
        }
        rec.transition(&image, Access::ColorAttachmentWrite, Access::FragmentShaderRead);
        Ok(())
    })?;
    drop(faces);
    Ok(image)
}

/// The tiled PCF rotation texture: rg = 0.5 + 0.5 · (cos, sin) of a hashed angle per texel.
pub fn rotation_pixels(size: u32) -> Pixels {
    let mut rgba = Vec::with_capacity((size * size * 4) as usize);
    for i in 0..size * size {
        let mut h = i.wrapping_mul(0x9e37_79b9) ^ 0x85eb_ca6b;
        h ^= h >> 15;
        h = h.wrapping_mul(0x2c1b_3c6d);
        h ^= h >> 12;
        let angle = (h as f32 / u32::MAX as f32) * std::f32::consts::TAU;
        let enc = |v: f32| ((0.5 + 0.5 * v) * 255.0).round() as u8;
        rgba.extend_from_slice(&[enc(angle.cos()), enc(angle.sin()), 0, 255]);
    }
    Pixels { width: size, height: size, rgba }
}

/// What the textures of a render hold and what encoding them cost: the render report's
/// texture lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TextureStats {
    /// The block formats the device allowed ([`BlockSupport`]'s text).
    pub compression: String,
    /// Per format, in the order first used.
    pub formats: Vec<FormatStats>,
    /// CPU milliseconds spent building mip chains and compressing them (cache hits cost none).
    pub encode_ms: f64,
    /// Block-compressed textures read from the disk cache instead of encoded.
    pub cache_hits: usize,
    /// The disk cache's folder, when there is one.
    pub cache_dir: Option<PathBuf>,
}

/// The textures of one format.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FormatStats {
    /// The Vulkan name (`BC1_RGB_SRGB_BLOCK`).
    pub format: String,
    pub block_compressed: bool,
    pub textures: usize,
    /// Bytes of their levels as uploaded.
    pub bytes: u64,
    /// What the same levels take as RGBA8 texels.
    pub rgba8_bytes: u64,
}

impl TextureStats {
    pub fn textures(&self) -> usize {
        self.formats.iter().map(|f| f.textures).sum()
    }

    pub fn block_compressed(&self) -> usize {
        self.formats.iter().filter(|f| f.block_compressed).map(|f| f.textures).sum()
    }

    /// Bytes of every texture's levels as uploaded.
    pub fn bytes(&self) -> u64 {
        self.formats.iter().map(|f| f.bytes).sum()
    }

    /// What they would take as RGBA8.
    pub fn rgba8_bytes(&self) -> u64 {
        self.formats.iter().map(|f| f.rgba8_bytes).sum()
    }

    fn add(&mut self, texture: &EncodedTexture) {
        let format = format!("{:?}", texture.format);
        let at = match self.formats.iter().position(|f| f.format == format) {
            Some(at) => at,
            None => {
                let block_compressed = texture.is_block_compressed();
                self.formats.push(FormatStats { format, block_compressed, textures: 0, bytes: 0, rgba8_bytes: 0 });
                self.formats.len() - 1
            }
        };
        let f = &mut self.formats[at];
        f.textures += 1;
        f.bytes += texture.bytes();
        f.rgba8_bytes += texture.rgba8_bytes();
    }
}

/// A texture file as read: its pixels and, for a file, its bytes (the disk cache's key).
struct Source {
    pixels: Pixels,
    file: Option<Vec<u8>>,
}

/// Textures loaded once per name and encoding, each in the format the rule gives on the
/// device ([`texture_format`]); block-compressed ones through the disk cache when there is
/// one.
pub struct TextureCache {
    images: Vec<Image>,
    by_name: HashMap<(String, TextureEncoding), usize>,
    sources: HashMap<String, Source>,
    support: BlockSupport,
    disk: Option<EncodedCache>,
    stats: TextureStats,
}

impl TextureCache {
    /// A cache for a device allowing `support`, keeping encoded textures in `disk` if given.
    pub fn new(support: BlockSupport, disk: Option<PathBuf>) -> Self {
        let stats =
            TextureStats { compression: support.to_string(), cache_dir: disk.clone(), ..TextureStats::default() };
        Self {
            images: Vec::new(),
            by_name: HashMap::new(),
            sources: HashMap::new(),
            support,
            disk: disk.map(EncodedCache::new),
            stats,
        }
    }

    /// The texture `name` (a built-in, a path the scene resolved, or a name tried against each
    /// folder of `search` in turn), taken only where it stays inside one of the search's roots
    /// (symbolic links and `..` resolved), as an index for [`TextureCache::image`]. `encoding`
    /// says what the pixels hold, given them (a built-in is data: never `Color`).
    pub fn load(
        &mut self,
        device: &Device,
        name: &str,
        encoding: &dyn Fn(&Pixels) -> TextureEncoding,
        search: &[(PathBuf, PathBuf)],
    ) -> Result<usize, AssetError> {
        if !self.sources.contains_key(name) {
            let source = read_source(name, search)?;
            self.sources.insert(name.to_owned(), source);
        }
        let source = &self.sources[name];
        // Built-ins are data whatever they are bound as: black is 0 and white 1 in any encoding.
        let encoding = match encoding(&source.pixels) {
            TextureEncoding::Color if source.file.is_none() => TextureEncoding::Linear,
            other => other,
        };
        let key = (name.to_owned(), encoding);
        if let Some(&i) = self.by_name.get(&key) {
            return Ok(i);
        }
        let format = texture_format(encoding, &source.pixels, &self.support);
        let (width, height) = (source.pixels.width, source.pixels.height);
        // Only block compression is slow enough to be worth a file.
        let disk = self.disk.as_ref().zip(source.file.as_deref()).filter(|_| block::BLOCK_FORMATS.contains(&format));
        let cache_key = disk.map(|(cache, file)| (cache, EncodedCache::key(file, encoding, format)));
        let cached = cache_key.as_ref().and_then(|(cache, key)| cache.get(key, format, width, height));
        let texture = match cached {
            Some(texture) => {
                self.stats.cache_hits += 1;
                texture
            }
            None => {
                let started = std::time::Instant::now();
                let texture = block::encode(&source.pixels, encoding, format);
                self.stats.encode_ms += started.elapsed().as_secs_f64() * 1e3;
                if let Some((cache, key)) = &cache_key {
                    // A cache that cannot be written costs the next render an encode, nothing more.
                    let _ = cache.put(key, &texture);
                }
                texture
            }
        };
        self.images.push(upload_encoded(device, name, &texture)?);
        self.stats.add(&texture);
        self.by_name.insert(key, self.images.len() - 1);
        Ok(self.images.len() - 1)
    }

    pub fn image(&self, index: usize) -> &Image {
        &self.images[index]
    }

    pub fn stats(&self) -> &TextureStats {
        &self.stats
    }
}

/// Reads the texture `name` (see [`TextureCache::load`]).
fn read_source(name: &str, search: &[(PathBuf, PathBuf)]) -> Result<Source, AssetError> {
    if let Some(texel) = builtin(name) {
        return Ok(Source { pixels: Pixels { width: 1, height: 1, rgba: texel.to_vec() }, file: None });
    }
    let path = Path::new(name);
    let fail = |reason: String| AssetError::Texture { path: path.to_owned(), reason };
    // The path as given (a lightmap the scene resolved), then the name in each folder.
    let mut candidates = vec![path.to_owned()];
    if path.is_relative() {
        candidates.extend(search.iter().map(|(dir, _)| dir.join(path)));
    }
    let inside = |p: &Path| search.iter().any(|(_, root)| downpour_dsl::files::inside_root(root, p).is_ok());
    let mut outside = false;
    let mut found = None;
    for candidate in candidates.into_iter().filter(|c| c.is_file()) {
        if inside(&candidate) {
            found = Some(candidate);
            break;
        }
        outside = true;
    }
    let found = match (found, outside) {
        (Some(found), _) => found,
        (None, true) => {
            return Err(fail(format!(
                "leaves the scene's root folder `{}` and the texture folders",
                search.first().map_or_else(String::new, |(_, root)| root.display().to_string())
            )));
        }
        (None, false) => {
            return Err(fail(format!(
                "not found (looked in {}); built-ins are black, white, gray and flat_normal",
                search.iter().map(|(d, _)| d.display().to_string()).collect::<Vec<_>>().join(", ")
            )))
        }
    };
    let bad = |reason: String| AssetError::Texture { path: found.clone(), reason };
    let file = downpour_dsl::files::read_regular(&found, MAX_PNG_BYTES).map_err(|e| bad(e.to_string()))?;
    Ok(Source { pixels: decode_png(&found, &file)?, file: Some(file) })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every mesh of the ToyShop corner, packed and unpacked as the vertex stage does, is
    /// within the stated bounds of its floats: positions within `size / 65535 / 2` a side (the
    /// road, the largest, within half a millimetre), uvs within `range / 65535 / 2`, normals
    /// and tangents within 1/1023 a component and 0.12° in angle, handedness kept.
    #[test]
    fn packed_vertices_stay_within_their_stated_error() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/toyshop/meshes");
        let mut largest = (0.0f32, String::new());
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let data = MeshData::load_obj(&path).unwrap();
            let packing = VertexPacking::of(&data);
            let bytes = packing.pack(&data);
            assert_eq!(bytes.len(), data.vertex_count() as usize * 20, "20 bytes a vertex");
            let back = packing.unpack(&bytes);
            let bound = packing.position_error() * (1.0 + 1e-3) + 1e-6;
            let uv_bound = |k: usize| packing.uv_size[k] / 65535.0 / 2.0 * (1.0 + 1e-3) + 1e-6;
            for (v, w) in
                data.vertices.chunks_exact(SURFACE_VERTEX_FLOATS).zip(back.chunks_exact(SURFACE_VERTEX_FLOATS))
            {
                for k in 0..3 {
                    assert!((v[k] - w[k]).abs() <= bound, "{}: position {k} off by {}", path.display(), v[k] - w[k]);
                }
                for k in 0..2 {
                    assert!((v[8 + k] - w[8 + k]).abs() <= uv_bound(k), "{}: uv off", path.display());
                    let uv0 = uv_bound(k) * packing.detail_scale + 1e-5;
                    assert!((v[6 + k] - w[6 + k]).abs() <= uv0, "{}: uv0 off", path.display());
                }
                for at in [3, 10] {
                    let (a, b) = (Vec3::new(v[at], v[at + 1], v[at + 2]), Vec3::new(w[at], w[at + 1], w[at + 2]));
                    for k in 0..3 {
                        assert!((a.0[k] - b.0[k]).abs() <= 1.0 / 1023.0 + 1e-6, "{}: unit vector off", path.display());
                    }
                    let angle = a.normalize_or(a).dot(b.normalize_or(b)).clamp(-1.0, 1.0).acos().to_degrees();
                    assert!(angle <= 0.12, "{}: unit vector {angle}° off", path.display());
                }
                assert_eq!(v[13].signum(), w[13], "handedness");
            }
            if packing.position_error() > largest.0 {
                largest = (packing.position_error(), path.display().to_string());
            }
        }
        assert!(largest.0 < 0.5e-3, "the largest position error is {} m, of {}", largest.0, largest.1);
    }

    #[test]
    fn rgbs_packs_into_10_10_10_2() {
        let word = u32::from_le_bytes(pack_rgbs(&[255, 0, 128, 255]).try_into().unwrap());
        assert_eq!(word & 1023, 1023);
        assert_eq!((word >> 10) & 1023, 0);
        assert_eq!((word >> 20) & 1023, 514);
        assert_eq!(word >> 30, 3);
    }

    #[test]
    fn face_normals_and_bounds_come_from_positions() {
        let tri = [
            (Vec3::new(0.0, 0.0, 0.0), None, [0.0, 0.0]),
            (Vec3::new(1.0, 0.0, 0.0), None, [1.0, 0.0]),
            (Vec3::new(0.0, 0.0, -1.0), None, [0.0, 1.0]),
        ];
        let mesh = MeshData::from_triangles(&[tri], 1.0);
        assert_eq!(mesh.vertex_count(), 3);
        assert_eq!(&mesh.vertices[3..6], &[0.0, 1.0, 0.0]);
        assert_eq!(mesh.bounds.1, Vec3::new(1.0, 0.0, 0.0));
    }
}
