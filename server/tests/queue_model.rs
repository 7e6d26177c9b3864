//! State-machine property test of the queue: random sequences of claim, heartbeat, result,
//! fail, clock advance (with a reaper pass) and cancel run against the real SQL queue
//! functions and against a plain in-memory model; after every step the outcome and the whole
//! job table must agree. The clock is a parameter, so nothing sleeps.

mod common;

use grainfrac_server::Db;
use grainfrac_server::expand;
use grainfrac_server::queue::{self, Completed, QueueConfig, Refusal};
use grainfrac_server::routes::sweeps::{NewSweep, insert_sweep};
use proptest::prelude::*;
use sqlx::Row;

const LEASE: i64 = 1_000;
const BACKOFF: i64 = 300;
const BACKOFF_MAX: i64 = 1_000;
const MAX_ATTEMPTS: u32 = 2;
const JOBS: usize = 3;

#[derive(Debug, Clone)]
enum Op {
    Claim,
    Heartbeat(usize),
    Result(usize),
    Fail(usize, bool),
    Advance(i64),
    Cancel,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => Just(Op::Claim),
        3 => any::<usize>().prop_map(Op::Heartbeat),
        3 => any::<usize>().prop_map(Op::Result),
        2 => (any::<usize>(), any::<bool>()).prop_map(|(i, r)| Op::Fail(i, r)),
        // Exact lease and backoff lengths hit the expiry boundaries.
        3 => prop_oneof![Just(1), Just(BACKOFF), Just(LEASE - 1), Just(LEASE), 0..2_500i64].prop_map(Op::Advance),
        1 => Just(Op::Cancel),
    ]
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum St {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl St {
    fn name(self) -> &'static str {
        match self {
            St::Queued => "queued",
            St::Running => "running",
            St::Succeeded => "succeeded",
            St::Failed => "failed",
            St::Cancelled => "cancelled",
        }
    }
}

#[derive(Debug, Clone)]
struct MJob {
    id: i64,
    state: St,
    attempt: u32,
    token: Option<String>,
    expires: i64,
    not_before: i64,
    results: u32,
}

#[derive(Debug, Default)]
struct Model {
    jobs: Vec<MJob>,
    now: i64,
}

impl Model {
    fn valid(&self, j: &MJob, token: &str) -> bool {
        j.state == St::Running && j.token.as_deref() == Some(token) && j.expires > self.now
    }

    fn refusal(j: &MJob, token: &str) -> Refusal {
        if j.state == St::Cancelled && j.token.as_deref() == Some(token) {
            Refusal::Cancelled
        } else {
            Refusal::LeaseLost
        }
    }

    fn claim(&mut self, token: &str) -> Option<(i64, u32)> {
        let now = self.now;
        let j = self
            .jobs
            .iter_mut()
            .find(|j| j.state == St::Queued && j.not_before <= now)?;
        j.state = St::Running;
        j.token = Some(token.to_string());
        j.expires = now + LEASE;
        Some((j.id, j.attempt))
    }

    fn heartbeat(&mut self, i: usize, token: &str) -> Result<i64, Refusal> {
        let now = self.now;
        if self.valid(&self.jobs[i], token) {
            self.jobs[i].expires = now + LEASE;
            Ok(now + LEASE)
        } else {
            Err(Self::refusal(&self.jobs[i], token))
        }
    }

    fn result(&mut self, i: usize, token: &str) -> Result<bool, Refusal> {
        if self.valid(&self.jobs[i], token) {
            let j = &mut self.jobs[i];
            j.state = St::Succeeded;
            j.results += 1;
            Ok(true)
        } else if self.jobs[i].state == St::Succeeded
            && self.jobs[i].token.as_deref() == Some(token)
        {
            Ok(false)
        } else {
            Err(Self::refusal(&self.jobs[i], token))
        }
    }

    fn fail(&mut self, i: usize, token: &str, retryable: bool) -> Result<(St, u32), Refusal> {
        let now = self.now;
        if !self.valid(&self.jobs[i], token) {
            return Err(Self::refusal(&self.jobs[i], token));
        }
        let j = &mut self.jobs[i];
        j.token = None;
        if retryable && j.attempt < MAX_ATTEMPTS {
            j.state = St::Queued;
            j.attempt += 1;
            j.not_before = now;
        } else {
            j.state = St::Failed;
        }
        Ok((j.state, j.attempt))
    }

    fn reap(&mut self) -> (u64, u64) {
        let now = self.now;
        let (mut requeued, mut failed) = (0, 0);
        for j in &mut self.jobs {
            if j.state == St::Running && j.expires <= now {
                j.token = None;
                if j.attempt < MAX_ATTEMPTS {
                    j.not_before = now + BACKOFF_MAX.min(BACKOFF << (j.attempt - 1));
                    j.state = St::Queued;
                    j.attempt += 1;
                    requeued += 1;
                } else {
                    j.state = St::Failed;
                    failed += 1;
                }
            }
        }
        (requeued, failed)
    }

    fn cancel(&mut self) -> u64 {
        let mut n = 0;
        for j in &mut self.jobs {
            if matches!(j.state, St::Queued | St::Running) {
                j.state = St::Cancelled;
                n += 1;
            }
        }
        n
    }
}

/// Two times in three the newest lease (likely still valid), else any lease ever granted.
fn pick(leases: &[(usize, String)], k: usize) -> (usize, String) {
    let at = if !k.is_multiple_of(3) {
        leases.len() - 1
    } else {
        (k / 3) % leases.len()
    };
    leases[at].clone()
}

