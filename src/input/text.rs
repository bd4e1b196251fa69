//! Reading text input safely: regular files only, a size limit, UTF-8 with an optional byte
//! order mark, any line ending, and short printable excerpts of bad content for messages.

use std::io::Read;
use std::path::Path;

/// Most characters of file content an error message quotes: enough to recognise a token,
/// short enough that a binary file or a runaway token cannot flood the terminal.
pub const EXCERPT_CHARS: usize = 40;

/// The UTF-8 byte order mark some editors (and exporters on Windows) put at the start.
const BOM: char = '\u{feff}';

/// Why a text file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Opening or reading failed.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// The path is a folder, a named pipe, a device or a socket: reading it could block
    /// forever (a pipe without writer) or never end (`/dev/zero`).
    #[error("is {kind}, not a regular file; give the path of a file")]
    NotAFile {
        /// What it is instead, e.g. "a named pipe (FIFO)".
        kind: &'static str,
    },
    /// The file is larger than the limit for its kind.
    #[error("is {size} bytes, more than the limit of {limit} bytes for {what}; {advice}")]
    TooLarge {
        /// Size in bytes (at least, for a file that grew while being read).
        size: u64,
        /// The limit in bytes.
        limit: u64,
        /// Which limit, e.g. "a mesh file".
        what: &'static str,
        /// What to do about it.
        advice: &'static str,
    },
    /// The bytes are not UTF-8 text.
    #[error("line {line}: not UTF-8 text (byte {byte:#04x}); is this a binary file?")]
    NotUtf8 {
        /// 1-based line of the first invalid byte.
        line: usize,
        /// The first invalid byte.
        byte: u8,
    },
}

/// What a path is when it is not a regular file, without opening it (opening a named pipe
/// blocks until something writes to it).
fn special_kind(meta: &std::fs::Metadata) -> &'static str {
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
    if t.is_dir() { "a folder" } else { "not a file" }
}

/// Reads a regular file of at most `limit` bytes as text (see [`decode`]). `what` and
/// `advice` go into the message when the file is too large.
pub fn read_text_file(
    path: &Path,
    limit: u64,
    what: &'static str,
    advice: &'static str,
) -> Result<String, ReadError> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile {
            kind: special_kind(&meta),
        });
    }
    let too_large = |size| ReadError::TooLarge {
        size,
        limit,
        what,
        advice,
    };
    if meta.len() > limit {
        return Err(too_large(meta.len()));
    }
    let file = std::fs::File::open(path)?;
    // The file may have been swapped or grown since the check: never read past the limit.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    decode(bytes)
}

/// UTF-8 text from bytes, without a leading byte order mark.
pub fn decode(bytes: Vec<u8>) -> Result<String, ReadError> {
    match String::from_utf8(bytes) {
        Ok(mut s) => {
            if s.starts_with(BOM) {
                s.drain(..BOM.len_utf8());
            }
            Ok(s)
        }
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bytes = e.as_bytes();
            Err(ReadError::NotUtf8 {
                line: line_of(&bytes[..at]),
                byte: bytes[at],
            })
        }
    }
}

/// 1-based line of the end of `before` with `\n`, `\r\n` and a lone `\r` all ending a line.
fn line_of(before: &[u8]) -> usize {
    let lf = before.iter().filter(|&&b| b == b'\n').count();
    let lone_cr = before
        .iter()
        .enumerate()
        .filter(|&(i, &b)| b == b'\r' && before.get(i + 1) != Some(&b'\n'))
        .count();
    lf + lone_cr + 1
}

/// `text` without a leading byte order mark.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix(BOM).unwrap_or(text)
}

/// The lines of `text`, each ended by `\n`, `\r\n` or a lone `\r` (old Mac files), without
/// their endings. Unlike [`str::lines`], a file with `\r` endings is not one long line.
pub fn lines(text: &str) -> impl Iterator<Item = &str> {
    let mut rest = Some(text);
    std::iter::from_fn(move || {
        let r = rest?;
        match r.find(['\n', '\r']) {
            Some(i) => {
                let end = if r[i..].starts_with("\r\n") {
                    i + 2
                } else {
                    i + 1
                };
                rest = Some(&r[end..]).filter(|s| !s.is_empty());
                Some(&r[..i])
            }
            None => {
                rest = None;
                (!r.is_empty()).then_some(r)
            }
        }
    })
}

/// A short printable rendering of file content for a message: control and other invisible
/// characters escaped, at most [`EXCERPT_CHARS`] characters, `…` when cut.
pub fn excerpt(s: &str) -> String {
    let mut out = String::new();
    let mut n = 0;
    for c in s.chars() {
        let piece: String = if c.is_control() || c == BOM || c == '\u{fffd}' {
            c.escape_unicode().collect()
        } else {
            c.to_string()
        };
        let len = piece.chars().count();
        if n + len > EXCERPT_CHARS {
            out.push('…');
            return out;
        }
        out.push_str(&piece);
        n += len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_end_at_lf_crlf_and_lone_cr() {
        let l: Vec<&str> = lines("a\nb\r\nc\rd").collect();
        assert_eq!(l, ["a", "b", "c", "d"]);
        let l: Vec<&str> = lines("a\r\r\nb\n").collect();
        assert_eq!(l, ["a", "", "b"]);
        assert_eq!(lines("").count(), 0);
        assert_eq!(lines("\n").collect::<Vec<_>>(), [""]);
    }

    #[test]
    fn excerpts_are_short_and_printable() {
        assert_eq!(excerpt("vx"), "vx");
        let long = "x".repeat(1000);
        let e = excerpt(&long);
        assert_eq!(e.chars().count(), EXCERPT_CHARS + 1);
        assert!(e.ends_with('…'));
        let e = excerpt("a\u{0}\u{7}b");
        assert!(!e.chars().any(char::is_control), "{e}");
        assert!(e.starts_with('a') && e.ends_with('b'), "{e}");
    }

    #[test]
    fn decode_strips_bom_and_locates_bad_bytes() {
        assert_eq!(decode(b"\xef\xbb\xbfOFF".to_vec()).unwrap(), "OFF");
        let e = decode(b"v 0 0 0\rv 1 \xff 0\n".to_vec()).unwrap_err();
        assert!(
            matches!(
                e,
                ReadError::NotUtf8 {
                    line: 2,
                    byte: 0xff
                }
            ),
            "{e:?}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn special_files_are_refused_without_reading() {
        let e = read_text_file(Path::new("/dev/zero"), 1 << 20, "a test", "").unwrap_err();
        assert!(matches!(e, ReadError::NotAFile { kind: "a device" }), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_text_file(dir.path(), 1 << 20, "a test", "").unwrap_err();
        assert!(matches!(e, ReadError::NotAFile { kind: "a folder" }), "{e}");
        let f = dir.path().join("big.obj");
        std::fs::write(&f, "v 0 0 0\n".repeat(100)).unwrap();
        let e = read_text_file(&f, 100, "a test", "split it").unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { size: 800, .. }), "{e}");
        assert_eq!(read_text_file(&f, 800, "a test", "").unwrap().len(), 800);
    }
}
