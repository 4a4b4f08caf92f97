//! Output files, written whole or not at all (issue 19, "Lost work").
//!
//! - [`check_writable`] runs before any work: it makes (and removes) a temporary file in the
//!   output's directory, so a missing or read-only directory fails at once, not after the
//!   render.
//! - [`write_atomic`] writes bytes encoded in memory to a temporary file in the same
//!   directory, flushes and fsyncs it, and renames it over the output (then fsyncs the
//!   directory). A reader (or a `--progressive` viewer) sees the old file or the new one,
//!   never a truncated one, and a process killed mid-write leaves the old file in place.
//!   Every write error is reported (a full disk, `/dev/full`): nothing is left in a buffer
//!   that is dropped unflushed.
//!
//! A symbolic link is followed (the file it names is replaced, the link stays). An output
//! that exists and is a character device (`/dev/null`, `/dev/full`, a terminal) cannot be
//! renamed over: it is written directly, and its write errors are reported all the same. A
//! directory, a FIFO, a socket or a read-only file is refused.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// `path` with symbolic links followed (up to 40, as Linux's ELOOP limit), so that the
/// rename replaces the file a link names rather than the link.
fn resolve(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

/// What exists at `p` (links followed): None, or the kind to refuse or write directly.
enum Existing {
    Nothing,
    File,
    Device,
}

fn existing(p: &Path) -> io::Result<Existing> {
    let m = match fs::metadata(p) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Existing::Nothing),
        Err(e) => return Err(e),
    };
    let ft = m.file_type();
    if ft.is_file() {
        if m.permissions().readonly() {
            return Err(io::Error::new(
                io::ErrorKind::PermissionDenied,
                "the file is read-only",
            ));
        }
        return Ok(Existing::File);
    }
    if ft.is_dir() {
        return Err(io::Error::other("is a directory"));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_char_device() {
            return Ok(Existing::Device);
        }
        if ft.is_fifo() {
            return Err(io::Error::other("is a FIFO, not a regular file"));
        }
    }
    Err(io::Error::other("is not a regular file"))
}

/// The directory a new file at `p` goes into ("." for a bare file name).
fn dir_of(p: &Path) -> &Path {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// A temporary file beside `target`, named after it (`.NAME.XXXXXX.tmp`), created with mode
/// 0666 less the umask, as `File::create` would.
fn temporary(target: &Path) -> io::Result<tempfile::NamedTempFile> {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(fs::Permissions::from_mode(0o666));
    }
    let dir = dir_of(target);
    b.tempfile_in(dir).map_err(|e| {
        if !dir.is_dir() {
            return io::Error::new(
                io::ErrorKind::NotFound,
                format!("directory {} does not exist", dir.display()),
            );
        }
        // tempfile appends the temporary's own path, which the user never named.
        let text = e.to_string();
        let cause = text.split(" at path ").next().unwrap_or(&text).to_string();
        io::Error::new(e.kind(), cause)
    })
}

/// Can `path` be written? Creates and removes a temporary file in its directory (or opens an
/// existing character device for writing).
pub fn check_writable_io(path: &Path) -> io::Result<()> {
    let target = resolve(path)?;
    match existing(&target)? {
        Existing::Device => OpenOptions::new().write(true).open(&target).map(drop),
        Existing::Nothing | Existing::File => temporary(&target).map(drop),
    }
}

/// Write `bytes` to `path` atomically (see the module's description).
pub fn write_atomic_io(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let target = resolve(path)?;
    if let Existing::Device = existing(&target)? {
        let mut f = OpenOptions::new().write(true).open(&target)?;
        f.write_all(bytes)?;
        return f.flush();
    }
    let mut tmp = temporary(&target)?;
    tmp.write_all(bytes)?;
    tmp.flush()?;
    tmp.as_file().sync_all()?;
    tmp.persist(&target).map_err(|e| e.error)?;
    // The rename itself is durable once the directory is synced (not every file system
    // supports that: a failure here changes nothing for readers).
    if let Ok(d) = File::open(dir_of(&target)) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// [`check_writable_io`] with luch's message: `PATH: cannot write WHAT: cause`.
pub fn check_writable(path: &Path, what: &str) -> crate::Result<()> {
    check_writable_io(path).map_err(|e| fail(path, what, &e))
}

/// [`write_atomic_io`] with luch's message: `PATH: cannot write WHAT: cause`.
pub fn write_atomic(path: &Path, what: &str, bytes: &[u8]) -> crate::Result<()> {
    write_atomic_io(path, bytes).map_err(|e| fail(path, what, &e))
}

fn fail(path: &Path, what: &str, e: &io::Error) -> crate::Error {
    crate::Error::new(format!("{}: cannot write {what}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("luch-output-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// The directory's entries (names), sorted.
    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn replaces_whole_and_leaves_no_temporary() {
        let d = scratch("replace");
        let p = d.join("a.bin");
        write_atomic_io(&p, b"first").unwrap();
        write_atomic_io(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert_eq!(entries(&d), ["a.bin"]);
        check_writable_io(&p).unwrap();
        assert_eq!(entries(&d), ["a.bin"]);
    }

    #[test]
    fn follows_a_link_and_keeps_it() {
        let d = scratch("link");
        let real = d.join("real.png");
        fs::write(&real, b"old").unwrap();
        let link = d.join("link.png");
        std::os::unix::fs::symlink("real.png", &link).unwrap();
        write_atomic_io(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");
    }

    #[test]
    fn refuses_missing_directories_directories_and_fifos() {
        let d = scratch("refuse");
        let missing = d.join("nodir").join("x.png");
        assert_eq!(
            check_writable_io(&missing).unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        assert!(write_atomic_io(&missing, b"x").is_err());
        let e = check_writable(&d, "image").unwrap_err().to_string();
        assert!(e.ends_with("cannot write image: is a directory"), "{e}");
        let fifo = d.join("fifo.png");
        let ok = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            let e = check_writable_io(&fifo).unwrap_err().to_string();
            assert!(e.contains("FIFO"), "{e}");
        }
    }

    #[test]
    fn a_full_device_is_an_error() {
        // /dev/full accepts the open and fails every write with ENOSPC.
        if Path::new("/dev/full").exists() {
            check_writable_io(Path::new("/dev/full")).unwrap();
            let e = write_atomic_io(Path::new("/dev/full"), &[0u8; 100]).unwrap_err();
            assert_eq!(e.raw_os_error(), Some(28), "{e}"); // ENOSPC
        }
    }
}
