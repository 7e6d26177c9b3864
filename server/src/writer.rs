//! Group commit: the queue's hot writes (claim, heartbeat, result, fail) go to one task that
//! runs whatever has queued up, up to [`MAX_BATCH`] operations, inside one `BEGIN IMMEDIATE`
//! transaction on the writer connection, commits once, and only then answers each caller.
//!
//! Each operation of a batch runs inside its own savepoint: one that fails (a database error)
//! is rolled back to its savepoint and answered with its error, and the others of the batch
//! commit as if it had never run. A batch of one needs no savepoint: its failure rolls the
//! whole transaction back. If the commit itself fails, every operation of the batch is answered
//! with an error and none of their changes exist, so a caller never hears "done" about a change
//! that is not in the database (and in the WAL, which survives a kill -9 of this process).
//!
//! Everything else that writes (sweep submission, cancel, the reaper, the worker registry)
//! still takes the writer connection through [`crate::Db::begin_write`]; the single-connection
//! pool serialises those transactions with the batches.

use std::future::Future;
use std::pin::Pin;

use sqlx::{SqliteConnection, SqlitePool};
use tokio::sync::{mpsc, oneshot, watch};

/// Most operations committed together.
pub const MAX_BATCH: usize = 256;

/// Operations waiting for the writer task before callers wait to enqueue.
const QUEUE_DEPTH: usize = 4 * MAX_BATCH;

/// What an operation's closure returns: a future borrowing the transaction's connection.
pub type OpFuture<'c, T> = Pin<Box<dyn Future<Output = Result<T, sqlx::Error>> + Send + 'c>>;

/// One queued operation, type-erased for the channel.
trait Pending: Send {
    /// Run the statements inside the batch transaction; whether they succeeded.
    fn run<'c>(
        &'c mut self,
        conn: &'c mut SqliteConnection,
    ) -> Pin<Box<dyn Future<Output = bool> + Send + 'c>>;
    /// Answer the caller once the batch is settled: `Ok` after the commit that holds this
    /// operation's changes, the error otherwise.
    fn answer(self: Box<Self>, batch: Result<(), &sqlx::Error>);
}

struct Op<F, T> {
    f: Option<F>,
    out: Option<Result<T, sqlx::Error>>,
    reply: oneshot::Sender<Result<T, sqlx::Error>>,
}

impl<F, T> Pending for Op<F, T>
where
    F: for<'c> FnOnce(&'c mut SqliteConnection) -> OpFuture<'c, T> + Send,
    T: Send,
{
    fn run<'c>(
        &'c mut self,
        conn: &'c mut SqliteConnection,
    ) -> Pin<Box<dyn Future<Output = bool> + Send + 'c>> {
        Box::pin(async move {
            let Some(f) = self.f.take() else {
                return false;
            };
            let out = f(conn).await;
            let ok = out.is_ok();
            self.out = Some(out);
            ok
        })
    }

    fn answer(self: Box<Self>, batch: Result<(), &sqlx::Error>) {
        let out = match (batch, self.out) {
            // Its own error stands even when the rest of the batch committed.
            (_, Some(Err(e))) => Err(e),
            (Ok(()), Some(Ok(v))) => Ok(v),
            (Err(e), Some(Ok(_))) => Err(batch_failed(e)),
            (Err(e), None) => Err(batch_failed(e)),
            (Ok(()), None) => Err(sqlx::Error::Protocol("operation was not run".into())),
        };
        // The caller may have gone away (client disconnected): nothing to tell it.
        let _ = self.reply.send(out);
    }
}

fn batch_failed(e: &sqlx::Error) -> sqlx::Error {
    sqlx::Error::Protocol(format!(
        "group commit failed, nothing of it was stored: {e}"
    ))
}

/// The handle handlers use to submit writes; cheap to clone.
#[derive(Clone)]
pub struct Writer {
    tx: mpsc::Sender<Box<dyn Pending>>,
}

impl Writer {
    /// Start the writer task on `pool` (the single writer connection). It runs until `stop`
    /// turns true, then finishes what was queued and exits.
    pub fn start(
        pool: SqlitePool,
        stop: watch::Receiver<bool>,
    ) -> (Writer, tokio::task::JoinHandle<()>) {
        let (tx, rx) = mpsc::channel(QUEUE_DEPTH);
        (Writer { tx }, tokio::spawn(run(pool, rx, stop)))
    }

    /// Run `f` inside the next batch transaction; its value once that transaction committed.
    /// `f` sees the connection inside a transaction (and a savepoint): it must not commit or
    /// roll back itself. An `Err` from `f` undoes what `f` wrote and nothing else.
    pub async fn run<F, T>(&self, f: F) -> Result<T, sqlx::Error>
    where
        F: for<'c> FnOnce(&'c mut SqliteConnection) -> OpFuture<'c, T> + Send + 'static,
        T: Send + 'static,
    {
        let (reply, answer) = oneshot::channel();
        let op: Box<dyn Pending> = Box::new(Op {
            f: Some(f),
            out: None,
            reply,
        });
        self.tx.send(op).await.map_err(|_| stopped())?;
        answer.await.map_err(|_| stopped())?
    }
}

fn stopped() -> sqlx::Error {
    sqlx::Error::PoolClosed
}

async fn run(
    pool: SqlitePool,
    mut rx: mpsc::Receiver<Box<dyn Pending>>,
    mut stop: watch::Receiver<bool>,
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
        let settled = run_batch(&pool, &mut batch).await;
        if let Err(e) = &settled {
            tracing::error!(error = %e, ops = batch.len(), "write batch failed");
        }
        for op in batch.drain(..) {
            op.answer(settled.as_ref().map(|_| ()));
        }
    }
}

/// Run a batch in one transaction and commit it.
async fn run_batch(pool: &SqlitePool, batch: &mut [Box<dyn Pending>]) -> Result<(), sqlx::Error> {
    let mut tx = pool.begin_with("BEGIN IMMEDIATE").await?;
    if let [op] = batch {
        if !op.run(&mut tx).await {
            // Its own error goes to the caller; the rollback undoes its partial writes.
            tx.rollback().await?;
            return Ok(());
        }
        return tx.commit().await;
    }
    for op in batch.iter_mut() {
        sqlx::query("SAVEPOINT op").execute(&mut *tx).await?;
        if op.run(&mut tx).await {
            sqlx::query("RELEASE op").execute(&mut *tx).await?;
        } else {
            sqlx::query("ROLLBACK TO op").execute(&mut *tx).await?;
            sqlx::query("RELEASE op").execute(&mut *tx).await?;
        }
    }
    tx.commit().await
}
