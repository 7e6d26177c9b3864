//! grainfrac-api: the REST request and response bodies shared by the sweep server and its
//! workers (`/api/v1`).
//!
//! Serde only: the worker depends on these without pulling in axum or sqlx, and the physics
//! crate does not carry them. Field names are the JSON names of docs/design.md §7; times are
//! RFC 3339 UTC strings, durations carry `_s`. The `openapi` feature derives their
//! `utoipa::ToSchema` for the server's document.

use serde::{Deserialize, Serialize};

use grainfrac_core::Summary;

/// The lifecycle state of one job (one realization of one sweep point).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Waiting for a worker (possibly held back by a retry backoff).
    Queued,
    /// Leased to a worker.
    Running,
    /// A result is stored.
    Succeeded,
    /// Gave up: out of attempts or a non-retryable failure.
    Failed,
    /// Its sweep was cancelled.
    Cancelled,
}

impl JobState {
    /// Every state, in lifecycle order.
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    /// The lowercase name used in JSON and in the database.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// Parse the lowercase name.
    pub fn parse(s: &str) -> Option<JobState> {
        JobState::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

/// `POST /api/v1/jobs/claim` request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ClaimRequest {
    /// A name for the worker (host and slot), shown in results and logs: 1 to 200 characters,
    /// not all whitespace (Unicode `White_Space`, as Rust's `char::is_whitespace`).
    #[cfg_attr(
        feature = "openapi",
        schema(
            min_length = 1,
            max_length = 200,
            pattern = r"[^\t\n\u000B\f\r \u0085\u00A0\u1680\u2000-\u200A\u2028\u2029\u202F\u205F\u3000]"
        )
    )]
    pub worker: String,
}

/// `POST /api/v1/jobs/claim` 200 response: a lease on one job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ClaimResponse {
    /// Job id.
    pub job: i64,
    /// Sweep the job belongs to.
    pub sweep: i64,
    /// 1-based attempt number of this lease.
    pub attempt: u32,
    /// Fencing token: every heartbeat, result and failure of this lease carries it.
    pub lease_token: String,
    /// When the lease runs out unless a heartbeat extends it (RFC 3339, UTC).
    pub lease_expires_at: String,
    /// Lease length in seconds; heartbeat well within it (a third is a good interval).
    pub lease_s: f64,
    /// The complete scene to run, with `seed` and `realization` set.
    pub scene: serde_json::Value,
}

/// `POST /api/v1/jobs/{job}/heartbeat` request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct HeartbeatRequest {
    /// The token from the claim.
    pub lease_token: String,
    /// Fraction done in [0, 1], if known.
    #[serde(default)]
    pub progress: Option<f64>,
}

/// `POST /api/v1/jobs/{job}/heartbeat` 200 response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct HeartbeatResponse {
    /// The new end of the lease (RFC 3339, UTC).
    pub lease_expires_at: String,
    /// Lease length in seconds.
    pub lease_s: f64,
}

/// `POST /api/v1/jobs/{job}/result` request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ResultRequest {
    /// The token from the claim.
    pub lease_token: String,
    /// The realization's `summary.json`.
    pub summary: Summary,
    /// The realization's `curve.csv` text (header line first), if any.
    #[serde(default)]
    pub curve: Option<String>,
    /// The realization's `specimen.svg` text (an SVG document: after any ASCII whitespace it
    /// starts with `<svg`, or with `<?xml` and has an `<svg` element later), if any; served back
    /// at `GET /api/v1/sweeps/{id}/jobs/{job}/specimen.svg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(
        feature = "openapi",
        schema(pattern = r"^[\t\n\f\r ]*(<svg|<\?xml[\s\S]*<svg)")
    )]
    pub specimen_svg: Option<String>,
}

/// `POST /api/v1/jobs/{job}/result` 200 response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ResultResponse {
    /// False when this exact lease had already stored its result (a retried post).
    pub stored: bool,
}

/// `POST /api/v1/jobs/{job}/fail` request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct FailRequest {
    /// The token from the claim.
    pub lease_token: String,
    /// What went wrong, kept as the job's last error.
    pub message: String,
    /// Whether another attempt may succeed (requeued at once unless out of attempts).
    pub retryable: bool,
}

