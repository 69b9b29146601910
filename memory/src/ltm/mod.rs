//! Long-term memory (thesis 4.4, 4.6.6): the library of OAC and scenario documents
//! and the three queries on it — getScenario, getAction and getActionConfig.
//!
//! A library is a directory with `oacs/*.json` (one OAC per file) and
//! `scenarios/*.json` (one scenario per file); `library/README.md` in this crate
//! describes the format. [`Library::load`] checks every document, keeps the good
//! ones and reports every problem of the bad ones at once ([`Report`]).
//!
//! getActionConfig ([`Library::action_config`]) runs on compiled rules and
//! allocates nothing; the other queries clone documents and are cold-path. This
//! module makes no IPC calls (the `spoac ltm` role of `spoac-roles` serves it).

mod json;
mod load;
mod report;
mod rules;

use core::mem::MaybeUninit;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use spoac_ipc_schema::docs::{self, ActionDefinition, LtmRequest, LtmResponse, ScenarioDefinition};
use spoac_ipc_schema::{ActionConfigRequest, ActionConfigResponse, CapacityError, ConfigStatus, keys};

pub use json::Pos;
pub use report::{DocKind, Problem, ProblemKind, Report};

use crate::stm::DecayTable;
use load::{Checked, check_oac, check_scenario, cross_check, document_name};
use rules::CompiledOac;

// The names the loader checks against are the shared registry, so that a skill,
// handler or controller cannot be renamed in one place only.

/// The executive's skills ([`keys::ACTIONS`]): an OAC's `action` and every
/// `match` rule's `action` must be one of these.
pub const KNOWN_ACTIONS: &[&str] = &keys::ACTIONS;

pub use keys::SUPER_OAC_ACTION;

/// Activity controllers a scenario may enable ([`keys::CONTROLLERS`]).
/// `PlannerBridge` is the thesis's `IceNetwork`/`PlanNetwork` pair (the link to the planner).
pub const KNOWN_ACTIVITY_CONTROLLERS: &[&str] = &keys::CONTROLLERS;

/// Perception handlers a scenario may chain ([`keys::HANDLERS`]). `PlannerExport`
/// is the thesis's `PlanNetworkPerceptionHandler`.
pub const KNOWN_PERCEPTION_HANDLERS: &[&str] = &keys::HANDLERS;

/// Configuration keys the loader checks: a required key must be given, a symbol
/// must be one of its `values`, a number must be a number. Other keys are passed
/// to the action as they are (an action ignores what it does not know).
pub use keys::{ACTION_CONFIG_KEYS, ConfigKeySpec};

/// The environment variable that overrides [`default_library_dir`].
pub const LIBRARY_ENV: &str = "SPOAC_LIBRARY";

/// The library shipped with the project (the ARMAR-III domain of thesis section 5),
/// as it is in the source tree.
pub const BUILTIN_LIBRARY_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/library");

/// The library to use when none is given: `$SPOAC_LIBRARY` if set and not empty,
/// else [`BUILTIN_LIBRARY_DIR`].
pub fn default_library_dir() -> PathBuf {
    match std::env::var_os(LIBRARY_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => PathBuf::from(BUILTIN_LIBRARY_DIR),
    }
}

/// The library directory could not be read at all (as opposed to documents in it
/// having problems, which [`Report`] lists).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LibraryError {
    /// The directory or one of its folders cannot be listed.
    #[error("cannot read library directory {}: {source}", dir.display())]
    Io {
        /// The directory.
        dir: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The directory has neither `oacs/` nor `scenarios/`.
    #[error("{} is not an LTM library: it has neither an oacs/ nor a scenarios/ folder", dir.display())]
    NotALibrary {
        /// The directory.
        dir: PathBuf,
    },
}

/// What [`Library::load`] returns: the documents that passed, and the report of
/// those that did not.
#[derive(Debug)]
pub struct Loaded {
    /// Every document without problems.
    pub library: Library,
    /// Every problem found.
    pub report: Report,
}

impl Loaded {
    /// The library when nothing was wrong, else the report.
    pub fn into_clean(self) -> Result<Library, Report> {
        if self.report.is_clean() { Ok(self.library) } else { Err(self.report) }
    }
}

#[derive(Debug)]
struct LoadedOac {
    file: PathBuf,
    definition: ActionDefinition,
    compiled: CompiledOac,
}

/// A loaded library of OACs and scenarios.
#[derive(Debug)]
pub struct Library {
    dir: PathBuf,
    oacs: Vec<LoadedOac>,
    oac_index: HashMap<String, usize>,
    scenarios: Vec<(PathBuf, ScenarioDefinition)>,
    scenario_index: HashMap<String, usize>,
}

