//! What crashed processes leave in a domain's shared memory and folders, found and removed:
//! dead nodes and their ports, half-created nodes and services, stray monitor files, and the
//! idle files of a finished run; and the live nodes of a run, found by name.

use super::{Svc, config};
use iceoryx2::node::{NodeCleanupFailure, NodeView};
use iceoryx2::prelude::*;
use std::path::{Path as FsPath, PathBuf};
use std::time::Duration;
/// Removes what dead iceoryx2 nodes of this process's domain left behind; see
/// [`cleanup_dead_nodes_in`].
pub fn cleanup_dead_nodes() -> usize {
    config().map_or(0, cleanup_dead_nodes_in)
}

/// Removes what dead iceoryx2 nodes of the domain `cfg` left behind (their shared memory, their
/// ports in the services). iceoryx2 does not notice dead processes by itself: somebody must
/// call this. Returns how many dead nodes were cleaned.
pub fn cleanup_dead_nodes_in(cfg: &Config) -> usize {
    remove_unsized_shared_memory(cfg);
    let mut dead = Vec::new();
    let _ = Node::<Svc>::list(cfg, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    });
    let cleaned = dead
        .into_iter()
        .filter(|view| {
            let id = view.id().value();
            // Without its details file iceoryx2 looks for the node in its default domain.
            if view.details().is_none() {
                return remove_node_files(cfg, id);
            }
            match view.clone().try_remove_stale_resources() {
                Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => true,
                // Another process cleans it right now: its files are not ours to remove.
                Err(NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode) => false,
                Err(_) => remove_node_files(cfg, id),
            }
        })
        .count();
    cleaned + remove_half_created_nodes(cfg)
}

/// How long a shared memory segment of the domain may stay without a size before it counts as
/// left by a process killed while creating it: a live creator sizes it right after opening.
const UNSIZED_GRACE: Duration = Duration::from_millis(200);

/// Removes the shared memory segments of the domain `cfg` that a process killed between
/// creating and sizing them left empty. iceoryx2 0.10, cleaning a dead node's ports, waits
/// forever for such a segment to get its size (the supervisor of a run hung there after a
/// swapped-in process was killed while it connected). One found younger than
/// [`UNSIZED_GRACE`] is waited for until it is that old. Returns how many were removed.
fn remove_unsized_shared_memory(cfg: &Config) -> usize {
    let prefix = cfg.global.prefix.to_string();
    let empty_segments = || -> Vec<(PathBuf, Duration)> {
        let Ok(entries) = std::fs::read_dir("/dev/shm") else { return Vec::new() };
        entries
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .filter_map(|e| {
                let m = e.metadata().ok().filter(|m| m.is_file() && m.len() == 0)?;
                Some((e.path(), m.modified().ok()?.elapsed().unwrap_or_default()))
            })
            .collect()
    };
    let Some(youngest) = empty_segments().iter().map(|(_, age)| *age).min() else { return 0 };
    std::thread::sleep(UNSIZED_GRACE.saturating_sub(youngest));
    empty_segments()
        .into_iter()
        .filter(|(path, age)| *age >= UNSIZED_GRACE && std::fs::remove_file(path).is_ok())
        .count()
}

/// The `nodes` folder of the domain `cfg`.
fn nodes_dir(cfg: &Config) -> PathBuf {
    PathBuf::from(cfg.global.node_dir().to_string())
}

/// Removes the files of the dead node `id` that iceoryx2 itself could not remove. A node
/// killed while it was being dropped has lost its details file, which holds the domain it
/// lives in: iceoryx2's cleanup then looks for it in its default domain and fails. iceoryx2 has
/// found its monitor dead (no process holds it), so nobody else uses these files.
fn remove_node_files(cfg: &Config, id: u128) -> bool {
    let prefix = cfg.global.prefix.to_string();
    let nodes = nodes_dir(cfg);
    let id = id.to_string();
    remove_files_of_node(&nodes, &prefix, &id);
    !nodes.join(&id).exists() && !nodes.join(format!("{prefix}{id}.node_monitor")).exists()
}

/// Removes node `id`'s folder and monitor files from the iceoryx2 `nodes` folder.
fn remove_files_of_node(nodes: &FsPath, prefix: &str, id: &str) {
    let _ = std::fs::remove_dir_all(nodes.join(id));
    for suffix in ["node_monitor", "node_monitor_context", "node_monitor_owner_lock"] {
        let _ = std::fs::remove_file(nodes.join(format!("{prefix}{id}.{suffix}")));
    }
}

