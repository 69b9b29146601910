//! The episode file: schema, migration, refusals, round trips, durability.

use std::path::{Path, PathBuf};

use rusqlite::Connection;
use spoac_episodes::{
    APPLICATION_ID, Episode, EpisodeError, EpisodeStore, Filter, MIGRATIONS, Outcome, SCHEMA_VERSION,
};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-episodes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn full_episode(instance_id: u64) -> Episode {
    Episode {
        run: "kitchen@2026-12-23T10:00:00Z".into(),
        task: Some(3),
        goal: Some("K(objLocation(cup, Sideboard))".into()),
        instance_id,
        oac: "grasp".into(),
        params: vec!["cup".into(), "Sideboard".into(), "leftHand".into()],
        action: Some("Grasp".into()),
        rule: Some(2),
        hand: Some("leftHand".into()),
        object: Some("cup".into()),
        object_class: Some("cup".into()),
        object_size: Some([0.08, 0.08, 0.12]),
        object_location: Some("Sideboard".into()),
        start_tick: Some(100),
        end_tick: 160,
        outcome: Outcome::Failed,
        reason: Some("object-slipped".into()),
        previous_oac: Some("move".into()),
        previous_outcome: Some(Outcome::Finished),
    }
}

fn all(store: &EpisodeStore) -> Vec<Episode> {
    let mut out = Vec::new();
    store.for_each(&Filter::default(), None, |e| out.push(e)).unwrap();
    out
}

#[test]
fn a_new_file_gets_the_schema_and_round_trips_every_field() {
    let dir = temp_dir("roundtrip");
    let path = dir.join("e.sqlite");
    let mut store = EpisodeStore::open(&path).unwrap();
    assert_eq!(store.schema_version().unwrap(), SCHEMA_VERSION);
    let mut bare = Episode::new("kitchen@1", 9, "look-around", &[], 7, Outcome::Stopped);
    bare.reason = Some("aborted".into());
    store.insert(&[full_episode(1), bare.clone()]).unwrap();
    drop(store);
    let store = EpisodeStore::open_read_only(&path).unwrap();
    assert_eq!(all(&store), vec![full_episode(1), bare]);
    assert_eq!(store.count(&Filter { oac: Some("grasp".into()), ..Filter::default() }).unwrap(), 1);
    assert_eq!(store.last_run().unwrap().as_deref(), Some("kitchen@1"));
}

#[test]
fn any_sqlite_tool_reads_the_file() {
    let dir = temp_dir("plain");
    let path = dir.join("e.sqlite");
    EpisodeStore::open(&path).unwrap().insert(&[full_episode(1), full_episode(2)]).unwrap();
    let plain = Connection::open(&path).unwrap();
    let (oac, hand, outcome): (String, String, String) = plain
        .query_row("SELECT oac, hand, outcome FROM episodes WHERE instance_id = 2", [], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?))
        })
        .unwrap();
    assert_eq!((oac.as_str(), hand.as_str(), outcome.as_str()), ("grasp", "leftHand", "failed"));
    let width: f64 =
        plain.query_row("SELECT json_extract(object_size, '$[0]') FROM episodes LIMIT 1", [], |r| r.get(0)).unwrap();
    assert!((width - 0.08).abs() < 1e-6);
}

#[test]
fn limit_keeps_the_newest_in_order() {
    let dir = temp_dir("limit");
    let mut store = EpisodeStore::open(&dir.join("e.sqlite")).unwrap();
    let episodes: Vec<Episode> = (1..=10).map(full_episode).collect();
    store.insert(&episodes).unwrap();
    let mut ids = Vec::new();
    store.for_each(&Filter::default(), Some(3), |e| ids.push(e.instance_id)).unwrap();
    assert_eq!(ids, vec![8, 9, 10]);
}

fn raw(path: &Path, sql: &str) {
    Connection::open(path).unwrap().execute_batch(sql).unwrap();
}