impl Library {
    /// Loads and checks every `oacs/*.json` and `scenarios/*.json` of `dir`.
    /// Fails only when the directory cannot be read; problems with documents are
    /// in [`Loaded::report`], and every other document is loaded.
    pub fn load(dir: impl AsRef<Path>) -> Result<Loaded, LibraryError> {
        let dir = dir.as_ref();
        let io = |source| LibraryError::Io { dir: dir.to_owned(), source };
        let meta = std::fs::metadata(dir).map_err(io)?;
        if !meta.is_dir() {
            return Err(io(std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory")));
        }
        let mut files: Vec<(PathBuf, Result<String, std::io::Error>)> = Vec::new();
        let mut folders = 0;
        for folder in ["oacs", "scenarios"] {
            let path = dir.join(folder);
            if !path.is_dir() {
                continue;
            }
            folders += 1;
            let mut names: Vec<PathBuf> = std::fs::read_dir(&path)
                .map_err(io)?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "json") && p.is_file())
                .collect();
            names.sort();
            for file in names {
                let text = std::fs::read_to_string(&file);
                files.push((file, text));
            }
        }
        if folders == 0 {
            return Err(LibraryError::NotALibrary { dir: dir.to_owned() });
        }
        Ok(Library::assemble(dir, files))
    }

    /// Loads documents given as (path, text), e.g. from tests. The kind of each
    /// document comes from the folder in its path (`oacs/…` or `scenarios/…`);
    /// paths are reported as given.
    pub fn from_texts(dir: impl AsRef<Path>, files: &[(&str, &str)]) -> Loaded {
        let files = files.iter().map(|(path, text)| (PathBuf::from(path), Ok((*text).to_owned()))).collect();
        Library::assemble(dir.as_ref(), files)
    }

    fn assemble(dir: &Path, files: Vec<(PathBuf, Result<String, std::io::Error>)>) -> Loaded {
        let mut problems = Vec::new();
        let mut checked = Checked { oacs: Vec::new(), scenarios: Vec::new(), rejected_oacs: Default::default() };
        for (file, text) in &files {
            let text = match text {
                Ok(text) => text,
                Err(e) => {
                    problems.push(Problem::new(file, Pos::START, ProblemKind::Io { message: e.to_string() }));
                    continue;
                }
            };
            let in_scenarios = file.parent().and_then(|p| p.file_name()).is_some_and(|n| n == "scenarios");
            if in_scenarios {
                checked.scenarios.extend(check_scenario(file, text, &mut problems));
            } else {
                match check_oac(file, text, &mut problems) {
                    Some(oac) => checked.oacs.push(oac),
                    None => checked.rejected_oacs.extend(document_name(text)),
                }
            }
        }
        let checked = cross_check(checked, &mut problems);
        problems.sort_by(|a, b| (&a.file, a.line, a.column).cmp(&(&b.file, b.line, b.column)));

        let mut oacs: Vec<LoadedOac> = checked
            .oacs
            .into_iter()
            .map(|doc| LoadedOac { file: doc.file, definition: doc.definition, compiled: doc.compiled })
            .collect();
        oacs.sort_by(|a, b| a.definition.name.cmp(&b.definition.name));
        let oac_index = oacs.iter().enumerate().map(|(i, o)| (o.definition.name.clone(), i)).collect();
        let mut scenarios: Vec<(PathBuf, ScenarioDefinition)> =
            checked.scenarios.into_iter().map(|doc| (doc.file, doc.definition)).collect();
        scenarios.sort_by(|a, b| a.1.name.cmp(&b.1.name));
        let scenario_index = scenarios.iter().enumerate().map(|(i, s)| (s.1.name.clone(), i)).collect();
        let report =
            Report { dir: dir.to_owned(), oacs_loaded: oacs.len(), scenarios_loaded: scenarios.len(), problems };
        Loaded { library: Library { dir: dir.to_owned(), oacs, oac_index, scenarios, scenario_index }, report }
    }

    /// The directory it was loaded from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// OAC names, sorted.
    pub fn oac_names(&self) -> impl Iterator<Item = &str> {
        self.oacs.iter().map(|o| o.definition.name.as_str())
    }

    /// Scenario names, sorted.
    pub fn scenario_names(&self) -> impl Iterator<Item = &str> {
        self.scenarios.iter().map(|s| s.1.name.as_str())
    }

    /// The file an OAC was loaded from.
    pub fn oac_file(&self, oac: &str) -> Option<&Path> {
        self.oac_index.get(oac).map(|&i| self.oacs[i].file.as_path())
    }

    /// The file a scenario was loaded from.
    pub fn scenario_file(&self, scenario: &str) -> Option<&Path> {
        self.scenario_index.get(scenario).map(|&i| self.scenarios[i].0.as_path())
    }

    /// getScenario (thesis 4.6.6).
    pub fn scenario(&self, name: &str) -> Option<&ScenarioDefinition> {
        self.scenario_index.get(name).map(|&i| &self.scenarios[i].1)
    }

    /// getAction (thesis 4.6.6): the planner's definition of an OAC.
    pub fn action(&self, oac: &str) -> Option<&ActionDefinition> {
        self.oac_index.get(oac).map(|&i| &self.oacs[i].definition)
    }

