//! Group commit: the queue's hot writes (claim, heartbeat, result, fail, and the reaper's) go
//! to one task that runs whatever has queued up, up to [`MAX_BATCH`] operations, inside one
//! `BEGIN IMMEDIATE` transaction on the writer connection, commits once, and only then answers
//! each caller. Refusals (stale token, cancelled sweep, wrong realization) are answers, not
//! errors: those operations write nothing and the batch goes on.
//!
//! An operation that fails with a database error must not take the others with it, nor leave
//! half its writes behind. Savepoints around every operation would cost two statements each, so
//! the batch is optimistic instead: on an error the whole transaction is rolled back, the
//! failing operation is answered with its error, and the rest of the batch runs again from the
//! start in a fresh transaction. Operations are therefore `Fn`: they may run more than once,
//! and only the run that committed is answered. Everything they need (`now`, tokens) is fixed
//! before they are queued, so a rerun does what the first run did.
//!
//! If the commit itself fails, every operation of the batch gets an error and none of their
//! changes exist: a caller never hears "done" about a change that is not in the WAL (which
//! survives a kill -9 of this process).
//!
//! Sweep submission and cancel still take the writer connection through
//! [`crate::Db::begin_write`]; the single-connection pool serialises them with the batches.
//!
//! This is the engine: operations are closures. Handlers use the typed operations of
//! [`super::Writer`] instead.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use sqlx::{SqliteConnection, SqlitePool};
use tokio::sync::{mpsc, oneshot, watch};

/// Most operations committed together.
pub const MAX_BATCH: usize = 256;

/// Operations waiting for the writer task before callers wait to enqueue.
const QUEUE_DEPTH: usize = 4 * MAX_BATCH;

/// What an operation returns: a future borrowing the transaction's connection and the
/// operation's data.
pub type OpFuture<'c, T> = Pin<Box<dyn Future<Output = Result<T, sqlx::Error>> + Send + 'c>>;

type RunFuture<'c> = Pin<Box<dyn Future<Output = Result<(), sqlx::Error>> + Send + 'c>>;

/// One queued operation, type-erased for the channel.
trait Pending: Send {
    /// Run the statements inside the batch transaction, keeping the value for the answer.
    fn run<'c>(&'c mut self, conn: &'c mut SqliteConnection) -> RunFuture<'c>;
    /// Answer the caller: the kept value once the batch committed, or `err`.
    fn answer(self: Box<Self>, err: Option<sqlx::Error>);
}

struct Op<D, F, T> {
    data: D,
    f: F,
    out: Option<T>,
    reply: oneshot::Sender<Result<(T, D), sqlx::Error>>,
}

impl<D, F, T> Pending for Op<D, F, T>
where
    D: Send + Sync,
    F: for<'c> Fn(&'c mut SqliteConnection, &'c D) -> OpFuture<'c, T> + Send,
    T: Send,
{
    fn run<'c>(&'c mut self, conn: &'c mut SqliteConnection) -> RunFuture<'c> {
        Box::pin(async move {
            self.out = None;
            self.out = Some((self.f)(conn, &self.data).await?);
            Ok(())
        })
    }

    fn answer(self: Box<Self>, err: Option<sqlx::Error>) {
        let out = match (err, self.out) {
            (None, Some(v)) => Ok((v, self.data)),
            (Some(e), _) => Err(e),
            (None, None) => Err(sqlx::Error::Protocol("write operation was not run".into())),
        };
        // The caller may have gone away (client disconnected): nothing to tell it.
        let _ = self.reply.send(out);
    }
}

/// The handle that submits operations to the writer task; cheap to clone.
#[derive(Clone)]
pub struct GroupCommit {
    tx: mpsc::Sender<Box<dyn Pending>>,
    counts: Arc<Counts>,
}

/// What the writer task did since start-up (for `/metrics`).
#[derive(Debug, Default)]
pub struct Counts {
    /// Transactions committed.
    pub batches: AtomicU64,
    /// Operations committed in them.
    pub ops: AtomicU64,
    /// Operations that failed with a database error (their batch ran again without them).
    pub failed: AtomicU64,
}

