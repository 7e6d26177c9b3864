//! The SQLite database: one writer connection, a pool of readers, migrations at start-up.
//!
//! SQLite allows one writer at a time. Every write goes through the single-connection writer
//! pool and starts with `BEGIN IMMEDIATE`, so a transaction never has to upgrade a read lock
//! into a write lock (which fails with SQLITE_BUSY at once). Readers run concurrently in WAL
//! mode and see the last committed state.

use std::path::Path;
use std::str::FromStr;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Sqlite, SqlitePool, Transaction};

/// How much of the file a read connection maps (SQLite caps it at its compile-time maximum).
const READER_MMAP_BYTES: u64 = 1 << 32;

/// The two pools of one database file.
#[derive(Clone)]
pub struct Db {
    /// Exactly one connection: all writes, serialised.
    pub writer: SqlitePool,
    /// Read-only connections for queries that change nothing.
    pub reader: SqlitePool,
}

impl Db {
    /// Open (creating if missing) the database at `path`, apply WAL, synchronous=NORMAL,
    /// foreign keys and a busy timeout, and run the migrations.
    pub async fn open(path: &Path, readers: u32) -> Result<Db, sqlx::Error> {
        let base = SqliteConnectOptions::from_str("sqlite:")?
            .filename(path)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .min_connections(1)
            .test_before_acquire(false)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(base.clone().create_if_missing(true))
            .await?;
        sqlx::migrate!("../migrations").run(&writer).await?;
        let reader = SqlitePoolOptions::new()
            .max_connections(readers.max(1))
            .test_before_acquire(false)
            .acquire_timeout(Duration::from_secs(30))
            // Memory-mapped reads: the statistics read every point's value lists (tens of MB
            // for a sweep of a million results), and without a mapping each overflow page is a
            // read() call into a private page cache too small to keep them.
            .connect_with(
                base.read_only(true)
                    .pragma("mmap_size", READER_MMAP_BYTES.to_string()),
            )
            .await?;
        Ok(Db { writer, reader })
    }

    /// Start a write transaction that holds SQLite's write lock from its first statement.
    pub async fn begin_write(&self) -> Result<Transaction<'static, Sqlite>, sqlx::Error> {
        self.writer.begin_with("BEGIN IMMEDIATE").await
    }

    /// Close both pools (checkpointing the WAL as the last connection goes).
    pub async fn close(&self) {
        self.reader.close().await;
        self.writer.close().await;
    }
}

/// Milliseconds since the Unix epoch, the unit of every time column.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// Format epoch milliseconds as RFC 3339 UTC with millisecond precision
/// (`2026-12-12T01:02:03.456Z`). Civil-from-days after H. Hinnant's date algorithms.
pub fn rfc3339(ms: i64) -> String {
    let secs = ms.div_euclid(1000);
    let milli = ms.rem_euclid(1000);
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{milli:03}Z",
        sod / 3600,
        (sod / 60) % 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_matches_known_instants() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000Z");
        // 2000-02-29T12:34:56.789Z (a leap day in a century leap year).
        assert_eq!(rfc3339(951_827_696_789), "2000-02-29T12:34:56.789Z");
        // 2026-12-12T01:35:48Z
        assert_eq!(rfc3339(1_797_039_348_000), "2026-12-12T01:35:48.000Z");
    }
}