#[test]
fn a_file_of_a_newer_schema_is_refused_and_left_alone() {
    let dir = temp_dir("newer");
    let path = dir.join("e.sqlite");
    EpisodeStore::open(&path).unwrap().insert(&[full_episode(1)]).unwrap();
    raw(&path, &format!("PRAGMA user_version = {}", SCHEMA_VERSION + 1));
    let error = EpisodeStore::open(&path).unwrap_err();
    assert!(matches!(error, EpisodeError::NewerSchema { found, .. } if found == SCHEMA_VERSION + 1), "{error:?}");
    let text = error.to_string();
    assert!(text.contains("e.sqlite") && text.contains(&format!("schema version {}", SCHEMA_VERSION + 1)), "{text}");
    // Nothing was changed: the row is still there.
    let n: i64 = Connection::open(&path).unwrap().query_row("SELECT count(*) FROM episodes", [], |r| r.get(0)).unwrap();
    assert_eq!(n, 1);
}

#[test]
fn an_older_schema_is_migrated_in_place() {
    // Version 0 with our application id: a file created and never filled
    // (e.g. the LTM was killed between the two pragmas of another version).
    let dir = temp_dir("migrate");
    let path = dir.join("e.sqlite");
    raw(&path, &format!("PRAGMA application_id = {APPLICATION_ID}; PRAGMA user_version = 0;"));
    let read_only = EpisodeStore::open_read_only(&path).unwrap_err();
    assert!(matches!(read_only, EpisodeError::NeedsMigration { found: 0, .. }), "{read_only:?}");
    let mut store = EpisodeStore::open(&path).unwrap();
    assert_eq!(store.schema_version().unwrap(), MIGRATIONS.len() as u32);
    store.insert(&[full_episode(1)]).unwrap();
    assert_eq!(all(&store).len(), 1);
}

#[test]
fn another_applications_database_is_refused() {
    let dir = temp_dir("foreign");
    let path = dir.join("notes.sqlite");
    raw(&path, "CREATE TABLE notes (text TEXT); INSERT INTO notes VALUES ('keep me');");
    let error = EpisodeStore::open(&path).unwrap_err();
    assert!(matches!(error, EpisodeError::NotEpisodes { found: 0, .. }), "{error:?}");
    assert!(error.to_string().contains("not a SPOAC episode file"), "{error}");
    let kept: String = Connection::open(&path).unwrap().query_row("SELECT text FROM notes", [], |r| r.get(0)).unwrap();
    assert_eq!(kept, "keep me");
}

#[test]
fn a_file_that_is_not_a_database_is_reported_as_such() {
    let dir = temp_dir("corrupt");
    let path = dir.join("e.sqlite");
    std::fs::write(&path, b"this is a text file, not SQLite, and it is long enough to have a header......").unwrap();
    let error = EpisodeStore::open(&path).unwrap_err();
    assert!(matches!(error, EpisodeError::Corrupt { .. }), "{error:?}");
    assert!(error.to_string().contains("is not a database or is damaged"), "{error}");
}

#[test]
fn a_locked_file_is_reported_as_locked() {
    let dir = temp_dir("locked");
    let path = dir.join("e.sqlite");
    EpisodeStore::open(&path).unwrap();
    let holder = Connection::open(&path).unwrap();
    holder.execute_batch("BEGIN EXCLUSIVE").unwrap();
    let mut store = EpisodeStore::open_with(&path, std::time::Duration::from_millis(50), false)
        .expect("opening reads the header only; WAL readers are not blocked");
    let error = store.insert(&[full_episode(1)]).unwrap_err();
    assert!(matches!(error, EpisodeError::Locked { .. }), "{error:?}");
    holder.execute_batch("COMMIT").unwrap();
    store.insert(&[full_episode(1)]).unwrap();
    assert_eq!(all(&store).len(), 1);
}

#[test]
fn a_hand_edited_row_that_does_not_read_back_names_its_id() {
    let dir = temp_dir("badrow");
    let path = dir.join("e.sqlite");
    EpisodeStore::open(&path).unwrap().insert(&[full_episode(1), full_episode(2)]).unwrap();
    raw(&path, "UPDATE episodes SET object_size = '[1, 2' WHERE instance_id = 2");
    let store = EpisodeStore::open(&path).unwrap();
    let error = store.for_each(&Filter::default(), None, |_| {}).unwrap_err();
    assert!(matches!(error, EpisodeError::BadRow { id: 2, .. }), "{error:?}");
    assert!(error.to_string().contains("episode 2: object_size"), "{error}");
    // The CHECK constraint keeps an unknown outcome out in the first place.
    let refused = Connection::open(&path).unwrap().execute_batch("UPDATE episodes SET outcome = 'meh' WHERE id = 1");
    assert!(refused.is_err());
}