impl GroupCommit {
    /// Start the writer task on `pool` (the single writer connection). It runs until `stop`
    /// turns true (or its sender is dropped), then finishes what was queued and exits.
    pub fn start(
        pool: SqlitePool,
        stop: watch::Receiver<bool>,
    ) -> (GroupCommit, tokio::task::JoinHandle<()>) {
        let (tx, rx) = mpsc::channel(QUEUE_DEPTH);
        let counts = Arc::new(Counts::default());
        let task = tokio::spawn(run(pool, rx, stop, counts.clone()));
        (GroupCommit { tx, counts }, task)
    }

    /// Batches and operations committed so far.
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// Run `f` on `data` inside the next batch transaction; its value and `data` back once
    /// that transaction committed. `f` must not commit or roll back, and may run more than
    /// once (only the committed run counts). An `Err` from `f` undoes what it wrote and is
    /// this call's answer; the rest of the batch is unaffected.
    pub async fn run<D, F, T>(&self, data: D, f: F) -> Result<(T, D), sqlx::Error>
    where
        D: Send + Sync + 'static,
        F: for<'c> Fn(&'c mut SqliteConnection, &'c D) -> OpFuture<'c, T> + Send + 'static,
        T: Send + 'static,
    {
        let (op, answer) = pending(data, f);
        self.tx
            .send(op)
            .await
            .map_err(|_| sqlx::Error::PoolClosed)?;
        answer.await.map_err(|_| sqlx::Error::PoolClosed)?
    }
}

type Answer<T, D> = oneshot::Receiver<Result<(T, D), sqlx::Error>>;

fn pending<D, F, T>(data: D, f: F) -> (Box<dyn Pending>, Answer<T, D>)
where
    D: Send + Sync + 'static,
    F: for<'c> Fn(&'c mut SqliteConnection, &'c D) -> OpFuture<'c, T> + Send + 'static,
    T: Send + 'static,
{
    let (reply, answer) = oneshot::channel();
    let op = Box::new(Op {
        data,
        f,
        out: None,
        reply,
    });
    (op, answer)
}

async fn run(
    pool: SqlitePool,
    mut rx: mpsc::Receiver<Box<dyn Pending>>,
    mut stop: watch::Receiver<bool>,
    counts: Arc<Counts>,
) {
    let mut batch: Vec<Box<dyn Pending>> = Vec::with_capacity(MAX_BATCH);
    loop {
        let n = tokio::select! {
            biased;
            n = rx.recv_many(&mut batch, MAX_BATCH) => n,
            _ = stop.wait_for(|&v| v) => {
                // No new operations; what is queued still runs.
                rx.close();
                continue;
            }
        };
        if n == 0 {
            return;
        }
        settle(&pool, &mut batch, &counts).await;
    }
}

/// Run `batch`, commit it and answer every operation in it.
async fn settle(pool: &SqlitePool, batch: &mut Vec<Box<dyn Pending>>, counts: &Counts) {
    match run_batch(pool, batch, counts).await {
        Ok(()) => {
            counts.batches.fetch_add(1, Ordering::Relaxed);
            counts.ops.fetch_add(batch.len() as u64, Ordering::Relaxed);
            batch.drain(..).for_each(|op| op.answer(None));
        }
        Err(e) => {
            tracing::error!(error = %e, ops = batch.len(), "write batch failed");
            let msg = format!("write batch failed, nothing of it was stored: {e}");
            for op in batch.drain(..) {
                op.answer(Some(sqlx::Error::Protocol(msg.clone())));
            }
        }
    }
}

