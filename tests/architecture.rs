//! The rules of ARCHITECTURE.md, checked against the dependency graph Cargo
//! resolves and against the sources: an arrow that points the wrong way, or a
//! library that starts to do IPC, fails here instead of in a reviewer's head.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value as Json;

const LIBRARIES: [&str; 10] = [
    "spoac-ipc-schema",
    "spoac-planner",
    "spoac-memory",
    "spoac-perception",
    "spoac-sim",
    "spoac-skills",
    "spoac-executive",
    "spoac-plot",
    "spoac-view",
    "spoac-episodes",
];
const TOOLS: [&str; 7] =
    ["spoac-roles", "spoac-group", "spoac-bench", "spoac-soak", "spoac-record", "spoac-link", "spoac"];

/// Package name → names of its normal (not dev, not build) dependencies, for
/// every package Cargo resolved.
struct Graph {
    normal: BTreeMap<String, BTreeSet<String>>,
}

impl Graph {
    /// The graph, resolved once for every test of this file.
    fn get() -> &'static Graph {
        static GRAPH: OnceLock<Graph> = OnceLock::new();
        GRAPH.get_or_init(Graph::load)
    }

    fn load() -> Graph {
        // The host's packages are all on disk once the tests are built; other
        // platforms' may not be, so resolve for this host only.
        let rustc = Command::new("rustc").arg("-vV").output().expect("rustc -vV runs");
        let version = String::from_utf8_lossy(&rustc.stdout);
        let host = version.lines().find_map(|l| l.strip_prefix("host: ")).expect("rustc names its host").to_owned();
        let output = Command::new(env!("CARGO"))
            .args(["metadata", "--format-version", "1", "--offline", "--filter-platform", &host, "--manifest-path"])
            .arg(root().join("Cargo.toml"))
            .output()
            .expect("cargo metadata runs");
        assert!(output.status.success(), "cargo metadata failed: {}", String::from_utf8_lossy(&output.stderr));
        let metadata: Json = serde_json::from_slice(&output.stdout).expect("cargo metadata prints JSON");
        let name_of: BTreeMap<&str, &str> = metadata["packages"]
            .as_array()
            .expect("packages")
            .iter()
            .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
            .collect();
        let mut normal = BTreeMap::new();
        for node in metadata["resolve"]["nodes"].as_array().expect("a resolve graph") {
            let deps = node["deps"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["dep_kinds"].as_array().unwrap().iter().any(|k| k["kind"].is_null()))
                .map(|d| name_of[d["pkg"].as_str().unwrap()].to_owned())
                .collect();
            normal.insert(name_of[node["id"].as_str().unwrap()].to_owned(), deps);
        }
        Graph { normal }
    }

    fn direct(&self, package: &str) -> &BTreeSet<String> {
        self.normal.get(package).unwrap_or_else(|| panic!("{package} is not in the workspace"))
    }

    /// Everything `package` links, directly or not.
    fn closure(&self, package: &str) -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut todo = vec![package.to_owned()];
        while let Some(next) = todo.pop() {
            for dep in self.normal.get(&next).into_iter().flatten() {
                if seen.insert(dep.clone()) {
                    todo.push(dep.clone());
                }
            }
        }
        seen
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Lines of Rust code (comments left out) under `dir` that contain `needle`.
fn code_mentions(dir: &Path, needle: &str) -> Vec<String> {
    let mut hits = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(next) = todo.pop() {
        for entry in std::fs::read_dir(&next).unwrap().map(Result::unwrap) {
            let path = entry.path();
            if path.is_dir() {
                todo.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                for (i, line) in text.lines().enumerate() {
                    let code = line.split("//").next().unwrap_or_default();
                    if code.contains(needle) {
                        hits.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
                    }
                }
            }
        }
    }
    hits
}

#[test]
fn contracts_know_no_component() {
    let graph = Graph::get();
    let spoac: Vec<_> = graph.direct("spoac-ipc-schema").iter().filter(|d| d.starts_with("spoac")).collect();
    assert!(spoac.is_empty(), "spoac-ipc-schema depends on {spoac:?}");
}

