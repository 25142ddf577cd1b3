//! Content-addressed cache of compiled SPIR-V. The key is BLAKE3 of the compiler identity, the
//! stage, the generated source and the text of every include module it reaches, so any change
//! that could change the output misses the cache. Entries are written atomically and carry a
//! checksum; an entry that fails its check is treated as a miss and rebuilt.

use std::fs;
use std::path::{Path, PathBuf};

use crate::codegen::Included;
use crate::compile::COMPILER_ID;
use crate::material::Stage;
use crate::pack::write_atomic;

const ENTRY_MAGIC: &[u8; 8] = b"DPSPV001";
const SPIRV_MAGIC: u32 = 0x0723_0203;

/// The cache key of one generated stage: its body and the (pruned) text of every module it
/// includes.
pub fn cache_key(stage: Stage, source: &str, includes: &[Included]) -> blake3::Hash {
    let mut h = blake3::Hasher::new();
    h.update(COMPILER_ID.as_bytes());
    h.update(&[0]);
    h.update(stage.name().as_bytes());
    h.update(&[0]);
    h.update(source.as_bytes());
    for inc in includes {
        h.update(&[0]);
        h.update(inc.name.as_bytes());
        h.update(&[0]);
        h.update(inc.text.as_bytes());
    }
    h.finalize()
}

/// A cache folder.
#[derive(Debug, Clone)]
pub struct Cache {
    dir: PathBuf,
}

impl Cache {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &blake3::Hash) -> PathBuf {
        let hex = key.to_hex();
        self.dir.join(&hex[..2]).join(format!("{}.spv", &hex[2..]))
    }

    /// The cached module, if present and intact.
    pub fn get(&self, key: &blake3::Hash) -> Option<Vec<u32>> {
        let bytes = fs::read(self.path(key)).ok()?;
        decode_entry(&bytes)
    }

    /// Store a module. Failing to write the cache is not a build error: the next build
    /// recompiles.
    pub fn put(&self, key: &blake3::Hash, words: &[u32]) -> std::io::Result<()> {
        let mut bytes = Vec::with_capacity(40 + words.len() * 4);
        bytes.extend_from_slice(ENTRY_MAGIC);
        let body: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        bytes.extend_from_slice(blake3::hash(&body).as_bytes());
        bytes.extend_from_slice(&body);
        write_atomic(&self.path(key), &bytes)
    }
}

fn decode_entry(bytes: &[u8]) -> Option<Vec<u32>> {
    if bytes.len() < 40 + 20 || &bytes[..8] != ENTRY_MAGIC || (bytes.len() - 40) % 4 != 0 {
        return None;
    }
    let body = &bytes[40..];
    if blake3::hash(body).as_bytes() != &bytes[8..40] {
        return None;
    }
    let words: Vec<u32> = body.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    (words.first() == Some(&SPIRV_MAGIC)).then_some(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrupt_entries_are_misses() {
        let dir = tempfile::tempdir().unwrap();
        let cache = Cache::new(dir.path());
        let key = blake3::hash(b"k");
        let words = vec![SPIRV_MAGIC, 0x0001_0500, 0, 10, 0];
        cache.put(&key, &words).unwrap();
        assert_eq!(cache.get(&key), Some(words));
        let path = cache.path(&key);
        let mut bytes = fs::read(&path).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 0xff;
        fs::write(&path, &bytes).unwrap();
        assert_eq!(cache.get(&key), None, "a flipped byte must fail the checksum");
        fs::write(&path, &bytes[..20]).unwrap();
        assert_eq!(cache.get(&key), None, "a truncated entry is a miss");
    }
}