async fn setup(dir: &std::path::Path) -> (Db, i64) {
    let db = Db::open(&dir.join("model.sqlite"), 1).await.unwrap();
    let base = expand::base_scene(&common::granite()).unwrap();
    let points = expand::expand(&base, &[], 1).unwrap();
    let mut tx = db.begin_write().await.unwrap();
    let sweep = insert_sweep(
        &mut tx,
        &NewSweep {
            name: "model",
            base_scene: &base,
            axes_json: "[]",
            points: &points,
            realizations: JOBS as u32,
            seed: 1,
            priority: 0,
            max_attempts: MAX_ATTEMPTS,
        },
        0,
    )
    .await
    .unwrap();
    tx.commit().await.unwrap();
    (db, sweep)
}

async fn run(ops: Vec<Op>) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let (db, sweep) = setup(dir.path()).await;
    let cfg = QueueConfig {
        lease_ms: LEASE,
        backoff_base_ms: BACKOFF,
        backoff_max_ms: BACKOFF_MAX,
    };
    let ids: Vec<i64> = sqlx::query_scalar("SELECT id FROM jobs ORDER BY id")
        .fetch_all(&db.reader)
        .await
        .unwrap();
    let mut m = Model {
        jobs: ids
            .iter()
            .map(|&id| MJob {
                id,
                state: St::Queued,
                attempt: 1,
                token: None,
                expires: 0,
                not_before: 0,
                results: 0,
            })
            .collect(),
        now: 0,
    };
    // Every lease ever granted: (index into jobs, token). Stale ones stay to be replayed.
    let mut leases: Vec<(usize, String)> = Vec::new();
    let summary = |i: usize| common::summary(1, i as u64, 100.0, 60.0, 0.25);
    for (step, op) in ops.into_iter().enumerate() {
        let mut tx = db.begin_write().await.unwrap();
        let now = m.now;
        match op {
            Op::Claim => {
                let token = format!("t{step}");
                let got = queue::claim(&mut tx, &cfg, "w", &token, now).await.unwrap();
                let want = m.claim(&token);
                prop_assert_eq!(
                    got.as_ref().map(|l| (l.job, l.attempt)),
                    want,
                    "claim at step {}",
                    step
                );
                if let Some(l) = got {
                    let i = ids.iter().position(|&id| id == l.job).unwrap();
                    prop_assert_eq!(l.scene().unwrap()["realization"].as_u64(), Some(i as u64));
                    leases.push((i, token));
                }
            }
            Op::Heartbeat(k) if !leases.is_empty() => {
                let (i, token) = pick(&leases, k);
                let got = queue::heartbeat(&mut tx, &cfg, ids[i], &token, Some(0.5), now)
                    .await
                    .unwrap();
                prop_assert_eq!(got, m.heartbeat(i, &token), "heartbeat at step {}", step);
            }
            Op::Result(k) if !leases.is_empty() => {
                let (i, token) = pick(&leases, k);
                let s = summary(i);
                let got = queue::complete(&mut tx, ids[i], &token, &s, "{}", None, now)
                    .await
                    .unwrap();
                let got = got.map(|c| matches!(c, Completed::Stored(id) if id == sweep));
                prop_assert_eq!(got, m.result(i, &token), "result at step {}", step);
            }
            Op::Fail(k, retryable) if !leases.is_empty() => {
                let (i, token) = pick(&leases, k);
                let got = queue::fail(&mut tx, ids[i], &token, "boom", retryable, now)
                    .await
                    .unwrap();
                let want = m.fail(i, &token, retryable);
                prop_assert_eq!(
                    got.map(|(s, a)| (s.as_str(), a)),
                    want.map(|(s, a)| (s.name(), a)),
                    "fail at step {}",
                    step
                );
            }
            Op::Advance(dt) => {
                m.now += dt;
                let got = queue::reap(&mut tx, &cfg, m.now).await.unwrap();
                prop_assert_eq!(
                    (got.requeued, got.failed),
                    m.reap(),
                    "reap at step {}",
                    step
                );
            }
            Op::Cancel => {
                let got = queue::cancel_sweep(&mut tx, sweep, now).await.unwrap();
                prop_assert_eq!(got, Some(m.cancel()));
            }
            _ => {}
        }
        tx.commit().await.unwrap();

        // The whole table agrees with the model.
        let rows = sqlx::query(
            "SELECT j.id, j.state, j.attempt, j.lease_token, j.not_before,
                    (SELECT COUNT(*) FROM results r WHERE r.job_id = j.id) AS n
             FROM jobs j ORDER BY j.id",
        )
        .fetch_all(&db.reader)
        .await
        .unwrap();
        for (row, mj) in rows.iter().zip(&m.jobs) {
            let state: String = row.get("state");
            prop_assert_eq!(state.as_str(), mj.state.name(), "job {} state", mj.id);
            prop_assert_eq!(
                row.get::<i64, _>("attempt"),
                i64::from(mj.attempt),
                "job {} attempt",
                mj.id
            );
            prop_assert_eq!(
                row.get::<i64, _>("n"),
                i64::from(mj.results),
                "job {} results",
                mj.id
            );
            prop_assert!(mj.results <= 1, "a job has at most one result");
            if mj.state == St::Running {
                prop_assert_eq!(
                    row.get::<Option<String>, _>("lease_token"),
                    mj.token.clone()
                );
            }
            if mj.state == St::Queued {
                prop_assert_eq!(
                    row.get::<i64, _>("not_before"),
                    mj.not_before,
                    "job {} backoff",
                    mj.id
                );
            }
        }
    }
    db.close().await;
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn queue_matches_its_model(ops in proptest::collection::vec(op(), 1..80)) {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        rt.block_on(run(ops))?;
    }
}
