//! Episode write cost and statistics query time over 10⁵ episodes.
//!
//! Each measurement has its floor beside it, measured in the same run:
//! * `write/episodes` commits 256 full episodes in one transaction;
//!   `write/json-blobs` commits the same episodes as one JSON text each into a
//!   table with no columns to bind, no constraints and no index (what SQLite
//!   itself costs for those bytes on this disk).
//! * `read/stats` computes every statistic over 10⁵ episodes; `read/scan`
//!   only reads them back ([`EpisodeStore::for_each`]).
#![allow(missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rusqlite::Connection;
use spoac_episodes::{Episode, EpisodeStore, Filter, Outcome, stats};

const BATCH: u64 = 256;
const STORED: u64 = 100_000;

fn episode(id: u64) -> Episode {
    let hands = ["leftHand", "rightHand"];
    let oacs = ["grasp", "put-down", "move", "open-complete", "close"];
    let hand = hands[(id % 2) as usize];
    let oac = oacs[(id % 5) as usize];
    let mut e = Episode::new("bench@1", id, oac, &["cup", "Sideboard", hand], 1_000 + id, Outcome::Finished);
    if id.is_multiple_of(7) {
        e.outcome = Outcome::Failed;
        e.reason = Some("object-slipped".into());
    }
    e.task = Some((id / 20) as u32);
    e.goal = Some("K(objLocation(cup, Sideboard))".into());
    e.action = Some("Grasp".into());
    e.rule = Some((id % 3) as u16);
    e.hand = Some(hand.into());
    e.object = Some("cup".into());
    e.object_class = Some("cup".into());
    e.object_size = Some([0.08, 0.08, 0.12]);
    e.object_location = Some("Sideboard".into());
    e.start_tick = Some(1_000 + id - 40 - id % 30);
    e.previous_oac = Some(oacs[((id + 4) % 5) as usize].into());
    e.previous_outcome = Some(Outcome::Finished);
    e
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("spoac-episodes-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    let mut write = c.benchmark_group("write");
    let mut store = EpisodeStore::open(&dir.join("write.sqlite")).unwrap();
    let batch: Vec<Episode> = (0..BATCH).map(episode).collect();
    write.bench_function("episodes", |b| b.iter(|| store.insert(&batch).unwrap()));
    // The floor: the same episodes as one JSON text each, in a table with no
    // columns to bind, no constraints and no index.
    let mut bare = Connection::open(dir.join("bare.sqlite")).unwrap();
    bare.execute_batch("PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; CREATE TABLE t (json TEXT)").unwrap();
    let blobs: Vec<String> = batch.iter().map(|e| serde_json::to_string(e).unwrap()).collect();
    write.bench_function("json-blobs", |b| {
        b.iter(|| {
            let tx = bare.transaction().unwrap();
            {
                let mut s = tx.prepare_cached("INSERT INTO t (json) VALUES (?1)").unwrap();
                for blob in &blobs {
                    s.execute([blob]).unwrap();
                }
            }
            tx.commit().unwrap();
        })
    });
    write.finish();

    let path = dir.join("read.sqlite");
    let mut store = EpisodeStore::open(&path).unwrap();
    let all: Vec<Episode> = (0..STORED).map(episode).collect();
    for chunk in all.chunks(10_000) {
        store.insert(chunk).unwrap();
    }
    let mut read = c.benchmark_group("read");
    read.sample_size(20);
    read.bench_function("stats", |b| {
        b.iter_batched(|| (), |()| stats(&store, &Filter::default()).unwrap(), BatchSize::SmallInput)
    });
    read.bench_function("scan", |b| {
        b.iter(|| {
            let mut n = 0u64;
            store.for_each(&Filter::default(), None, |_| n += 1).unwrap();
            n
        })
    });
    read.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
