//! The children's log files: each child's stdout and stderr go to
//! `logs/<name>.log` (appended, so that restarts share one file). The supervisor
//! finds a child's ready line there, rotates a log that grew too big, and quotes
//! its end in errors.

use std::fs::{File, OpenOptions};
use std::io::{self, Read as _, Seek as _, SeekFrom, Write as _};
use std::path::Path;

use super::status::unix_ms;
use crate::child::ReadyWhen;

/// A process log is rotated (copied to `<name>.log.1`, then truncated) past this size.
pub const LOG_MAX_BYTES: u64 = 16 << 20;
/// Lines of a process's log quoted in an error about it.
pub const LOG_TAIL_LINES: usize = 12;
/// Most bytes read from a log per look; the rest comes on the next one.
const SCAN_CHUNK_BYTES: u64 = 1 << 20;
/// Longest unfinished line kept between looks.
const PARTIAL_LINE_MAX_BYTES: usize = 64 * 1024;

/// Where the ready scan of one log continues, and the line begun there but not ended.
#[derive(Debug, Default)]
pub(super) struct LogScan {
    offset: u64,
    partial: String,
}

impl LogScan {
    /// Scans from `offset` on (where the latest start of the child begins).
    pub(super) fn start_at(&mut self, offset: u64) {
        self.offset = offset;
        self.partial.clear();
    }

    /// Reads what the child wrote since the last look; whether a whole line of it
    /// is the ready line.
    pub(super) fn found(&mut self, log: &Path, ready: &ReadyWhen) -> bool {
        let Ok(mut file) = File::open(log) else { return false };
        let Ok(len) = file.metadata().map(|m| m.len()) else { return false };
        if len < self.offset {
            self.start_at(0); // rotated
        }
        if file.seek(SeekFrom::Start(self.offset)).is_err() {
            return false;
        }
        let mut fresh = Vec::new();
        let Ok(read) = (&mut file).take(SCAN_CHUNK_BYTES).read_to_end(&mut fresh) else { return false };
        self.offset += read as u64;
        self.partial.push_str(&String::from_utf8_lossy(&fresh));
        let Some(end) = self.partial.rfind('\n') else {
            if self.partial.len() > PARTIAL_LINE_MAX_BYTES {
                self.partial.clear();
            }
            return false;
        };
        let found = self.partial[..end].lines().any(|line| ready.matches(line.trim_end_matches('\r')));
        self.partial.drain(..=end);
        found
    }
}

/// Opens `log` for appending and writes the header of start number `start`.
pub(super) fn open_log(log: &Path, start: u32, name: &str, argv: &[String]) -> io::Result<File> {
    let mut file = OpenOptions::new().create(true).append(true).open(log)?;
    writeln!(
        file,
        "==> spoac supervisor: start #{start} of {name} at unix {} ms: spoac {}",
        unix_ms(),
        argv.join(" ")
    )?;
    Ok(file)
}

/// Copies `log` to `<log>.1` and empties it when it is over [`LOG_MAX_BYTES`];
/// whether it did. The child keeps writing (`O_APPEND`) into the emptied file.
pub(super) fn rotate_if_big(log: &Path) -> bool {
    let Ok(meta) = std::fs::metadata(log) else { return false };
    if meta.len() <= LOG_MAX_BYTES {
        return false;
    }
    let mut rotated = log.to_path_buf().into_os_string();
    rotated.push(".1");
    if std::fs::copy(log, &rotated).is_err() {
        return false;
    }
    if let Ok(file) = OpenOptions::new().write(true).open(log) {
        let _ = file.set_len(0);
    }
    true
}

/// The last `lines` lines of a log file (empty when it cannot be read).
pub fn log_tail(path: &Path, lines: usize) -> String {
    let Ok(mut file) = File::open(path) else { return String::new() };
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    let start = len.saturating_sub(64 * 1024);
    let mut text = Vec::new();
    if file.seek(SeekFrom::Start(start)).is_err() || file.read_to_end(&mut text).is_err() {
        return String::new();
    }
    let text = String::from_utf8_lossy(&text);
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ready_line_is_found_across_looks_and_only_as_a_whole_line() {
        let dir = std::env::temp_dir().join(format!("spoac-logscan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("ltm.log");
        let ready = ReadyWhen::role("ltm");
        let mut scan = LogScan::default();
        std::fs::write(&log, "==> start\nltm read").unwrap();
        assert!(!scan.found(&log, &ready));
        std::fs::write(&log, "==> start\nltm ready: group g\n").unwrap();
        assert!(scan.found(&log, &ready), "the line's end came with the next look");
        std::fs::write(&log, "==> start\nltm ready: group g\nltm readying\n").unwrap();
        assert!(!scan.found(&log, &ready), "a look reads only what is new");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
