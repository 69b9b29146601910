//! The episode file: an SQLite database with a versioned schema.
//!
//! The file is marked as SPOAC's with `PRAGMA application_id` ([`APPLICATION_ID`])
//! and carries its schema version in `PRAGMA user_version`. Opening a file
//! * that is new or empty creates the schema;
//! * of an older version applies the [`MIGRATIONS`] in order, in one transaction;
//! * of a newer version, of another application, or that is not a database at
//!   all is refused with an [`EpisodeError`] that names the file and says why.
//!
//! The database runs in WAL mode with `synchronous = NORMAL`: a committed
//! transaction survives the process being killed (`kill -9`); only a power loss
//! can take the last transactions back.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::{Connection, ErrorCode, OpenFlags, OptionalExtension, TransactionBehavior, params};

use crate::episode::{Episode, Outcome};

/// `PRAGMA application_id` of an episode file ("SPOE").
pub const APPLICATION_ID: i32 = 0x5350_4F45;

/// The schema steps: `MIGRATIONS[v]` takes a file from version `v` to `v + 1`.
/// Version 0 is an empty file. Append only: a released step never changes.
pub const MIGRATIONS: &[&str] = &[
    // v1: one row per OAC instance that ended.
    "CREATE TABLE episodes (
        id               INTEGER PRIMARY KEY,
        run              TEXT    NOT NULL,
        task             INTEGER,
        goal             TEXT,
        instance_id      INTEGER NOT NULL,
        oac              TEXT    NOT NULL,
        params           TEXT    NOT NULL,
        action           TEXT,
        rule             INTEGER,
        hand             TEXT,
        object           TEXT,
        object_class     TEXT,
        object_size      TEXT,
        object_location  TEXT,
        start_tick       INTEGER,
        end_tick         INTEGER NOT NULL,
        outcome          TEXT    NOT NULL CHECK (outcome IN ('finished', 'failed', 'stopped')),
        reason           TEXT,
        previous_oac     TEXT,
        previous_outcome TEXT    CHECK (previous_outcome IN ('finished', 'failed', 'stopped'))
    );
    CREATE INDEX episodes_by_oac ON episodes (oac, object_class, hand);
    CREATE INDEX episodes_by_run ON episodes (run, id);",
];

/// The schema version this build writes and reads.
pub const SCHEMA_VERSION: u32 = MIGRATIONS.len() as u32;

/// How long a statement waits for another connection's lock before it fails
/// with [`EpisodeError::Locked`].
pub const DEFAULT_BUSY_TIMEOUT: Duration = Duration::from_secs(2);

/// What went wrong with an episode file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The file was written by a newer SPOAC.
    #[error(
        "episode database {}: schema version {found}, but this build knows versions up to {SCHEMA_VERSION}; \
         use a newer spoac or another file",
        path.display()
    )]
    NewerSchema {
        /// The file.
        path: PathBuf,
        /// Its `user_version`.
        found: u32,
    },
    /// A read-only open of a file of an older schema.
    #[error(
        "episode database {}: schema version {found} must be migrated to {SCHEMA_VERSION} first; open it once \
         for writing (the LTM does when it starts with --episodes)",
        path.display()
    )]
    NeedsMigration {
        /// The file.
        path: PathBuf,
        /// Its `user_version`.
        found: u32,
    },
    /// The file is an SQLite database of something else.
    #[error(
        "{} is an SQLite database but not a SPOAC episode file (application id {found:#x}, expected {APPLICATION_ID:#x})",
        path.display()
    )]
    NotEpisodes {
        /// The file.
        path: PathBuf,
        /// Its `application_id`.
        found: i32,
    },
    /// The file is not an SQLite database, or is damaged.
    #[error("episode database {} is not a database or is damaged: {source}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// SQLite's error.
        #[source]
        source: rusqlite::Error,
    },
    /// Another connection holds a lock longer than the busy timeout.
    #[error("episode database {} is locked by another process", path.display())]
    Locked {
        /// The file.
        path: PathBuf,
    },
    /// A stored row does not read back (a hand-edited file).
    #[error("episode database {}, episode {id}: {what}", path.display())]
    BadRow {
        /// The file.
        path: PathBuf,
        /// The row's `id`.
        id: i64,
        /// What is wrong with it.
        what: String,
    },
    /// Any other SQLite failure.
    #[error("episode database {}: {source}", path.display())]
    Sqlite {
        /// The file.
        path: PathBuf,
        /// SQLite's error.
        #[source]
        source: rusqlite::Error,
    },
}