/// Run `batch` in one transaction and commit it. An operation that fails is answered with
/// its error and removed, and the others run again in a fresh transaction. `Err` is a failure
/// of the batch as a whole (begin, rollback or commit); then nothing of it was stored.
async fn run_batch(
    pool: &SqlitePool,
    batch: &mut Vec<Box<dyn Pending>>,
    counts: &Counts,
) -> Result<(), sqlx::Error> {
    while !batch.is_empty() {
        let mut tx = pool.begin_with("BEGIN IMMEDIATE").await?;
        let mut failed = None;
        for (i, op) in batch.iter_mut().enumerate() {
            if let Err(e) = op.run(&mut tx).await {
                failed = Some((i, e));
                break;
            }
        }
        let Some((i, e)) = failed else {
            return tx.commit().await;
        };
        tx.rollback().await?;
        tracing::warn!(error = %e, "write failed; rerunning the rest of its batch");
        counts.failed.fetch_add(1, Ordering::Relaxed);
        batch.remove(i).answer(Some(e));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicUsize;

    use super::*;

    async fn insert(c: &mut SqliteConnection, x: i64) -> Result<(), sqlx::Error> {
        sqlx::query("INSERT INTO t (x) VALUES (?1)")
            .bind(x)
            .execute(c)
            .await
            .map(|_| ())
    }

    /// A database in `dir` with one table `t (x INTEGER NOT NULL UNIQUE)`.
    async fn unique_table_db(dir: &std::path::Path) -> crate::Db {
        let db = crate::Db::open(&dir.join("w.sqlite"), 1).await.unwrap();
        sqlx::query("CREATE TABLE t (x INTEGER NOT NULL UNIQUE)")
            .execute(&db.writer)
            .await
            .unwrap();
        db
    }

    /// One operation of a batch fails half-way: its first write is undone, it alone gets the
    /// error, and the others commit (having run again) and are answered once.
    #[tokio::test]
    async fn a_failing_operation_neither_poisons_its_batch_nor_leaves_writes() {
        let dir = tempfile::tempdir().unwrap();
        let db = unique_table_db(dir.path()).await;
        let runs = Arc::new(AtomicUsize::new(0));
        let (a, a_answer) = pending(runs.clone(), |c, runs| {
            Box::pin(async move {
                runs.fetch_add(1, Ordering::Relaxed);
                insert(c, 1).await?;
                Ok("a")
            })
        });
        // Writes 2, then violates the UNIQUE constraint on 1.
        let (b, b_answer) = pending((), |c, ()| {
            Box::pin(async move {
                insert(c, 2).await?;
                insert(c, 1).await?;
                Ok("b")
            })
        });
        let (c, c_answer) = pending((), |c, ()| {
            Box::pin(async move { insert(c, 3).await.map(|_| "c") })
        });
        let mut batch = vec![a, b, c];
        let counts = Counts::default();
        settle(&db.writer, &mut batch, &counts).await;
        assert!(batch.is_empty());
        assert_eq!(counts.ops.load(Ordering::Relaxed), 2);
        assert_eq!(counts.failed.load(Ordering::Relaxed), 1);
        assert_eq!(a_answer.await.unwrap().unwrap().0, "a");
        assert!(matches!(
            b_answer.await.unwrap(),
            Err(sqlx::Error::Database(_))
        ));
        assert_eq!(c_answer.await.unwrap().unwrap().0, "c");
        assert_eq!(
            runs.load(Ordering::Relaxed),
            2,
            "a ran again after b's rollback"
        );
        let xs: Vec<i64> = sqlx::query_scalar("SELECT x FROM t ORDER BY x")
            .fetch_all(&db.reader)
            .await
            .unwrap();
        assert_eq!(xs, [1, 3], "b's first write was undone");
        db.close().await;
    }

    /// Operations submitted together through the task are answered after their commit, and
    /// the task drains its queue when told to stop.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_operations_commit_and_the_task_drains_on_stop() {
        let dir = tempfile::tempdir().unwrap();
        let db = unique_table_db(dir.path()).await;
        let (stop_tx, stop_rx) = watch::channel(false);
        let (writer, task) = GroupCommit::start(db.writer.clone(), stop_rx);
        let mut calls = Vec::new();
        for x in 0..500 {
            let (w, reader) = (writer.clone(), db.reader.clone());
            calls.push(tokio::spawn(async move {
                w.run(x, |c, x| Box::pin(insert(c, *x))).await.unwrap();
                // Committed before the answer: a reader sees it.
                let n: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM t WHERE x = ?1")
                    .bind(x)
                    .fetch_one(&reader)
                    .await
                    .unwrap();
                assert_eq!(n, 1);
            }));
        }
        for c in calls {
            c.await.unwrap();
        }
        let counts = writer.counts();
        assert_eq!(counts.ops.load(Ordering::Relaxed), 500);
        assert!(counts.batches.load(Ordering::Relaxed) <= 500);
        stop_tx.send(true).unwrap();
        task.await.unwrap();
        assert!(matches!(
            writer.run((), |c, ()| Box::pin(insert(c, -1))).await,
            Err(sqlx::Error::PoolClosed)
        ));
        db.close().await;
    }
}