/// Removes the files of nodes whose process died while iceoryx2 was still creating the node,
/// or while it was removing it (killed during start-up or at its end): iceoryx2 does not list
/// such a node at all, so neither its own dead-node cleanup nor any other of its functions
/// removes it; this scan of its `nodes` folder does. Only nodes whose process is gone are
/// touched, and files that tell no process only once they are older than any creation takes.
fn remove_half_created_nodes(cfg: &Config) -> usize {
    let prefix = cfg.global.prefix.to_string();
    let nodes = nodes_dir(cfg);
    let Ok(entries) = std::fs::read_dir(&nodes) else { return 0 };
    let mut removed = remove_stray_monitor_files(cfg, &nodes, &prefix);
    for entry in entries.flatten() {
        let dir = entry.path();
        if !dir.is_dir() {
            continue;
        }
        let id = entry.file_name().to_string_lossy().to_string();
        let gone = match node_details(&dir.join(format!("{prefix}node.details"))) {
            Some((_, pid)) => !process_alive(pid),
            None => older_than_creation(cfg, &dir),
        };
        if !gone {
            continue;
        }
        let monitor = nodes.join(format!("{prefix}{id}.node_monitor"));
        // A listed (fully created) node is left to iceoryx2's own cleanup.
        let half_created = std::fs::metadata(&monitor)
            .map(|m| std::os::unix::fs::PermissionsExt::mode(&m.permissions()) & 0o400 == 0)
            .unwrap_or(true);
        if !half_created {
            continue;
        }
        remove_files_of_node(&nodes, &prefix, &id);
        removed += 1;
    }
    removed
}

/// Removes the companions of a node's monitor (`<prefix><id>.node_monitor_context` and
/// `_owner_lock`) whose monitor itself is gone and whose node has no folder: iceoryx2 removes
/// the monitor first and its context last, so these are the remains of a process killed while
/// its node was being removed, or while it was being created (then only once they are older
/// than any creation takes). Returns how many nodes' remains were removed.
fn remove_stray_monitor_files(cfg: &Config, nodes: &FsPath, prefix: &str) -> usize {
    let Ok(entries) = std::fs::read_dir(nodes) else { return 0 };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        let Some(id) = name.strip_prefix(prefix).and_then(|n| n.strip_suffix(".node_monitor_context")) else {
            continue;
        };
        let monitor = nodes.join(format!("{prefix}{id}.node_monitor"));
        let owner_lock = nodes.join(format!("{prefix}{id}.node_monitor_owner_lock"));
        let stray = !monitor.exists()
            && !nodes.join(id).exists()
            && (owner_lock.exists() || older_than_creation(cfg, &entry.path()));
        if stray {
            remove_files_of_node(nodes, prefix, id);
            removed += 1;
        }
    }
    removed
}