impl EpisodeError {
    fn from_sqlite(path: &Path, source: rusqlite::Error) -> EpisodeError {
        let path = path.to_path_buf();
        match source.sqlite_error_code() {
            Some(ErrorCode::NotADatabase | ErrorCode::DatabaseCorrupt) => EpisodeError::Corrupt { path, source },
            Some(ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked) => EpisodeError::Locked { path },
            _ => EpisodeError::Sqlite { path, source },
        }
    }
}

/// Which episodes a query reads.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Filter {
    /// Only this run.
    pub run: Option<String>,
    /// Only this OAC.
    pub oac: Option<String>,
}

/// An open episode file.
#[derive(Debug)]
pub struct EpisodeStore {
    connection: Connection,
    path: PathBuf,
}

impl EpisodeStore {
    /// Opens (or creates) `path`, migrating an older schema.
    pub fn open(path: &Path) -> Result<EpisodeStore, EpisodeError> {
        EpisodeStore::open_with(path, DEFAULT_BUSY_TIMEOUT, false)
    }

    /// Opens an existing file without writing to it (no migration: an older
    /// schema is read as it is only if it is the current one).
    pub fn open_read_only(path: &Path) -> Result<EpisodeStore, EpisodeError> {
        EpisodeStore::open_with(path, DEFAULT_BUSY_TIMEOUT, true)
    }

    /// [`EpisodeStore::open`] with a busy timeout of its own.
    pub fn open_with(path: &Path, busy_timeout: Duration, read_only: bool) -> Result<EpisodeStore, EpisodeError> {
        let err = |e| EpisodeError::from_sqlite(path, e);
        let flags = if read_only {
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX
        } else {
            OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_CREATE | OpenFlags::SQLITE_OPEN_NO_MUTEX
        };
        let connection = Connection::open_with_flags(path, flags).map_err(err)?;
        connection.busy_timeout(busy_timeout).map_err(err)?;
        let mut store = EpisodeStore { connection, path: path.to_path_buf() };
        store.check_and_migrate(read_only)?;
        Ok(store)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn err(&self, e: rusqlite::Error) -> EpisodeError {
        EpisodeError::from_sqlite(&self.path, e)
    }

    fn check_and_migrate(&mut self, read_only: bool) -> Result<(), EpisodeError> {
        // The first read of the header is where a file that is no database fails.
        let application_id: i32 =
            self.connection.pragma_query_value(None, "application_id", |r| r.get(0)).map_err(|e| self.err(e))?;
        let version: u32 =
            self.connection.pragma_query_value(None, "user_version", |r| r.get(0)).map_err(|e| self.err(e))?;
        let tables: i64 = self
            .connection
            .query_row("SELECT count(*) FROM sqlite_schema WHERE type = 'table'", [], |r| r.get(0))
            .map_err(|e| self.err(e))?;
        let fresh = application_id == 0 && version == 0 && tables == 0;
        if !fresh && application_id != APPLICATION_ID {
            return Err(EpisodeError::NotEpisodes { path: self.path.clone(), found: application_id });
        }
        if version > SCHEMA_VERSION {
            return Err(EpisodeError::NewerSchema { path: self.path.clone(), found: version });
        }
        if read_only {
            if version < SCHEMA_VERSION {
                return Err(EpisodeError::NeedsMigration { path: self.path.clone(), found: version });
            }
            return Ok(());
        }
        // WAL: readers (`spoac episodes stats`) never block the writer.
        let _: String = self
            .connection
            .pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get(0))
            .map_err(|e| self.err(e))?;
        self.connection.pragma_update(None, "synchronous", "NORMAL").map_err(|e| self.err(e))?;
        if version < SCHEMA_VERSION {
            // IMMEDIATE: two processes opening a new file migrate one after the
            // other, and the second reads the version the first left.
            let tx = self
                .connection
                .transaction_with_behavior(TransactionBehavior::Immediate)
                .map_err(|e| EpisodeError::from_sqlite(&self.path, e))?;
            let version: u32 = tx
                .pragma_query_value(None, "user_version", |r| r.get(0))
                .map_err(|e| EpisodeError::from_sqlite(&self.path, e))?;
            if version >= SCHEMA_VERSION {
                return tx.commit().map_err(|e| EpisodeError::from_sqlite(&self.path, e));
            }
            for step in &MIGRATIONS[version as usize..] {
                tx.execute_batch(step).map_err(|e| EpisodeError::from_sqlite(&self.path, e))?;
            }
            tx.pragma_update(None, "application_id", APPLICATION_ID)
                .map_err(|e| EpisodeError::from_sqlite(&self.path, e))?;
            tx.pragma_update(None, "user_version", SCHEMA_VERSION)
                .map_err(|e| EpisodeError::from_sqlite(&self.path, e))?;
            tx.commit().map_err(|e| EpisodeError::from_sqlite(&self.path, e))?;
        }
        Ok(())
    }

