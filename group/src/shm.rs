//! Which iceoryx2 resources on this host belong to a group.
//!
//! iceoryx2 0.10 (default configuration, prefix `iox2_`) keeps a service's static
//! configuration in `/tmp/iceoryx2/services/iox2_<hash>.service` (a TOML file that
//! names the service), each node in `/tmp/iceoryx2/nodes/<node id>/` (its
//! `iox2_node.details` names the node, its `iox2_<port id>.port_tag` files list its
//! ports), and the shared memory in `/dev/shm/iox2_<prefix hash>_<id>.<kind>`: a
//! service's dynamic configuration under its unique service id, data segments and
//! event concepts under port ids; listeners' event sockets sit in
//! `/tmp/iceoryx2/iox2_<listener id>.event`. None of the shared-memory names carry
//! the service name, so [`group_resources`] maps them through the static
//! configurations and node directories: a resource belongs to the group when its
//! service is named `spoac/<group>/…` or its port belongs to a node named
//! `spoac/<group>/…`.
//!
//! After a clean stop (or once `Transport::open` cleaned up after dead nodes)
//! nothing of a group is left; whatever this finds then is stale.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// The iceoryx2 root directory (iceoryx2's default `global.root-path`).
pub const ICEORYX2_ROOT: &str = "/tmp/iceoryx2";
/// Where POSIX shared memory lives on Linux.
pub const SHM_DIR: &str = "/dev/shm";
/// Most directory entries looked at per directory (a bound, not an expectation).
pub const MAX_ENTRIES_SCANNED: usize = 100_000;

/// One resource of a group.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct IpcResource {
    /// The file or directory.
    pub path: PathBuf,
    /// What it is (`service config`, `node`, `shared memory`, `event socket`).
    pub kind: &'static str,
}

/// Every iceoryx2 resource on this host that belongs to `group`, sorted by path.
pub fn group_resources(group: &str) -> Vec<IpcResource> {
    group_resources_in(Path::new(ICEORYX2_ROOT), Path::new(SHM_DIR), group)
}

/// [`group_resources`] with explicit directories (tests).
pub fn group_resources_in(iceoryx2_root: &Path, shm_dir: &Path, group: &str) -> Vec<IpcResource> {
    let prefix = format!("spoac/{group}/");
    let mut found = Vec::new();
    let mut ids: HashSet<u128> = HashSet::new();

    for path in entries(&iceoryx2_root.join("services")) {
        if path.extension().is_none_or(|e| e != "service") {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let Ok(config) = text.parse::<toml::Table>() else { continue };
        let name = config.get("service_name").and_then(|v| v.as_str()).unwrap_or("");
        if !name.starts_with(&prefix) {
            continue;
        }
        if let Some(id) = config.get("unique_service_id").and_then(|v| v.as_table()).and_then(unique_id) {
            ids.insert(id);
        }
        found.push(IpcResource { path, kind: "service config" });
    }

    let nodes = iceoryx2_root.join("nodes");
    for dir in entries(&nodes) {
        if !dir.is_dir() {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(dir.join("iox2_node.details")) else { continue };
        let Ok(details) = text.parse::<toml::Table>() else { continue };
        if !details.get("name").and_then(|v| v.as_str()).is_some_and(|n| n.starts_with(&prefix)) {
            continue;
        }
        for tag in entries(&dir) {
            let stem = file_name(&tag);
            if let Some(port) = stem.strip_prefix("iox2_").and_then(|s| s.strip_suffix(".port_tag"))
                && let Ok(id) = port.parse::<u128>()
            {
                ids.insert(id);
            }
        }
        let node_id = file_name(&dir).to_owned();
        for monitor in entries(&nodes) {
            if file_name(&monitor).starts_with(&format!("iox2_{node_id}.")) {
                found.push(IpcResource { path: monitor, kind: "node monitor" });
            }
        }
        found.push(IpcResource { path: dir, kind: "node" });
    }

    for (dir, kind) in [(shm_dir.to_owned(), "shared memory"), (iceoryx2_root.to_owned(), "event socket")] {
        for path in entries(&dir) {
            let name = file_name(&path);
            if !name.starts_with("iox2_") || path.is_dir() {
                continue;
            }
            if name.split(['_', '.']).filter_map(|token| token.parse::<u128>().ok()).any(|id| ids.contains(&id)) {
                found.push(IpcResource { path, kind });
            }
        }
    }
    found.sort();
    found.dedup();
    found
}

/// iceoryx2 writes a `UniqueId` as `{ payload_value, unique_value }`; its value is
/// `unique_value << 64 | payload_value`, which names the dynamic configuration.
fn unique_id(table: &toml::Table) -> Option<u128> {
    let part = |key: &str| table.get(key)?.as_integer().map(|v| v as u64 as u128);
    Some(part("unique_value")? << 64 | part("payload_value")?)
}

fn entries(dir: &Path) -> Vec<PathBuf> {
    match std::fs::read_dir(dir) {
        Ok(read) => read.filter_map(|e| e.ok().map(|e| e.path())).take(MAX_ENTRIES_SCANNED).collect(),
        Err(_) => Vec::new(),
    }
}

fn file_name(path: &Path) -> &str {
    path.file_name().and_then(|n| n.to_str()).unwrap_or("")
}

#[cfg(test)]
mod tests {
    use spoac_ipc_schema::{Role, Transport, services};

    use super::*;

    #[test]
    fn a_groups_resources_are_found_while_it_lives_and_gone_after() {
        let group = format!("t-shm-{}", std::process::id());
        assert!(group_resources(&group).is_empty(), "the group is new");
        let transport = Transport::open(&group, Role::Bench).unwrap();
        let publisher = transport.publisher(&services::CEA_EVENTS).unwrap();
        let subscriber = transport.subscriber(&services::CEA_EVENTS).unwrap();
        let found = group_resources(&group);
        let kinds: HashSet<&str> = found.iter().map(|r| r.kind).collect();
        assert!(kinds.contains("service config"), "{found:#?}");
        assert!(kinds.contains("node"), "{found:#?}");
        assert!(kinds.contains("shared memory"), "{found:#?}");
        // Another group's scan does not see them.
        assert!(group_resources(&format!("{group}x")).is_empty());
        drop((publisher, subscriber, transport));
        assert_eq!(group_resources(&group), Vec::new(), "a dropped node leaves nothing behind");
    }
}
