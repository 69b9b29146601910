//! What loading a library found wrong: one [`Problem`] per mistake, each with the
//! file, line and column, collected into a [`Report`] so that a library author sees
//! every mistake at once rather than one per run.

use core::fmt;
use std::path::{Path, PathBuf};

use super::json::Pos;

/// What kind of document a file holds, by the folder it is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DocKind {
    /// `oacs/*.json`.
    Oac,
    /// `scenarios/*.json`.
    Scenario,
}

impl DocKind {
    /// "OAC" or "scenario".
    pub const fn as_str(self) -> &'static str {
        match self {
            DocKind::Oac => "OAC",
            DocKind::Scenario => "scenario",
        }
    }
}

impl fmt::Display for DocKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One thing wrong with one document. The document it is in is not loaded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ProblemKind {
    /// The file could not be read.
    #[error("cannot read the file: {message}")]
    Io {
        /// The operating system's error.
        message: String,
    },
    /// The file is not valid JSON.
    #[error("invalid JSON: {message}")]
    BadJson {
        /// What the JSON reader expected.
        message: String,
    },
    /// A key that the document format does not have (a typo, usually).
    #[error("unknown key {key:?} in {context}; expected one of: {expected}")]
    UnknownKey {
        /// The key as written.
        key: String,
        /// Where it is ("OAC document", "match rule 2", …).
        context: String,
        /// The keys allowed there, comma-separated.
        expected: String,
    },
    /// The same key twice in one JSON object.
    #[error("duplicate key {key:?} (first at line {first_line})")]
    DuplicateKey {
        /// The key.
        key: String,
        /// Line of its first occurrence.
        first_line: u32,
    },
    /// A required key is missing.
    #[error("missing key {key:?} in {context}")]
    MissingKey {
        /// The key.
        key: &'static str,
        /// Where it should be.
        context: String,
    },
    /// A value of the wrong JSON type.
    #[error("{what} must be {expected}, found {found}")]
    WrongType {
        /// What has the wrong type (`"params"`, `"config value \"mode\""`).
        what: String,
        /// The type expected ("an array of strings").
        expected: &'static str,
        /// The type found ("a number").
        found: &'static str,
    },
    /// A value of the right type that is not allowed (empty name, name too long,
    /// unknown comparison operator, …).
    #[error("{what}: {message}")]
    InvalidValue {
        /// What is wrong.
        what: String,
        /// Why, and what is expected.
        message: String,
    },
    /// PKS text that the planner's parser rejects; the position is inside the file.
    #[error("PKS syntax error in {field}: {message}")]
    PksSyntax {
        /// `precondition`, `effect`, `goal "make-drink"`, `update rule 1`.
        field: String,
        /// The parser's message.
        message: String,
    },
    /// A PKS variable that is neither a parameter nor bound by `forallK`/`existsK`.
    #[error("{field} uses ?{variable}, which is not a parameter of {oac} (params: {params})")]
    UnboundVariable {
        /// `precondition` or `effect`.
        field: &'static str,
        /// The variable without `?`.
        variable: String,
        /// The OAC.
        oac: String,
        /// Its parameters, comma-separated.
        params: String,
    },
    /// An `action` that the executive has no skill for.
    #[error("unknown action {action:?}; the executive's skills are: {known}")]
    UnknownAction {
        /// The action as written.
        action: String,
        /// [`super::KNOWN_ACTIONS`], comma-separated.
        known: String,
    },
    /// An action-configuration value the action does not accept: a symbol outside
    /// the key's values, or a value of the wrong kind ([`super::ACTION_CONFIG_KEYS`]).
    #[error("{context} of OAC {oac}: config {key:?} of action {action} is {found}; expected {expected}")]
    ConfigValue {
        /// The OAC.
        oac: String,
        /// Where the outcome is (`the default`, `match rule 2`).
        context: String,
        /// The action the outcome selects.
        action: String,
        /// The configuration key.
        key: String,
        /// The value as written (`"sideways"`, `0.3`).
        found: String,
        /// What the action accepts (`one of front, horizontal, top`, `a number`).
        expected: String,
    },
    /// A second document with a name already taken.
    #[error("duplicate {kind} name {name:?}: already defined at {first}")]
    DuplicateName {
        /// OAC or scenario.
        kind: DocKind,
        /// The name.
        name: String,
        /// `file:line:col` of the document that keeps the name.
        first: String,
    },
    /// A super-OAC sequence or a scenario names an OAC the library does not have.
    #[error("{referrer} names OAC {oac:?}, which {reason}")]
    UnknownOac {
        /// `super-OAC sequence of open-complete`, `scenario make-drink`.
        referrer: String,
        /// The OAC named.
        oac: String,
        /// "is not in the library" or "was not loaded because of its own problems".
        reason: &'static str,
    },
    /// A `match` rule or a sequence argument names something that is not a
    /// parameter of the OAC (nor `self`).
    #[error("{context} names {name:?}, which is not a parameter of {oac} (params: {params}) nor \"self\"")]
    UnknownParameter {
        /// Where (`match rule 1`, `sequence entry 2`).
        context: String,
        /// The name as written.
        name: String,
        /// The OAC.
        oac: String,
        /// Its parameters, comma-separated.
        params: String,
    },
    /// A sub-OAC called with a different number of arguments than its `params`.
    #[error("sub-OAC {oac} takes {expected} argument(s), the sequence gives {found}")]
    WrongArity {
        /// The sub-OAC.
        oac: String,
        /// Its parameter count.
        expected: usize,
        /// Arguments given.
        found: usize,
    },
    /// Super-OACs that (indirectly) contain themselves.
    #[error("super-OAC cycle: {cycle}")]
    SuperOacCycle {
        /// `a -> b -> a`.
        cycle: String,
    },
    /// An activity controller or perception handler the executive does not have.
    #[error("unknown {what} {name:?}; known: {known}")]
    UnknownComponent {
        /// "activity controller" or "perception handler".
        what: &'static str,
        /// The name as written.
        name: String,
        /// The known ones, comma-separated.
        known: String,
    },
    /// A predicate used by a scenario's OAC or goal that the scenario does not
    /// expose to the planner (or exposes with another arity).
    #[error("{user} uses predicate {predicate}/{arity}, which the scenario {}", match exposed {
        Some(a) => format!("exposes with arity {a}"),
        None => "does not expose (add it to \"predicates\")".to_owned(),
    })]
    UnexposedPredicate {
        /// `OAC grasp`, `goal make-drink`.
        user: String,
        /// The predicate.
        predicate: String,
        /// The arity it is used with.
        arity: usize,
        /// The arity the scenario gives it, if it has it at all.
        exposed: Option<u8>,
    },
    /// More entries than a fixed-size message can carry.
    #[error("{what}: {found} entries, at most {capacity} fit")]
    Capacity {
        /// What overflows (`config`, `sequence`, `params`).
        what: String,
        /// Entries given.
        found: usize,
        /// The capacity.
        capacity: usize,
    },
}

