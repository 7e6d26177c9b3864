//! The state every handler shares: the database, the single writer, the queue settings, the
//! counters and the caches (statistics per sweep, workers seen, claim bodies per point).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::db::Db;
use crate::error::AppResult;
use crate::metrics::Metrics;
use crate::queue::QueueConfig;
use crate::scene_template::SceneTemplates;
use crate::stats::{StatsResponse, compute_stats};
use crate::writer::Writer;

/// A sweep's statistics and the result generation they were computed at.
pub type CachedStats = (u64, Arc<StatsResponse>);

/// Shared state of every handler.
#[derive(Clone)]
pub struct AppState {
    /// The database.
    pub db: Db,
    /// Group commit of the queue's writes (claim, heartbeat, result, fail, reaper).
    pub writer: Writer,
    /// Queue timing.
    pub queue: QueueConfig,
    /// Attempts given to new jobs.
    pub max_attempts: u32,
    /// Counters for `/metrics`.
    pub metrics: Arc<Metrics>,
    /// Cached statistics per sweep, tagged with the sweep's result generation.
    pub stats_cache: Arc<Mutex<HashMap<i64, CachedStats>>>,
    /// Results stored per sweep since start-up (bumped after each commit).
    pub generations: Arc<Mutex<HashMap<i64, u64>>>,
    /// Workers seen since the last flush to the `workers` table: name → (last seen, claims).
    pub workers_seen: Arc<Mutex<HashMap<String, (i64, u64)>>>,
    /// Each point's scene as JSON text cut where a job's seed and realization go, so a claim
    /// answers without parsing and re-serialising the scene.
    pub scene_templates: Arc<SceneTemplates>,
}

impl AppState {
    /// The result generation of a sweep.
    pub fn generation(&self, sweep: i64) -> u64 {
        *self
            .generations
            .lock()
            .expect("generation lock")
            .get(&sweep)
            .unwrap_or(&0)
    }

    /// Note a worker's claim at `now`; written to the `workers` table by the reaper's next tick,
    /// so claims do not pay for it.
    pub fn worker_seen(&self, name: &str, now: i64, granted: bool) {
        let mut seen = self.workers_seen.lock().expect("workers lock");
        let e = seen.entry(name.to_string()).or_insert((now, 0));
        e.0 = e.0.max(now);
        e.1 += u64::from(granted);
    }

    /// Write the workers seen since the last flush.
    pub async fn flush_workers(&self) -> Result<(), sqlx::Error> {
        let seen: Vec<(String, i64, u64)> = {
            let mut map = self.workers_seen.lock().expect("workers lock");
            map.drain().map(|(k, (t, n))| (k, t, n)).collect()
        };
        if seen.is_empty() {
            return Ok(());
        }
        self.writer.record_workers(seen).await
    }

    /// Record that a result of `sweep` was committed.
    pub fn bump_generation(&self, sweep: i64) {
        *self
            .generations
            .lock()
            .expect("generation lock")
            .entry(sweep)
            .or_insert(0) += 1;
    }

    /// The statistics of sweep `id`, from the cache when no result was stored since.
    pub async fn cached_stats(&self, id: i64) -> AppResult<Arc<StatsResponse>> {
        let generation = self.generation(id);
        if let Some((g, s)) = self.stats_cache.lock().expect("stats cache lock").get(&id)
            && *g == generation
        {
            return Ok(s.clone());
        }
        let fresh = Arc::new(compute_stats(&self.db.reader, id).await?);
        self.stats_cache
            .lock()
            .expect("stats cache lock")
            .insert(id, (generation, fresh.clone()));
        Ok(fresh)
    }
}