/// Removes the static descriptions of services (and of their payload types) that a process
/// killed while creating them left unfinished. iceoryx2 writes such a file with the owner's
/// read and write permission and makes it read-only once it is complete; until an unfinished
/// one goes, nobody can open or create the service, and iceoryx2 has no call that removes it.
/// It is called once iceoryx2 has waited its creation timeout for such a service in vain, so
/// only files unchanged for half that long are touched (the last write of a process killed
/// while its opener waited can be younger than the whole timeout). Returns how many were
/// removed.
pub(super) fn remove_half_created_services(cfg: &Config) -> usize {
    let min_age = cfg.global.creation_timeout / 2;
    let prefix = cfg.global.prefix.to_string();
    let Ok(entries) = std::fs::read_dir(cfg.global.service_dir().to_string()) else { return 0 };
    let unfinished =
        |m: &std::fs::Metadata| std::os::unix::fs::PermissionsExt::mode(&m.permissions()) & 0o777 == 0o600;
    entries
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .filter(|e| {
            e.metadata().is_ok_and(|m| {
                m.is_file()
                    && unfinished(&m)
                    && m.modified().is_ok_and(|t| t.elapsed().is_ok_and(|age| age > min_age))
            })
        })
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// Removes the services whose static description is complete but whose dynamic part (the
/// shared memory that every port connects through) does not exist: iceoryx2 completes the
/// description first, so a process killed right after that leaves such a service, which nobody
/// can open or create. iceoryx2 removes it only while it cleans the dead creator's node, and
/// that node's files may already be gone ([`remove_node_files`]). As for unfinished
/// descriptions, only those unchanged for half the creation timeout are touched: a live
/// creator adds the dynamic part right after. Returns how many were removed.
pub(super) fn remove_services_without_dynamic_part(cfg: &Config) -> usize {
    use iceoryx2::service::internal::ServiceInternal;
    let min_age = cfg.global.creation_timeout / 2;
    let mut broken = Vec::new();
    let _ = Svc::list(cfg, |details| {
        if details.dynamic_details.is_none() {
            broken.push(details.static_details);
        }
        CallbackProgression::Continue
    });
    let description = |hash: &str| {
        let g = &cfg.global;
        PathBuf::from(g.service_dir().to_string())
            .join(format!("{}{hash}{}", g.prefix, g.service.static_config_storage_suffix))
    };
    broken
        .into_iter()
        .filter(|s| {
            std::fs::metadata(description(s.service_hash().as_str()))
                .and_then(|m| m.modified())
                .is_ok_and(|t| t.elapsed().is_ok_and(|age| age > min_age))
        })
        // SAFETY: without its dynamic part no port can be connected to the service, and a
        // creator that is still alive would have added it long ago.
        .filter(|s| unsafe { <Svc as ServiceInternal<Svc>>::__internal_remove_service(s, cfg) }.is_ok())
        .count()
}

/// Whether `path` was last changed longer ago than iceoryx2 gives any creation.
fn older_than_creation(cfg: &Config, path: &FsPath) -> bool {
    let limit = cfg.global.creation_timeout;
    std::fs::metadata(path).and_then(|m| m.modified()).is_ok_and(|t| t.elapsed().is_ok_and(|age| age > limit))
}

/// Whether process `pid` exists.
fn process_alive(pid: i32) -> bool {
    rustix::process::Pid::from_raw(pid).is_some_and(|p| rustix::process::test_kill_process(p).is_ok())
}

/// The node name and process id in an iceoryx2 node details file.
fn node_details(path: &FsPath) -> Option<(String, i32)> {
    let text = std::fs::read_to_string(path).ok()?;
    let table: toml::Table = text.parse().ok()?;
    let name = table.get("name")?.as_str()?.to_string();
    let pid = i32::try_from(table.get("process")?.as_integer()?).ok()?;
    Some((name, pid))
}

/// The names and process ids of the live nodes of this process's domain whose name starts
/// with `prefix`.
pub fn live_nodes(prefix: &str) -> Vec<(String, u32)> {
    config().map(|cfg| live_nodes_in(cfg, prefix)).unwrap_or_default()
}

/// The names and process ids of the live nodes of the domain `cfg` whose name starts with
/// `prefix`.
pub fn live_nodes_in(cfg: &Config, prefix: &str) -> Vec<(String, u32)> {
    let mut found = Vec::new();
    let _ = Node::<Svc>::list(cfg, |state| {
        if let NodeState::Alive(view) = state
            && let Some(details) = view.details()
        {
            let name = details.name().to_string();
            if name.starts_with(prefix) {
                found.push((name, details.process_id().value() as u32));
            }
        }
        CallbackProgression::Continue
    });
    found
}

/// What is left of the nodes of a domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nodes {
    /// No node at all, not even a half-created one's files.
    None,
    /// Some node's process is alive (of any program using the domain).
    Alive,
    /// Only nodes that are dead, being cleaned up or being created: not yet settled.
    Unsettled,
}

/// What is left of the nodes of the domain `cfg`.
pub fn nodes_in(cfg: &Config) -> Nodes {
    let (mut alive, mut other) = (false, false);
    let listed = Node::<Svc>::list(cfg, |state| {
        match state {
            NodeState::Alive(_) => alive = true,
            _ => other = true,
        }
        CallbackProgression::Continue
    });
    if alive {
        return Nodes::Alive;
    }
    // A node being created or removed right now can make the listing fail; a node folder
    // without a listed node is one being created, or the remains of one killed meanwhile.
    if other || listed.is_err() || has_node_files(cfg) { Nodes::Unsettled } else { Nodes::None }
}

/// Whether the domain's `nodes` folder holds any file of the domain (its prefix), directly or
/// in a node's folder.
fn has_node_files(cfg: &Config) -> bool {
    let prefix = cfg.global.prefix.to_string();
    let ours = |dir: &FsPath| {
        std::fs::read_dir(dir)
            .is_ok_and(|d| d.flatten().any(|e| e.file_name().to_string_lossy().starts_with(&prefix)))
    };
    let nodes = nodes_dir(cfg);
    ours(&nodes)
        || std::fs::read_dir(&nodes)
            .is_ok_and(|d| d.flatten().any(|e| e.file_type().is_ok_and(|t| t.is_dir()) && ours(&e.path())))
}

/// [`remove_idle_iceoryx2_files_in`] for this process's domain.
pub fn remove_idle_iceoryx2_files() {
    if let Ok(cfg) = config() {
        remove_idle_iceoryx2_files_in(cfg);
    }
}

