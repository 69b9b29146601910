//! The ready line: one line on standard output by which every role process tells
//! whoever launched it that it serves — `ltm ready: group g1, library …`. The
//! supervisor, `spoac run`, the benchmarks and the soak wait for it through
//! [`is_ready_line`]; roles print it only through [`announce`], so the two sides
//! cannot drift.
//!
//! ```
//! use spoac_ipc_schema::ready::{is_ready_line, ready_line};
//!
//! let line = ready_line("ltm", "group g1, library memory/library (13 OACs, 1 scenario(s))");
//! assert_eq!(line, "ltm ready: group g1, library memory/library (13 OACs, 1 scenario(s))");
//! assert!(is_ready_line(&line, "ltm"));
//! assert!(!is_ready_line(&line, "sim"));
//! assert!(!is_ready_line("ltm readying", "ltm"));
//! ```

use std::io::Write as _;

/// The words after the role's name.
pub const READY: &str = " ready";

/// The ready line of `role` with `detail` (group and what it serves).
pub fn ready_line(role: &str, detail: &str) -> String {
    format!("{role}{READY}: {detail}")
}

/// The text a launcher waits for by default: `"<role> ready"`.
pub fn ready_prefix(role: &str) -> String {
    format!("{role}{READY}")
}

/// Whether `line` is `role`'s ready line (`<role> ready` alone or followed by `:`).
pub fn is_ready_line(line: &str, role: &str) -> bool {
    line.strip_prefix(role)
        .and_then(|rest| rest.strip_prefix(READY))
        .is_some_and(|rest| rest.is_empty() || rest.starts_with(':'))
}

/// Prints `role`'s ready line on standard output and flushes it, so that a
/// launcher reading through a pipe sees it at once.
pub fn announce(role: &str, detail: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", ready_line(role, detail))?;
    out.flush()
}
