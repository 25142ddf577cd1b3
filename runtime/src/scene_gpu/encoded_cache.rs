//! The disk cache of encoded textures: block compression of a 256² mip chain takes tens of
//! milliseconds, a scene has dozens of textures, and a shot list renders the scene again and
//! again, so a texture is encoded once and read back from here afterwards.
//!
//! Content-addressed like the shader cache (`downpour_dsl::cache`): the key is BLAKE3 of the
//! encoder's identity ([`ENCODER_ID`]: texpresso's version and parameters, the mip filters),
//! the encoding, the format and the PNG file's bytes, so any change that could change the
//! output misses. An entry is written atomically (`downpour_dsl::pack::write_atomic`: a
//! temporary file, then a rename) and carries a checksum of its body; reading checks the
//! checksum and that every level has exactly the bytes its extent and format take. An entry
//! that fails any check is a miss: the texture is encoded again and the entry rewritten, never
//! uploaded as it was. Failing to write an entry is not an error either: the next render
//! encodes again.
//!
//! An entry: `DPTEX001`, the 32-byte BLAKE3 of the body, then the body: the format (`i32`),
//! width, height and level count (`u32`), each level's length (`u32`), the levels' bytes; all
//! little-endian.

use std::path::{Path, PathBuf};

use crate::vulkan::vk;

use super::block::{level_bytes, EncodedTexture, ENCODER_ID};
use super::mips::{level_count, level_extent};
use super::TextureEncoding;

const ENTRY_MAGIC: &[u8; 8] = b"DPTEX001";
const HEADER: usize = ENTRY_MAGIC.len() + blake3::OUT_LEN;

/// A folder of encoded textures.
#[derive(Clone, Debug)]
pub struct EncodedCache {
    dir: PathBuf,
}

impl EncodedCache {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The key of the texture a PNG file (`file`, its bytes) becomes as `encoding` in `format`.
    pub fn key(file: &[u8], encoding: TextureEncoding, format: vk::Format) -> blake3::Hash {
        let mut h = blake3::Hasher::new();
        h.update(ENCODER_ID.as_bytes());
        h.update(&[0]);
        h.update(format!("{encoding:?}").as_bytes());
        h.update(&[0]);
        h.update(&format.as_raw().to_le_bytes());
        h.update(file);
        h.finalize()
    }

    fn path(&self, key: &blake3::Hash) -> PathBuf {
        let hex = key.to_hex();
        self.dir.join(&hex[..2]).join(format!("{}.tex", &hex[2..]))
    }

    /// The entry under `key`, if present, intact and a full chain of a `width`×`height`
    /// texture in `format`.
    pub fn get(&self, key: &blake3::Hash, format: vk::Format, width: u32, height: u32) -> Option<EncodedTexture> {
        let bytes = std::fs::read(self.path(key)).ok()?;
        decode_entry(&bytes).filter(|t| t.format == format && t.width == width && t.height == height)
    }

    /// Stores `texture` under `key`.
    pub fn put(&self, key: &blake3::Hash, texture: &EncodedTexture) -> std::io::Result<()> {
        downpour_dsl::pack::write_atomic(&self.path(key), &encode_entry(texture))
    }
}

fn encode_entry(t: &EncodedTexture) -> Vec<u8> {
    let mut body = Vec::with_capacity(16 + 4 * t.levels.len() + t.bytes() as usize);
    body.extend_from_slice(&t.format.as_raw().to_le_bytes());
    for word in [t.width, t.height, t.levels.len() as u32] {
        body.extend_from_slice(&word.to_le_bytes());
    }
    for level in &t.levels {
        body.extend_from_slice(&(level.len() as u32).to_le_bytes());
    }
    for level in &t.levels {
        body.extend_from_slice(level);
    }
    let mut entry = Vec::with_capacity(HEADER + body.len());
    entry.extend_from_slice(ENTRY_MAGIC);
    entry.extend_from_slice(blake3::hash(&body).as_bytes());
    entry.extend_from_slice(&body);
    entry
}

fn decode_entry(bytes: &[u8]) -> Option<EncodedTexture> {
    if bytes.len() < HEADER + 16 || &bytes[..ENTRY_MAGIC.len()] != ENTRY_MAGIC {
        return None;
    }
    let body = &bytes[HEADER..];
    if blake3::hash(body).as_bytes() != &bytes[ENTRY_MAGIC.len()..HEADER] {
        return None;
    }
    let word = |i: usize| body.get(4 * i..4 * i + 4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]));
    let format = vk::Format::from_raw(word(0)? as i32);
    let (width, height, count) = (word(1)?, word(2)?, word(3)?);
    if width == 0 || height == 0 || count != level_count(width, height) {
        return None;
    }
    let mut at = 4 * (4 + count as usize);
    let mut levels = Vec::with_capacity(count as usize);
    for level in 0..count {
        let len = word(4 + level as usize)? as usize;
        let (w, h) = level_extent(width, height, level);
        if len != level_bytes(format, w, h) {
            return None;
        }
        levels.push(body.get(at..at + len)?.to_vec());
        at += len;
    }
    (at == body.len()).then_some(EncodedTexture { format, width, height, levels })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene_gpu::{block, Pixels};

    #[test]
    fn damaged_entries_are_misses() {
        let dir = tempfile::tempdir().expect("temp dir");
        let cache = EncodedCache::new(dir.path());
        let rgba = (0..8 * 8).flat_map(|i| [i as u8 * 4, 0, 0, 255]).collect();
        let pixels = Pixels { width: 8, height: 8, rgba };
        let format = vk::Format::BC4_UNORM_BLOCK;
        let texture = block::encode(&pixels, TextureEncoding::Mask, format);
        let key = EncodedCache::key(b"png bytes", TextureEncoding::Mask, format);
        assert_ne!(key, EncodedCache::key(b"png bytes", TextureEncoding::Mask, vk::Format::BC1_RGB_SRGB_BLOCK));
        assert_eq!(cache.get(&key, format, 8, 8), None, "an empty cache misses");
        cache.put(&key, &texture).expect("write the entry");
        assert_eq!(cache.get(&key, format, 8, 8).as_ref(), Some(&texture));
        assert_eq!(cache.get(&key, format, 16, 8), None, "another extent misses");

        let path = cache.path(&key);
        let good = std::fs::read(&path).expect("read the entry");
        let mut flipped = good.clone();
        *flipped.last_mut().expect("a byte") ^= 0x40;
        for (what, bytes) in [("a flipped byte", &flipped[..]), ("a truncated entry", &good[..good.len() - 3])] {
            std::fs::write(&path, bytes).expect("damage the entry");
            assert_eq!(cache.get(&key, format, 8, 8), None, "{what} must miss");
        }
        // A body whose checksum is right but whose levels are the wrong size is a miss too.
        let mut short = texture.clone();
        short.levels[1].pop();
        std::fs::write(&path, encode_entry(&short)).expect("write the entry");
        assert_eq!(cache.get(&key, format, 8, 8), None, "a level of the wrong size must miss");
    }
}