/// When no iceoryx2 node is left in the domain `cfg`, removes the files iceoryx2 keeps even
/// after a clean exit (its global management segment in /dev/shm and its empty folders) and the
/// orphans of killed processes, so a finished run leaves nothing behind. Does nothing while
/// any node of the domain, of any program, is alive. Returns whether the domain was idle.
pub fn remove_idle_iceoryx2_files_in(cfg: &Config) -> bool {
    if nodes_in(cfg) != Nodes::None {
        return false;
    }
    // iceoryx2's own removal of the segment every node opens; it must not be in use, which
    // the check above makes sure of.
    // SAFETY: no process uses the domain: it has no node, alive or dead.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Svc>(cfg) };
    remove_orphan_files(cfg);
    remove_empty_dirs(&PathBuf::from(cfg.global.root_path().to_string()));
    true
}

/// Removes every file of the idle domain `cfg`: the connections or data segments a process
/// killed while creating them left in /dev/shm, the static descriptions of services it was
/// creating, and the sockets of its listeners (`<root>/<prefix>*.event`). No node's cleanup
/// knows of these, and iceoryx2 has no function that removes them: a scan by the domain's
/// prefix does, which is safe only because the domain has no node left.
fn remove_orphan_files(cfg: &Config) {
    let prefix = cfg.global.prefix.to_string();
    let root = PathBuf::from(cfg.global.root_path().to_string());
    let services = PathBuf::from(cfg.global.service_dir().to_string());
    for dir in [PathBuf::from("/dev/shm"), services, root] {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let is_file = entry.file_type().is_ok_and(|t| !t.is_dir());
            if entry.file_name().to_string_lossy().starts_with(&prefix) && is_file {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Removes `dir` and its subdirectories if they hold no files.
fn remove_empty_dirs(dir: &FsPath) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                remove_empty_dirs(&entry.path());
            }
        }
    }
    // Fails, harmlessly, if anything is left inside.
    let _ = std::fs::remove_dir(dir);
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
    };

    #[test]
    fn empty_segments_of_the_domain_go_and_sized_or_foreign_ones_stay() {
        let prefix = format!("iox2_unsized{}_", std::process::id());
        let cfg = crate::ipc::domain_config(None, Some(&prefix)).unwrap();
        let shm = FsPath::new("/dev/shm");
        let (empty, sized, foreign) = (
            shm.join(format!("{prefix}a.data")),
            shm.join(format!("{prefix}b.data")),
            shm.join(format!("iox2_other{}_c.data", std::process::id())),
        );
        std::fs::write(&empty, b"").unwrap();
        std::fs::write(&sized, b"x").unwrap();
        std::fs::write(&foreign, b"").unwrap();
        // Just created: waited for until it is old enough, then removed.
        assert_eq!(remove_unsized_shared_memory(&cfg), 1);
        assert!(!empty.exists() && sized.exists() && foreign.exists());
        assert_eq!(remove_unsized_shared_memory(&cfg), 0, "nothing empty is left");
        for f in [sized, foreign] {
            std::fs::remove_file(f).unwrap();
        }
    }

    #[test]
    fn a_service_left_without_its_dynamic_part_is_removed_and_can_be_created_again() {
        let pid = std::process::id();
        let prefix = format!("iox2_nodyn{pid}_");
        let root = std::env::temp_dir().join(format!("acrl-nodyn-{pid}"));
        let mut cfg = crate::ipc::domain_config(root.to_str(), Some(&prefix)).unwrap();
        // No waiting for a creation: the service below is broken from the start.
        cfg.global.creation_timeout = Duration::ZERO;
        let node = |name: &str| {
            NodeBuilder::new().name(&NodeName::new(name).unwrap()).config(&cfg).create::<Svc>().unwrap()
        };
        let name = ServiceName::new("broken").unwrap();
        let (creator, opener) = (node("creator"), node("opener"));
        let created = creator.service_builder(&name).publish_subscribe::<u64>().create().unwrap();
        // What a creator killed between the description and the dynamic part leaves.
        let dynamic_suffix = cfg.global.service.dynamic_config_storage_suffix.to_string();
        let dynamic: Vec<_> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with(&prefix) && n.ends_with(&dynamic_suffix))
            .collect();
        assert_eq!(dynamic.len(), 1, "one dynamic part: {dynamic:?}");
        std::fs::remove_file(FsPath::new("/dev/shm").join(&dynamic[0])).unwrap();
        let open = || opener.service_builder(&name).publish_subscribe::<u64>().open_or_create();
        assert!(matches!(
            open(),
            Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::HangsInCreation
            ))
        ));
        assert_eq!(remove_services_without_dynamic_part(&cfg), 1);
        let reopened = open().expect("created again");
        assert_eq!(remove_services_without_dynamic_part(&cfg), 0, "a whole service stays");
        drop((reopened, created, opener, creator));
        assert!(remove_idle_iceoryx2_files_in(&cfg), "no node is left");
        let left: Vec<_> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .collect();
        let _ = std::fs::remove_dir_all(&root);
        assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    }
}
