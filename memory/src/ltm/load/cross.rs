//! The checks that need the whole library: duplicate names, super-OAC sequences
//! and scenarios that name OACs (that exist, with the right arity), and super-OAC
//! cycles.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use spoac_ipc_schema::docs::ActionDefinition;

use super::pks::predicates_of;
use super::{Checked, OacDoc, ScenarioDoc};
use crate::ltm::json::Pos;
use crate::ltm::report::{DocKind, Problem, ProblemKind};

/// Cross-document checks: duplicate names, sequences and scenarios that name OACs
/// (that exist, with the right arity), super-OAC cycles. Leaves out the documents
/// with problems, repeating until what is left is consistent (a super-OAC whose
/// sub-OAC was left out is left out too).
pub(crate) fn cross_check(mut checked: Checked, problems: &mut Vec<Problem>) -> Checked {
    let mut rejected_oacs = std::mem::take(&mut checked.rejected_oacs);
    keep_first_of_each_name(&mut checked.oacs, problems);
    keep_first_of_each_name(&mut checked.scenarios, problems);
    check_sequences(&mut checked.oacs, &mut rejected_oacs, problems);
    check_scenario_oacs(&mut checked, &rejected_oacs, problems);
    checked
}

/// A checked document, as the duplicate-name check sees it.
trait Named {
    const KIND: DocKind;
    fn name(&self) -> &str;
    fn file(&self) -> &Path;
    fn name_pos(&self) -> Pos;
}

impl Named for OacDoc {
    const KIND: DocKind = DocKind::Oac;
    fn name(&self) -> &str {
        &self.definition.name
    }
    fn file(&self) -> &Path {
        &self.file
    }
    fn name_pos(&self) -> Pos {
        self.name_pos
    }
}

impl Named for ScenarioDoc {
    const KIND: DocKind = DocKind::Scenario;
    fn name(&self) -> &str {
        &self.definition.name
    }
    fn file(&self) -> &Path {
        &self.file
    }
    fn name_pos(&self) -> Pos {
        self.name_pos
    }
}

/// Duplicate names: the first file (in path order) keeps the name, the others are
/// left out.
fn keep_first_of_each_name<D: Named>(docs: &mut Vec<D>, problems: &mut Vec<Problem>) {
    let mut first: HashMap<String, (PathBuf, Pos)> = HashMap::new();
    docs.retain(|doc| match first.get(doc.name()) {
        Some((file, pos)) => {
            problems.push(Problem::new(
                doc.file(),
                doc.name_pos(),
                ProblemKind::DuplicateName {
                    kind: D::KIND,
                    name: doc.name().to_owned(),
                    first: format!("{}:{pos}", file.display()),
                },
            ));
            false
        }
        None => {
            first.insert(doc.name().to_owned(), (doc.file().to_owned(), doc.name_pos()));
            true
        }
    });
}

/// Super-OAC sequences name OACs of the library with their arity and form no
/// cycle; repeated until no OAC is left out any more.
fn check_sequences(oacs: &mut Vec<OacDoc>, rejected_oacs: &mut HashSet<String>, problems: &mut Vec<Problem>) {
    loop {
        let arity: HashMap<&str, usize> =
            oacs.iter().map(|o| (o.definition.name.as_str(), o.definition.params.len())).collect();
        let mut bad: Vec<usize> = Vec::new();
        for (index, oac) in oacs.iter().enumerate() {
            let before = problems.len();
            for reference in &oac.references {
                let referrer = || format!("the super-OAC sequence of {}", oac.definition.name);
                match arity.get(reference.oac.as_str()) {
                    None => problems.push(Problem::new(
                        &oac.file,
                        reference.pos,
                        ProblemKind::UnknownOac {
                            referrer: referrer(),
                            oac: reference.oac.clone(),
                            reason: missing_reason(rejected_oacs, &reference.oac),
                        },
                    )),
                    Some(&expected) if reference.arity.is_some_and(|found| found != expected) => {
                        problems.push(Problem::new(
                            &oac.file,
                            reference.pos,
                            ProblemKind::WrongArity {
                                oac: reference.oac.clone(),
                                expected,
                                found: reference.arity.unwrap_or_default(),
                            },
                        ))
                    }
                    Some(_) => {}
                }
            }
            if problems.len() > before {
                bad.push(index);
            }
        }
        bad.extend(cycles(oacs, problems));
        if bad.is_empty() {
            return;
        }
        bad.sort_unstable();
        bad.dedup();
        for index in bad.into_iter().rev() {
            rejected_oacs.insert(oacs.remove(index).definition.name);
        }
    }
}

