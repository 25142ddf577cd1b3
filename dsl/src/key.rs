//! The permutation key: the one name by which the compiler files a permutation in a pack and
//! the runtime asks for it. This module is its only home; both crates call [`PermutationKey::new`].
//!
//! A key is derived from a canonical text, never from in-memory order or hashing state:
//!
//! ```text
//! canonical = material "/" pass ( "/" axis "=" value )*
//! ```
//!
//! * `material` is the material's name, `pass` the pass name (`main`, `depth`, ...).
//! * The axes appear in the order the material declares them under `[features]`, each with
//!   the value this permutation takes (`true`/`false` for switches, the enum value's name).
//! * The key is the first 8 bytes of BLAKE3 of the canonical text, read little-endian, shown as
//!   16 lower-case hex digits.
//!
//! | bits  | meaning                                   |
//! |-------|-------------------------------------------|
//! | 0..64 | BLAKE3(canonical)[0..8], little-endian    |
//!
//! The same material, pass and axis values give the same key on every run and machine. Adding
//! an axis to a material changes the keys of all its permutations (the canonical text grows),
//! which is what a pack built before the change should see: it no longer holds those shaders.

use std::fmt;

use serde::{Deserialize, Serialize};

/// A stable 64-bit permutation key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PermutationKey(pub u64);

impl PermutationKey {
    /// The key of `material` in `pass` with the given `(axis, value)` pairs, which must be in the
    /// material's declaration order.
    pub fn new<'a>(material: &str, pass: &str, axes: impl IntoIterator<Item = (&'a str, &'a str)>) -> Self {
        Self::from_canonical(&canonical(material, pass, axes))
    }

    pub fn from_canonical(canonical: &str) -> Self {
        let hash = blake3::hash(canonical.as_bytes());
        let mut first = [0u8; 8];
        first.copy_from_slice(&hash.as_bytes()[..8]);
        PermutationKey(u64::from_le_bytes(first))
    }

    pub fn parse_hex(s: &str) -> Option<Self> {
        (s.len() == 16).then(|| u64::from_str_radix(s, 16).ok().map(PermutationKey)).flatten()
    }
}

/// The canonical text a key is hashed from (see the module docs).
pub fn canonical<'a>(material: &str, pass: &str, axes: impl IntoIterator<Item = (&'a str, &'a str)>) -> String {
    let mut s = format!("{material}/{pass}");
    for (axis, value) in axes {
        s.push('/');
        s.push_str(axis);
        s.push('=');
        s.push_str(value);
    }
    s
}

impl fmt::Display for PermutationKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

impl Serialize for PermutationKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for PermutationKey {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        PermutationKey::parse_hex(&s).ok_or_else(|| serde::de::Error::custom(format!("bad permutation key `{s}`")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_is_stable_across_runs() {
        // Pinned value: a change here breaks every pack in the field, so it must be deliberate.
        let key = PermutationKey::new("wet_pavement", "main", [("shadows", "pcf_rotated"), ("fog", "true")]);
        assert_eq!(
            canonical("wet_pavement", "main", [("shadows", "pcf_rotated"), ("fog", "true")]),
            "wet_pavement/main/shadows=pcf_rotated/fog=true"
        );
        assert_eq!(key, PermutationKey::from_canonical("wet_pavement/main/shadows=pcf_rotated/fog=true"));
        assert_eq!(PermutationKey::parse_hex(&key.to_string()), Some(key));
        assert_eq!(key.to_string(), "6e3a1319d4c9d279");
    }

    #[test]
    fn keys_differ_by_pass_and_value() {
        let a = PermutationKey::new("m", "main", [("fog", "true")]);
        let b = PermutationKey::new("m", "depth", [("fog", "true")]);
        let c = PermutationKey::new("m", "main", [("fog", "false")]);
        assert_ne!(a, b);
        assert_ne!(a, c);
    }
}