#[test]
fn the_planner_library_is_pure() {
    let graph = Graph::get();
    let linked = graph.closure("spoac-planner");
    for forbidden in ["spoac-ipc-schema", "iceoryx2", "rapier3d"] {
        assert!(!linked.contains(forbidden), "spoac-planner links {forbidden}");
    }
}

#[test]
fn the_loop_crate_knows_no_ipc_and_no_physics() {
    let graph = Graph::get();
    let linked = graph.closure("spoac-executive");
    for forbidden in ["rapier3d", "spoac-sim", "spoac-roles"] {
        assert!(!linked.contains(forbidden), "spoac-executive links {forbidden}");
    }
    for needle in ["iceoryx2", "Transport", "TopicPublisher", "TopicSubscriber", "RpcClient", "RpcServer"] {
        let hits = code_mentions(&root().join("executive/src"), needle);
        assert!(hits.is_empty(), "the executive's code names {needle}:\n{}", hits.join("\n"));
    }
}

#[test]
fn sensing_does_not_act() {
    let graph = Graph::get();
    let linked = graph.closure("spoac-perception");
    for forbidden in ["rapier3d", "spoac-skills", "spoac-executive", "spoac-sim"] {
        assert!(!linked.contains(forbidden), "spoac-perception links {forbidden}");
    }
    let hits = code_mentions(&root().join("perception/src"), "MotorCommand");
    assert!(hits.is_empty(), "perception writes motor commands:\n{}", hits.join("\n"));
}

#[test]
fn libraries_never_depend_on_roles_or_tools() {
    let graph = Graph::get();
    for library in LIBRARIES {
        let linked = graph.closure(library);
        let up: Vec<_> = TOOLS.iter().filter(|t| linked.contains(**t)).collect();
        assert!(up.is_empty(), "{library} depends on {up:?}, which sit above it");
    }
    // Only the roles (and the tools above them) open ports: no library but the
    // contracts links iceoryx2 directly.
    for library in LIBRARIES.iter().filter(|l| **l != "spoac-ipc-schema") {
        assert!(!graph.direct(library).contains("iceoryx2"), "{library} depends on iceoryx2 directly");
    }
}

#[test]
fn only_the_link_links_zenoh() {
    let graph = Graph::get();
    assert!(graph.closure("spoac-link").contains("zenoh"), "the link runs over Zenoh");
    for package in LIBRARIES.iter().chain(TOOLS.iter().filter(|t| **t != "spoac-link")) {
        assert!(
            !graph.closure(package).contains("zenoh"),
            "{package} links Zenoh: it belongs to spoac-link alone (most of a clean build's time)"
        );
    }
}

#[test]
fn the_episodic_memory_opens_no_port() {
    for needle in ["Transport", "TopicSubscriber", "TopicPublisher", "RpcServer"] {
        let hits = code_mentions(&root().join("episodes/src"), needle);
        assert!(hits.is_empty(), "the episodes library names {needle}:\n{}", hits.join("\n"));
    }
    let graph = Graph::get();
    let spoac: Vec<_> = graph.direct("spoac-episodes").iter().filter(|d| d.starts_with("spoac")).cloned().collect();
    assert_eq!(spoac, ["spoac-ipc-schema"], "the episodes library knows only the contracts");
    // The 30 Hz loop never writes a database, not even through a dependency.
    let loop_links = graph.closure("spoac-executive");
    for forbidden in ["spoac-episodes", "rusqlite"] {
        assert!(!loop_links.contains(forbidden), "spoac-executive links {forbidden}");
    }
}

#[test]
fn the_view_draws_and_opens_no_port() {
    for needle in ["Transport", "TopicSubscriber", "TopicPublisher"] {
        let hits = code_mentions(&root().join("view/src"), needle);
        assert!(hits.is_empty(), "the view library names {needle}:\n{}", hits.join("\n"));
    }
}