/// Scenarios: the OACs they name exist, and every predicate those OACs use is exposed.
fn check_scenario_oacs(checked: &mut Checked, rejected_oacs: &HashSet<String>, problems: &mut Vec<Problem>) {
    let known: HashMap<&str, &ActionDefinition> =
        checked.oacs.iter().map(|o| (o.definition.name.as_str(), &o.definition)).collect();
    checked.scenarios.retain(|scenario| {
        let before = problems.len();
        for reference in &scenario.references {
            if let Some(definition) = known.get(reference.oac.as_str()) {
                for (predicate, arity) in predicates_of(definition) {
                    let exposed = scenario.definition.predicates.iter().find(|p| p.name == predicate);
                    if exposed.is_some_and(|p| usize::from(p.arity) == arity) {
                        continue;
                    }
                    problems.push(Problem::new(
                        &scenario.file,
                        reference.pos,
                        ProblemKind::UnexposedPredicate {
                            user: format!("OAC {}", definition.name),
                            predicate,
                            arity,
                            exposed: exposed.map(|p| p.arity),
                        },
                    ));
                }
            } else {
                problems.push(Problem::new(
                    &scenario.file,
                    reference.pos,
                    ProblemKind::UnknownOac {
                        referrer: format!("scenario {}", scenario.definition.name),
                        oac: reference.oac.clone(),
                        reason: missing_reason(rejected_oacs, &reference.oac),
                    },
                ));
            }
        }
        problems.len() == before
    });
}

fn missing_reason(rejected: &HashSet<String>, oac: &str) -> &'static str {
    if rejected.contains(oac) { "was not loaded because of its own problems" } else { "is not in the library" }
}

/// Indices of the OACs on a super-OAC cycle (each cycle reported once, at its
/// first member in path order).
fn cycles(oacs: &[OacDoc], problems: &mut Vec<Problem>) -> Vec<usize> {
    let index: HashMap<&str, usize> = oacs.iter().enumerate().map(|(i, o)| (o.definition.name.as_str(), i)).collect();
    let edges: Vec<Vec<usize>> =
        oacs.iter().map(|o| o.references.iter().filter_map(|r| index.get(r.oac.as_str()).copied()).collect()).collect();
    let mut on_cycle = vec![false; oacs.len()];
    for start in 0..oacs.len() {
        if on_cycle[start] {
            continue;
        }
        // Depth-first search for a path back to `start`.
        let mut path = vec![start];
        let mut next = vec![0usize];
        let mut visited = vec![false; oacs.len()];
        while let Some(&node) = path.last() {
            let edge = next.last_mut().expect("parallel to path");
            if let Some(&target) = edges[node].get(*edge) {
                *edge += 1;
                if target == start {
                    let names: Vec<&str> =
                        path.iter().chain([&start]).map(|&i| oacs[i].definition.name.as_str()).collect();
                    let reference = oacs[start].references.iter().find(|r| {
                        index.get(r.oac.as_str()).is_some_and(|&i| i == path.get(1).copied().unwrap_or(start))
                    });
                    problems.push(Problem::new(
                        &oacs[start].file,
                        reference.map_or(oacs[start].name_pos, |r| r.pos),
                        ProblemKind::SuperOacCycle { cycle: names.join(" -> ") },
                    ));
                    for &i in &path {
                        on_cycle[i] = true;
                    }
                    break;
                }
                if !visited[target] {
                    visited[target] = true;
                    path.push(target);
                    next.push(0);
                }
            } else {
                path.pop();
                next.pop();
            }
        }
    }
    (0..oacs.len()).filter(|&i| on_cycle[i]).collect()
}
