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
