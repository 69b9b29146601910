//! The line that says a child serves.

use std::fmt;

use spoac_ipc_schema::ready::{is_ready_line, ready_prefix};

/// The stdout line that says a child serves.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadyWhen {
    /// The role's ready line, `<role> ready` alone or followed by `:` (see
    /// [`spoac_ipc_schema::ready::is_ready_line`]).
    RoleLine(String),
    /// Any line containing this text (a launch file's own `ready`).
    Contains(String),
}

impl ReadyWhen {
    /// `role`'s ready line.
    pub fn role(role: &str) -> ReadyWhen {
        ReadyWhen::RoleLine(role.to_owned())
    }

    /// A launch file's `ready = "…"` of a process of `role`: the role's own ready
    /// line when the text is exactly its prefix (`ltm ready`), else any line
    /// containing the text.
    pub fn launch_text(role: &str, text: &str) -> ReadyWhen {
        if text == ready_prefix(role) { ReadyWhen::role(role) } else { ReadyWhen::Contains(text.to_owned()) }
    }

    /// Whether `line` (without its newline) is the ready line.
    pub fn matches(&self, line: &str) -> bool {
        match self {
            ReadyWhen::RoleLine(role) => is_ready_line(line, role),
            ReadyWhen::Contains(text) => line.contains(text.as_str()),
        }
    }

    /// What is waited for, in words: `ltm ready`.
    pub fn text(&self) -> String {
        match self {
            ReadyWhen::RoleLine(role) => ready_prefix(role),
            ReadyWhen::Contains(text) => text.clone(),
        }
    }
}

impl fmt::Display for ReadyWhen {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text())
    }
}