    /// The file's schema version (after opening: [`SCHEMA_VERSION`]).
    pub fn schema_version(&self) -> Result<u32, EpisodeError> {
        self.connection.pragma_query_value(None, "user_version", |r| r.get(0)).map_err(|e| self.err(e))
    }

    /// Writes `episodes` in one transaction: all of them or, on an error, none.
    pub fn insert(&mut self, episodes: &[Episode]) -> Result<(), EpisodeError> {
        let path = self.path.clone();
        let err = |e| EpisodeError::from_sqlite(&path, e);
        let tx = self.connection.transaction().map_err(err)?;
        {
            let mut statement = tx
                .prepare_cached(
                    "INSERT INTO episodes (run, task, goal, instance_id, oac, params, action, rule, hand, object,
                         object_class, object_size, object_location, start_tick, end_tick, outcome, reason,
                         previous_oac, previous_outcome)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19)",
                )
                .map_err(err)?;
            for e in episodes {
                let size = e.object_size.map(|s| serde_json::to_string(&s).unwrap_or_default());
                statement
                    .execute(params![
                        e.run,
                        e.task,
                        e.goal,
                        e.instance_id as i64,
                        e.oac,
                        e.params.join(", "),
                        e.action,
                        e.rule,
                        e.hand,
                        e.object,
                        e.object_class,
                        size,
                        e.object_location,
                        e.start_tick.map(|t| t as i64),
                        e.end_tick as i64,
                        e.outcome.as_str(),
                        e.reason,
                        e.previous_oac,
                        e.previous_outcome.map(Outcome::as_str),
                    ])
                    .map_err(err)?;
            }
        }
        tx.commit().map_err(err)
    }

    /// How many episodes match `filter`.
    pub fn count(&self, filter: &Filter) -> Result<u64, EpisodeError> {
        let n: i64 = self
            .connection
            .query_row(
                "SELECT count(*) FROM episodes WHERE (?1 IS NULL OR run = ?1) AND (?2 IS NULL OR oac = ?2)",
                params![filter.run, filter.oac],
                |r| r.get(0),
            )
            .map_err(|e| self.err(e))?;
        Ok(n as u64)
    }

    /// The newest run in the file, if any.
    pub fn last_run(&self) -> Result<Option<String>, EpisodeError> {
        self.connection
            .query_row("SELECT run FROM episodes ORDER BY id DESC LIMIT 1", [], |r| r.get(0))
            .optional()
            .map_err(|e| self.err(e))
    }

    /// Calls `each` for every episode matching `filter`, oldest first, and at
    /// most `limit` of the newest if a limit is given.
    pub fn for_each(
        &self,
        filter: &Filter,
        limit: Option<u64>,
        mut each: impl FnMut(Episode),
    ) -> Result<(), EpisodeError> {
        const COLUMNS: &str = "id, run, task, goal, instance_id, oac, params, action, rule, hand, object, \
             object_class, object_size, object_location, start_tick, end_tick, outcome, reason, previous_oac, \
             previous_outcome";
        const WHERE: &str = "(?1 IS NULL OR run = ?1) AND (?2 IS NULL OR oac = ?2)";
        // Everything: one pass in id order. The newest N: those, then in id order.
        let sql = match limit {
            None => format!("SELECT {COLUMNS} FROM episodes WHERE {WHERE} ORDER BY id"),
            Some(_) => format!(
                "SELECT * FROM (SELECT {COLUMNS} FROM episodes WHERE {WHERE} ORDER BY id DESC LIMIT ?3) ORDER BY id"
            ),
        };
        let mut statement = self.connection.prepare(&sql).map_err(|e| self.err(e))?;
        let mut rows = match limit {
            None => statement.query(params![filter.run, filter.oac]),
            Some(l) => statement.query(params![filter.run, filter.oac, l.min(i64::MAX as u64) as i64]),
        }
        .map_err(|e| self.err(e))?;
        while let Some(row) = rows.next().map_err(|e| self.err(e))? {
            each(self.read_row(row)?);
        }
        Ok(())
    }

    fn read_row(&self, row: &rusqlite::Row<'_>) -> Result<Episode, EpisodeError> {
        let err = |e| EpisodeError::from_sqlite(&self.path, e);
        let id: i64 = row.get(0).map_err(err)?;
        let bad = |what: String| EpisodeError::BadRow { path: self.path.clone(), id, what };
        let outcome_text: String = row.get(16).map_err(err)?;
        let outcome = Outcome::parse(&outcome_text).ok_or_else(|| bad(format!("unknown outcome `{outcome_text}`")))?;
        let previous_outcome = match row.get::<_, Option<String>>(19).map_err(err)? {
            None => None,
            Some(text) => Some(Outcome::parse(&text).ok_or_else(|| bad(format!("unknown previous outcome `{text}`")))?),
        };
        let object_size = match row.get::<_, Option<String>>(12).map_err(err)? {
            None => None,
            Some(text) => Some(
                serde_json::from_str(&text).map_err(|e| bad(format!("object_size `{text}` is not [x, y, z]: {e}")))?,
            ),
        };
        let params: String = row.get(6).map_err(err)?;
        let rule: Option<i64> = row.get(8).map_err(err)?;
        let rule = match rule {
            None => None,
            Some(r) => Some(u16::try_from(r).map_err(|_| bad(format!("rule {r} is not a rule index")))?),
        };
        let tick = |i: usize| -> Result<Option<u64>, EpisodeError> {
            match row.get::<_, Option<i64>>(i).map_err(err)? {
                None => Ok(None),
                Some(t) => u64::try_from(t).map(Some).map_err(|_| bad(format!("negative tick {t}"))),
            }
        };
        let instance_id: i64 = row.get(4).map_err(err)?;
        Ok(Episode {
            run: row.get(1).map_err(err)?,
            task: row.get(2).map_err(err)?,
            goal: row.get(3).map_err(err)?,
            instance_id: instance_id as u64,
            oac: row.get(5).map_err(err)?,
            params: if params.is_empty() { Vec::new() } else { params.split(", ").map(str::to_owned).collect() },
            action: row.get(7).map_err(err)?,
            rule,
            hand: row.get(9).map_err(err)?,
            object: row.get(10).map_err(err)?,
            object_class: row.get(11).map_err(err)?,
            object_size,
            object_location: row.get(13).map_err(err)?,
            start_tick: tick(14)?,
            end_tick: tick(15)?.ok_or_else(|| bad("no end tick".to_owned()))?,
            outcome,
            reason: row.get(17).map_err(err)?,
            previous_oac: row.get(18).map_err(err)?,
            previous_outcome,
        })
    }
}
