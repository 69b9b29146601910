//! Reading and checking the documents of a library: one JSON file per OAC and per
//! scenario. Each file is checked on its own first (JSON, keys, types, PKS syntax,
//! actions, match rules), then across files (duplicate names, super-OAC sequences
//! and scenarios naming OACs, cycles). A document with any problem is left out;
//! every other document loads, and every problem is reported with its position.
//!
//! One file per job: `doc` collects one document's problems and reads typed
//! values, `oac` and `scenario` check the two kinds of document, `matching`
//! and `sequence` the `match` rules and super-OAC sequences of an OAC, `value`
//! turns JSON into configuration values and checks them against the registry of
//! action-configuration keys, `pks` checks PKS text, and `cross` runs the
//! checks that need the whole library.

mod cross;
mod doc;
mod matching;
mod oac;
mod pks;
mod scenario;
mod sequence;
mod value;

use std::collections::HashSet;
use std::path::PathBuf;

use spoac_ipc_schema::docs::{ActionDefinition, ScenarioDefinition};

use crate::ltm::json::{self, Pos};
use crate::ltm::report::ProblemKind;
use crate::ltm::rules::CompiledOac;

pub(crate) use cross::cross_check;
pub(crate) use oac::check_oac;
pub(crate) use scenario::check_scenario;

/// A checked OAC document.
#[derive(Debug)]
pub(crate) struct OacDoc {
    pub file: PathBuf,
    pub name_pos: Pos,
    pub definition: ActionDefinition,
    pub compiled: CompiledOac,
    /// Every sub-OAC named in a sequence (default or rule), for the cross-checks.
    pub references: Vec<Reference>,
}

/// A checked scenario document.
#[derive(Debug)]
pub(crate) struct ScenarioDoc {
    pub file: PathBuf,
    pub name_pos: Pos,
    pub definition: ScenarioDefinition,
    pub references: Vec<Reference>,
}

/// An OAC named by another document.
#[derive(Debug, Clone)]
pub(crate) struct Reference {
    pub oac: String,
    /// Arguments given (sequences); `None` for a scenario's list.
    pub arity: Option<usize>,
    pub pos: Pos,
}

/// The library's documents after the per-file checks.
pub(crate) struct Checked {
    pub oacs: Vec<OacDoc>,
    pub scenarios: Vec<ScenarioDoc>,
    /// Names of OAC documents that failed their own checks (as far as readable).
    pub rejected_oacs: HashSet<String>,
}

/// The top-level `"name"` of a document, if it is readable at all.
pub(crate) fn document_name(text: &str) -> Option<String> {
    let root = json::parse(text).ok()?;
    let member = root.as_object()?.iter().find(|m| m.key == "name")?;
    member.value.as_str().map(str::to_owned)
}

/// The OAC whose parts are being checked, for names that must be its parameters.
struct Scope<'s> {
    oac: &'s str,
    params: &'s [String],
}

impl Scope<'_> {
    fn params_list(&self) -> String {
        if self.params.is_empty() { "none".into() } else { self.params.join(", ") }
    }

    fn unknown(&self, context: String, name: &str) -> ProblemKind {
        ProblemKind::UnknownParameter {
            context,
            name: name.to_owned(),
            oac: self.oac.to_owned(),
            params: self.params_list(),
        }
    }
}
