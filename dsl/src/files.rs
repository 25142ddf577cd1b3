//! Reading the files inputs name: regular files only, and no more bytes than a limit.
//!
//! A scene, material or pack path can name anything the file system holds: a named pipe
//! (whose `open` waits for a writer forever), a device such as `/dev/zero` (which never ends), a
//! directory. Every reader of an input file goes through [`read_regular`] (or [`open_regular`]
//! for a streamed one): the path must be a regular file, checked before it is opened (so a pipe
//! is never opened) and again on the open file, and at most `limit` bytes are read.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// The largest material, effect, scene or include source, bytes.
pub const MAX_SOURCE_BYTES: u64 = 16 << 20;

/// The largest pack, bytes (the library's is about 2 MiB).
pub const MAX_PACK_BYTES: u64 = 1 << 30;

/// The largest mesh file, bytes (an OBJ of about ten million triangles).
pub const MAX_MESH_BYTES: u64 = 1 << 30;

/// What a path is when it is not a regular file, for the message.
fn kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

fn not_regular(meta: &std::fs::Metadata) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, format!("it is {}, not a regular file", kind(meta)))
}

/// Opens `path` for reading if it is a regular file (symbolic links followed).
pub fn open_regular(path: &Path) -> io::Result<File> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(not_regular(&meta));
    }
    let file = File::open(path)?;
    // The path may have been swapped between the two looks: the open file decides.
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(not_regular(&meta));
    }
    Ok(file)
}

/// The bytes of the regular file at `path`, refused past `limit` bytes.
pub fn read_regular(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let file = open_regular(path)?;
    let size = file.metadata()?.len();
    if size > limit {
        return Err(too_large(size, limit));
    }
    let mut bytes = Vec::with_capacity(size as usize);
    // The file may grow while it is read: never past the limit.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64, limit));
    }
    Ok(bytes)
}

fn too_large(size: u64, limit: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("it is {size} bytes, more than the limit of {limit} bytes ({} MiB)", limit >> 20),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_read_and_everything_else_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.txt");
        std::fs::write(&file, b"hello").unwrap();
        assert_eq!(read_regular(&file, 5).unwrap(), b"hello");
        let err = read_regular(&file, 4).unwrap_err().to_string();
        assert!(err.contains("5 bytes, more than the limit of 4 bytes"), "{err}");
        let err = read_regular(dir.path(), 100).unwrap_err().to_string();
        assert!(err.contains("it is a directory, not a regular file"), "{err}");
        let err = read_regular(Path::new("/dev/zero"), 100).unwrap_err().to_string();
        assert!(err.contains("it is a device, not a regular file"), "{err}");
        let fifo = dir.path().join("pipe");
        if std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            // Never opened, so this returns at once instead of waiting for a writer.
            let err = read_regular(&fifo, 100).unwrap_err().to_string();
            assert!(err.contains("it is a named pipe (FIFO), not a regular file"), "{err}");
        }
    }
}

/// Whether `path` stays inside `root` once resolved: both canonicalised (symbolic links
/// followed, `..` resolved) where they exist; for a path that does not exist yet, its deepest
/// existing ancestor is canonicalised and the rest taken lexically. `Err` holds the resolved
/// path that leaves the root; `Ok` the resolved path inside it.
pub fn inside_root(root: &Path, path: &Path) -> Result<std::path::PathBuf, std::path::PathBuf> {
    let root = root.canonicalize().unwrap_or_else(|_| lexical(root));
    let resolved = resolve(path);
    if resolved.starts_with(&root) {
        Ok(resolved)
    } else {
        Err(resolved)
    }
}

/// `path` canonicalised as far as it exists, the rest normalised lexically.
fn resolve(path: &Path) -> std::path::PathBuf {
    if let Ok(real) = path.canonicalize() {
        return real;
    }
    let mut existing = path.to_path_buf();
    let mut rest = Vec::new();
    while !existing.exists() {
        match (existing.file_name().map(|n| n.to_owned()), existing.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name);
                existing = parent.to_path_buf();
            }
            _ => return lexical(path),
        }
    }
    let mut out = existing.canonicalize().unwrap_or_else(|_| lexical(&existing));
    for name in rest.into_iter().rev() {
        out.push(name);
    }
    lexical(&out)
}

/// `path` with `.` dropped and `..` applied to the names before it, without the file system
/// (`.` for a path that comes to nothing).
pub fn lexical(path: &Path) -> std::path::PathBuf {
    use std::path::Component;
    let mut out = std::path::PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

#[cfg(test)]
mod root_tests {
    use super::*;

    #[test]
    fn paths_stay_inside_their_root_links_and_dotdot_included() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("scene");
        std::fs::create_dir_all(root.join("meshes")).unwrap();
        std::fs::write(root.join("meshes/a.obj"), b"").unwrap();
        std::fs::write(dir.path().join("outside.obj"), b"").unwrap();
        assert!(inside_root(&root, &root.join("meshes/a.obj")).is_ok());
        assert!(inside_root(&root, &root.join("meshes/../meshes/a.obj")).is_ok());
        assert!(inside_root(&root, &root.join("missing/b.obj")).is_ok(), "a missing file inside is inside");
        assert!(inside_root(&root, &root.join("../outside.obj")).is_err());
        assert!(inside_root(&root, &root.join("../../../etc/passwd")).is_err());
        assert!(inside_root(&root, &root.join("missing/../../outside.obj")).is_err());
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(dir.path().join("outside.obj"), root.join("meshes/link.obj")).unwrap();
            let err = inside_root(&root, &root.join("meshes/link.obj")).unwrap_err();
            assert!(err.ends_with("outside.obj"), "{}", err.display());
        }
    }
}