    /// The definitions of a scenario's OACs, in the scenario's order.
    pub fn scenario_actions(&self, scenario: &str) -> Option<Vec<ActionDefinition>> {
        let scenario = self.scenario(scenario)?;
        // Loading guarantees that every OAC a scenario names is in the library.
        Some(scenario.oacs.iter().filter_map(|oac| self.action(oac).cloned()).collect())
    }

    /// getActionConfig (thesis 4.6.6): the action and configuration for an OAC
    /// instance, chosen by the first `match` rule that holds for the parameter
    /// objects and `self` carried in the request (else the default), written into
    /// `slot`. Allocation-free.
    pub fn action_config<'a>(
        &self,
        request: &ActionConfigRequest,
        slot: &'a mut MaybeUninit<ActionConfigResponse>,
    ) -> &'a mut ActionConfigResponse {
        match self.oac_index.get(request.oac.name.as_str()) {
            Some(&i) => self.oacs[i].compiled.configure(request, slot),
            None => slot.write(ActionConfigResponse::empty(request.request_id, ConfigStatus::UnknownOac)),
        }
    }

    /// [`Library::action_config`], but where several `match` rules hold, the one
    /// with the highest `score(oac, rule index)` is chosen (equal scores: the
    /// earlier rule, so a constant score is the first rule that holds). The
    /// episodic memory ranks rules by how often they have worked.
    /// Allocation-free if `score` is.
    pub fn action_config_ranked<'a>(
        &self,
        request: &ActionConfigRequest,
        slot: &'a mut MaybeUninit<ActionConfigResponse>,
        score: &dyn Fn(&str, usize) -> f64,
    ) -> &'a mut ActionConfigResponse {
        let oac = request.oac.name.as_str();
        match self.oac_index.get(oac) {
            Some(&i) => self.oacs[i].compiled.configure_ranked(request, slot, &|rule| score(oac, rule)),
            None => slot.write(ActionConfigResponse::empty(request.request_id, ConfigStatus::UnknownOac)),
        }
    }

    /// Answers an `ltm/query` request.
    pub fn answer(&self, request: &LtmRequest) -> LtmResponse {
        match request {
            LtmRequest::GetScenario(name) => self.scenario(name).map_or_else(
                || LtmResponse::NotFound(format!("scenario {name:?}")),
                |s| LtmResponse::Scenario(s.clone()),
            ),
            LtmRequest::GetAction(name) => self
                .action(name)
                .map_or_else(|| LtmResponse::NotFound(format!("OAC {name:?}")), |a| LtmResponse::Action(a.clone())),
            LtmRequest::GetScenarioActions(name) => self
                .scenario_actions(name)
                .map_or_else(|| LtmResponse::NotFound(format!("scenario {name:?}")), LtmResponse::Actions),
            LtmRequest::ListLibrary => LtmResponse::Library {
                scenarios: self.scenario_names().map(str::to_owned).collect(),
                oacs: self.oac_names().map(str::to_owned).collect(),
            },
            // The library keeps no episodes; `spoac ltm --episodes` answers this itself.
            LtmRequest::GetReliability => LtmResponse::Reliability { recording: false, rows: Vec::new() },
            LtmRequest::GetDigest => LtmResponse::Digest(self.about()),
        }
    }

    /// What this library is: its digest ([`spoac_ipc_schema::library`]) and size.
    pub fn about(&self) -> spoac_ipc_schema::LtmAbout {
        spoac_ipc_schema::LtmAbout {
            digest: spoac_ipc_schema::library::library_digest(
                self.oacs.iter().map(|o| &o.definition),
                self.scenarios.iter().map(|s| &s.1),
            ),
            oacs: u32::try_from(self.oacs.len()).unwrap_or(u32::MAX),
            scenarios: u32::try_from(self.scenarios.len()).unwrap_or(u32::MAX),
        }
    }

    /// Answers postcard-encoded `ltm/query` bytes with postcard-encoded bytes; bytes
    /// that are no [`LtmRequest`] get an [`LtmResponse::Error`] saying so.
    pub fn answer_bytes(&self, request: &[u8]) -> Vec<u8> {
        let response = match docs::decode::<LtmRequest>(request) {
            Ok(request) => self.answer(&request),
            Err(e) => LtmResponse::Error(format!(
                "ltm/query: {} request bytes are not a postcard LtmRequest (docs version {}): {e}",
                request.len(),
                docs::DOCS_VERSION
            )),
        };
        // Encoding an owned enum of strings and vectors cannot fail.
        docs::encode(&response).unwrap_or_default()
    }
}

/// The STM decay table a scenario asks for (keys it does not list never decay).
pub fn decay_table(scenario: &ScenarioDefinition) -> Result<DecayTable, CapacityError> {
    let mut table = DecayTable::new(0);
    for horizon in &scenario.decay_horizons {
        table.set(&horizon.key, horizon.horizon_ms)?;
    }
    Ok(table)
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod config_tests;