/// One problem: where it is and what it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// The file.
    pub file: PathBuf,
    /// 1-based line.
    pub line: u32,
    /// 1-based column (characters).
    pub column: u32,
    /// What is wrong.
    pub kind: ProblemKind,
}

impl Problem {
    pub(crate) fn new(file: &Path, pos: Pos, kind: ProblemKind) -> Problem {
        Problem { file: file.to_owned(), line: pos.line, column: pos.column, kind }
    }
}

/// Prints `file:line:col: message`.
impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: {}", self.file.display(), self.line, self.column, self.kind)
    }
}

/// Everything loading a library found, and what it loaded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Report {
    /// The library directory.
    pub dir: PathBuf,
    /// OACs loaded.
    pub oacs_loaded: usize,
    /// Scenarios loaded.
    pub scenarios_loaded: usize,
    /// Every problem, ordered by file, line and column.
    pub problems: Vec<Problem>,
}

impl Report {
    /// True when nothing is wrong.
    pub fn is_clean(&self) -> bool {
        self.problems.is_empty()
    }

    /// The one-line summary: `library DIR: 13 OACs, 1 scenario, 0 problems`.
    pub fn summary(&self) -> String {
        let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        format!(
            "library {}: {}, {}, {}",
            self.dir.display(),
            plural(self.oacs_loaded, "OAC", "OACs"),
            plural(self.scenarios_loaded, "scenario", "scenarios"),
            plural(self.problems.len(), "problem", "problems"),
        )
    }
}

/// Prints one line per problem, then the summary.
impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for problem in &self.problems {
            writeln!(f, "{problem}")?;
        }
        f.write_str(&self.summary())
    }
}