/// `POST /api/v1/jobs/{job}/fail` 200 response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FailResponse {
    /// `queued` (will be retried) or `failed`.
    pub state: JobState,
    /// The attempt number the job now carries.
    pub attempt: u32,
}

/// The body of every 4xx/5xx response: `{"error": {...}}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorBody {
    /// The error.
    pub error: ErrorDetail,
}

/// One error: a stable code, a message for people, and the offending field when there is one.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorDetail {
    /// Stable machine-readable code (`lease_lost`, `sweep_cancelled`, `invalid_scene`, ...).
    pub code: String,
    /// What is wrong, in words a user can act on.
    pub message: String,
    /// Dotted path of the offending request field, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

/// How a range axis places its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum Sampling {
    /// `samples` evenly spaced values from min to max inclusive; crossed with the other axes.
    Grid,
    /// Independent uniform draws (joint with the other non-grid axes).
    Random,
    /// Latin hypercube over all non-grid axes.
    Lhs,
    /// Scrambled (random digital shift) Sobol sequence over all non-grid axes.
    Sobol,
}

/// One sweep axis: either explicit `values`, or `min`, `max`, `samples` and `sampling`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Dotted path into the scene (`boundaries.interphase.tensile_strength_mpa`,
    /// `phases.0.tensile_strength_mpa`).
    pub path: String,
    /// Explicit values (any JSON the scene accepts at `path`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<serde_json::Value>>,
    /// Lower end of a range axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Upper end of a range axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Number of samples of a range axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u32>,
    /// Placement of a range axis' samples (default `grid`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampling: Option<Sampling>,
}

/// `POST /api/v1/sweeps` request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    /// A name for people: 1 to 200 characters, not all whitespace (Unicode `White_Space`, as
    /// Rust's `char::is_whitespace`).
    #[cfg_attr(
        feature = "openapi",
        schema(
            min_length = 1,
            max_length = 200,
            pattern = r"[^\t\n\u000B\f\r \u0085\u00A0\u1680\u2000-\u200A\u2028\u2029\u202F\u205F\u3000]"
        )
    )]
    pub name: String,
    /// The base scene, a JSON object (validated exactly as the CLI validates a scene file).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub scene: serde_json::Value,
    /// Axes; none means a single point (the base scene).
    #[serde(default)]
    pub axes: Vec<Axis>,
    /// Monte Carlo realizations per point (realization indices 0..realizations).
    #[cfg_attr(feature = "openapi", schema(minimum = 1))]
    pub realizations: u32,
    /// Seed of every job's scene; shared by all points (common random numbers); at most
    /// 2^63 − 1.
    #[cfg_attr(feature = "openapi", schema(maximum = 9_223_372_036_854_775_807_u64))]
    pub seed: u64,
    /// Higher runs first (default 0).
    #[serde(default)]
    pub priority: Option<i64>,
}

/// `POST /api/v1/sweeps` 201 response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SweepCreated {
    /// Sweep id.
    pub id: i64,
    /// Number of parameter points.
    pub points: u64,
    /// Number of jobs (points × realizations).
    pub jobs: u64,
}

/// Jobs of a sweep by state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StateCounts {
    /// Waiting for a worker.
    pub queued: u64,
    /// Leased.
    pub running: u64,
    /// Result stored.
    pub succeeded: u64,
    /// Gave up.
    pub failed: u64,
    /// Cancelled with the sweep.
    pub cancelled: u64,
}

/// `GET /api/v1/sweeps/{id}` response (and each element of `GET /api/v1/sweeps`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SweepStatus {
    /// Sweep id.
    pub id: i64,
    /// Name given at submission.
    pub name: String,
    /// Number of parameter points.
    pub points: u64,
    /// Number of jobs.
    pub jobs: u64,
    /// Jobs by state.
    pub counts: StateCounts,
    /// Submission time (RFC 3339, UTC).
    pub created_at: String,
    /// Last change of any of its jobs (RFC 3339, UTC).
    pub updated_at: String,
    /// Whether the sweep was cancelled.
    pub cancelled: bool,
    /// Estimated seconds until every job is done, from the recent result rate; null when
    /// unknown (no result yet) and 0 when nothing is left.
    pub eta_s: Option<f64>,
}
