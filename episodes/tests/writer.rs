//! The writer thread and the file under failures: a full buffer, a file that
//! cannot be opened, and the writing process killed with SIGKILL.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rusqlite::Connection;
use spoac_episodes::{EPISODE_BUFFER, Episode, EpisodeStore, EpisodeWriter, Filter, Outcome, RETRY_INTERVAL};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-writer-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn episode(id: u64) -> Episode {
    Episode::new("writer-test", id, "grasp", &["cup", "Sideboard", "rightHand"], id, Outcome::Finished)
}

#[test]
fn everything_recorded_is_committed_by_finish() {
    let dir = temp_dir("commit");
    let path = dir.join("e.sqlite");
    let writer = EpisodeWriter::start(&path, None).unwrap();
    for id in 1..=500 {
        assert!(writer.record(episode(id)));
    }
    let stats = writer.finish();
    assert_eq!((stats.recorded, stats.committed, stats.lost, stats.failures), (500, 500, 0, 0), "{stats}");
    let store = EpisodeStore::open(&path).unwrap();
    assert_eq!(store.count(&Filter::default()).unwrap(), 500);
}

#[test]
fn a_file_that_fails_loses_only_what_does_not_fit_and_is_written_once_it_works() {
    let dir = temp_dir("fails");
    let path = dir.join("e.sqlite");
    // Someone else's database at that path: the writer must not touch it.
    Connection::open(&path).unwrap().execute_batch("CREATE TABLE notes (text TEXT)").unwrap();
    let writer = EpisodeWriter::start(&path, None).unwrap();
    let total = EPISODE_BUFFER as u64 * 2;
    let accepted = (1..=total).filter(|&id| writer.record(episode(id))).count() as u64;
    assert!(accepted < total, "a failing file fills the buffer");
    let deadline = Instant::now() + Duration::from_secs(20);
    while writer.stats().failures == 0 {
        assert!(Instant::now() < deadline, "the writer never tried the file");
        std::thread::sleep(Duration::from_millis(20));
    }
    let stats = writer.stats();
    assert_eq!(stats.committed, 0);
    assert_eq!(stats.lost, total - accepted, "{stats}");
    assert!(stats.last_error.as_deref().unwrap_or_default().contains("not a SPOAC episode file"), "{stats}");
    // The file is moved away; the writer's next try creates a new one.
    std::fs::rename(&path, dir.join("notes.sqlite")).unwrap();
    std::thread::sleep(RETRY_INTERVAL * 2);
    let stats = writer.finish();
    assert_eq!(stats.committed, accepted, "{stats}");
    assert_eq!(stats.committed + stats.lost, total);
    assert_eq!(EpisodeStore::open(&path).unwrap().count(&Filter::default()).unwrap(), accepted);
}

const CHILD_ENV: &str = "SPOAC_EPISODES_KILL_CHILD";
const BATCH: u64 = 10;

/// Not a test on its own: the child of `a_killed_writer_loses_no_committed_episode`.
#[test]
fn kill_child() {
    let Ok(path) = std::env::var(CHILD_ENV) else { return };
    let mut store = EpisodeStore::open(PathBuf::from(path).as_path()).unwrap();
    let mut id = 0;
    loop {
        let batch: Vec<Episode> = (0..BATCH).map(|i| episode(id + i)).collect();
        store.insert(&batch).unwrap();
        id += BATCH;
        println!("committed {id}");
    }
}

#[test]
fn a_killed_writer_loses_no_committed_episode() {
    let dir = temp_dir("kill");
    let path = dir.join("e.sqlite");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "kill_child", "--nocapture", "--test-threads", "1"])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut confirmed = 0;
    while confirmed < 2_000 {
        let line = lines.next().expect("the child writes").unwrap();
        if let Some(n) = line.strip_prefix("committed ") {
            confirmed = n.parse().unwrap();
        }
    }
    // SIGKILL while it is in the middle of its next transactions.
    child.kill().unwrap();
    child.wait().unwrap();
    let plain = Connection::open(&path).unwrap();
    let check: String = plain.query_row("PRAGMA integrity_check", [], |r| r.get(0)).unwrap();
    assert_eq!(check, "ok");
    let stored = EpisodeStore::open(&path).unwrap().count(&Filter::default()).unwrap();
    assert!(stored >= confirmed, "{stored} stored, {confirmed} confirmed committed");
    assert_eq!(stored % BATCH, 0, "a transaction is all or nothing");
}

#[test]
fn finishing_with_a_full_buffer_and_a_failing_file_ends_and_counts_the_loss() {
    let dir = temp_dir("finish-failing");
    let path = dir.join("e.sqlite");
    Connection::open(&path).unwrap().execute_batch("CREATE TABLE notes (text TEXT)").unwrap();
    let writer = EpisodeWriter::start(&path, None).unwrap();
    let total = EPISODE_BUFFER as u64 + 300;
    for id in 1..=total {
        writer.record(episode(id));
    }
    // More than a batch waits in the writer; it must still stop (after one more try).
    let (done, finished) = std::sync::mpsc::channel();
    std::thread::spawn(move || done.send(writer.finish()).unwrap());
    let stats = finished.recv_timeout(Duration::from_secs(30)).expect("finish() returned");
    assert_eq!(stats.committed, 0, "{stats}");
    assert_eq!(stats.lost, total, "{stats}");
}
