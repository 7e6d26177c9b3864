//! The single writer: the queue's hot writes as typed operations. Each is the [`crate::queue`]
//! function of the same name, run inside the next group-commit batch ([`group_commit`]) and
//! answered once that batch committed, so a handler reads as a call into the queue.
//!
//! Everything an operation needs (`now`, the lease token) is fixed before it is queued: the
//! batch may run it again after another operation's failure, and the rerun must do what the
//! first run did.

pub mod group_commit;

use grainfrac_api::{JobState, ResultRequest};
use sqlx::SqlitePool;
use tokio::sync::watch;

pub use group_commit::{Counts, GroupCommit, MAX_BATCH};

use crate::queue::{self, Completed, Lease, QueueConfig, Reaped, Refusal};

/// The handle handlers use to write to the queue; cheap to clone.
#[derive(Clone)]
pub struct Writer {
    batches: GroupCommit,
    queue: QueueConfig,
}

impl Writer {
    /// Start the writer task on `pool` (the single writer connection), granting leases of
    /// `queue`'s length. It runs until `stop` turns true (or its sender is dropped), then
    /// finishes what was queued and exits.
    pub fn start(
        pool: SqlitePool,
        queue: QueueConfig,
        stop: watch::Receiver<bool>,
    ) -> (Writer, tokio::task::JoinHandle<()>) {
        let (batches, task) = GroupCommit::start(pool, stop);
        (Writer { batches, queue }, task)
    }

    /// Batches and operations committed so far.
    pub fn counts(&self) -> &Counts {
        self.batches.counts()
    }

    /// Lease the next claimable job to `worker` under a fresh token ([`queue::claim`]); `None`
    /// when nothing is claimable.
    pub async fn claim(&self, worker: &str, now: i64) -> Result<Option<Lease>, sqlx::Error> {
        let cfg = self.queue;
        let data = (worker.to_string(), queue::new_token());
        let (lease, _) = self
            .batches
            .run(data, move |c, (worker, token)| {
                Box::pin(async move { queue::claim(c, &cfg, worker, token, now).await })
            })
            .await?;
        Ok(lease)
    }

    /// Extend the lease `lease_token` of `job` and record progress ([`queue::heartbeat`]); the
    /// new expiry.
    pub async fn heartbeat(
        &self,
        job: i64,
        lease_token: String,
        progress: Option<f64>,
        now: i64,
    ) -> Result<Result<i64, Refusal>, sqlx::Error> {
        let cfg = self.queue;
        let (r, _) = self
            .batches
            .run(lease_token, move |c, token| {
                Box::pin(async move { queue::heartbeat(c, &cfg, job, token, progress, now).await })
            })
            .await?;
        Ok(r)
    }

    /// Store a validated result post of `job`, its specimen picture included, and mark the job
    /// succeeded ([`queue::complete_with_specimen`]): all of it commits or none.
    pub async fn store_result(
        &self,
        job: i64,
        result: ResultRequest,
        summary_json: String,
        now: i64,
    ) -> Result<Result<Completed, Refusal>, sqlx::Error> {
        let (r, _) = self
            .batches
            .run((result, summary_json), move |c, (req, summary_json)| {
                Box::pin(queue::complete_with_specimen(
                    c,
                    job,
                    &req.lease_token,
                    &req.summary,
                    summary_json,
                    req.curve.as_deref(),
                    req.specimen_svg.as_deref(),
                    now,
                ))
            })
            .await?;
        Ok(r)
    }

    /// Give up the lease `lease_token` of `job` with `message` ([`queue::fail`]); the job's new
    /// state and attempt.
    pub async fn fail(
        &self,
        job: i64,
        lease_token: String,
        message: String,
        retryable: bool,
        now: i64,
    ) -> Result<Result<(JobState, u32), Refusal>, sqlx::Error> {
        let (r, _) = self
            .batches
            .run((lease_token, message), move |c, (token, message)| {
                Box::pin(queue::fail(c, job, token, message, retryable, now))
            })
            .await?;
        Ok(r)
    }

    /// Return the leases expired at `now` to the queue, or fail their jobs ([`queue::reap`]).
    pub async fn reap(&self, now: i64) -> Result<Reaped, sqlx::Error> {
        let cfg = self.queue;
        let (r, ()) = self
            .batches
            .run((), move |c, ()| {
                Box::pin(async move { queue::reap(c, &cfg, now).await })
            })
            .await?;
        Ok(r)
    }

    /// Record the workers seen: `(name, last seen, claims granted)` ([`queue::record_workers`]).
    pub async fn record_workers(&self, seen: Vec<(String, i64, u64)>) -> Result<(), sqlx::Error> {
        self.batches
            .run(seen, |c, seen| Box::pin(queue::record_workers(c, seen)))
            .await
            .map(|_| ())
    }
}
