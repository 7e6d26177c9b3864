//! The worker side of the queue API (`/api/v1/jobs/...`): one method per call, each answer
//! sorted into what the pull loop must do with it.

use std::time::Duration;

use grainfrac_api::{
    ClaimRequest, ClaimResponse, ErrorBody, FailRequest, FailResponse, HeartbeatRequest,
    HeartbeatResponse, ResultRequest, ResultResponse,
};
use reqwest::StatusCode;

/// What a call came back with, besides success.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CallError {
    /// No answer, a 5xx, or a 429: try again later; the work is not lost.
    #[error("server unreachable: {0}")]
    Unreachable(String),
    /// 409: the lease is gone (`lease_lost`) or the sweep was cancelled (`sweep_cancelled`).
    #[error("{code}: {message}")]
    Conflict {
        /// The server's error code.
        code: String,
        /// Its message.
        message: String,
    },
    /// 404: the job does not exist (any more).
    #[error("not found: {0}")]
    NotFound(String),
    /// 401/403: the token is missing or wrong; retrying will not help.
    #[error("unauthorized: {0}")]
    Unauthorized(String),
    /// Any other 4xx: this request will never be accepted.
    #[error("rejected ({status}): {message}")]
    Rejected {
        /// HTTP status.
        status: u16,
        /// The server's message.
        message: String,
    },
}

impl CallError {
    /// Whether the same request may succeed later.
    pub fn is_transient(&self) -> bool {
        matches!(self, CallError::Unreachable(_))
    }
}

/// The answer to a claim.
#[derive(Debug, Clone, PartialEq)]
pub enum Claimed {
    /// A job to run.
    Lease(Box<ClaimResponse>),
    /// Nothing to lease now (204).
    Empty {
        /// Jobs the server still has queued (backing off included) or leased elsewhere, from
        /// the `Grainfrac-Pending` header; `None` when the server did not send it.
        pending: Option<u64>,
    },
}

/// Header of a claim's 204 that counts the jobs not finished yet.
pub const PENDING_HEADER: &str = "grainfrac-pending";

/// An HTTP client bound to one server and token.
#[derive(Debug, Clone)]
pub struct Client {
    http: reqwest::Client,
    base: String,
    token: Option<String>,
}

impl Client {
    /// A client of `base` (e.g. `http://127.0.0.1:8080`), sending `token` as a bearer token.
    /// Every request gives up after `timeout` (connect included).
    pub fn new(base: &str, token: Option<String>, timeout: Duration) -> Result<Self, String> {
        let http = reqwest::Client::builder()
            .connect_timeout(timeout.min(Duration::from_secs(5)))
            .timeout(timeout)
            .build()
            .map_err(|e| format!("HTTP client: {e}"))?;
        Ok(Client {
            http,
            base: base.trim_end_matches('/').to_string(),
            token,
        })
    }

    /// The server base URL.
    pub fn base(&self) -> &str {
        &self.base
    }

    async fn post<B: serde::Serialize>(
        &self,
        path: &str,
        body: &B,
    ) -> Result<reqwest::Response, CallError> {
        let mut req = self
            .http
            .post(format!("{}/api/v1{path}", self.base))
            .json(body);
        if let Some(t) = &self.token {
            req = req.bearer_auth(t);
        }
        let resp = req
            .send()
            .await
            .map_err(|e| CallError::Unreachable(error_chain(&e)))?;
        let status = resp.status();
        if status.is_success() {
            return Ok(resp);
        }
        let text = resp.text().await.unwrap_or_default();
        let (code, message) = match serde_json::from_str::<ErrorBody>(&text) {
            Ok(b) => (b.error.code, b.error.message),
            Err(_) => (String::new(), text.chars().take(300).collect()),
        };
        Err(match status {
            StatusCode::CONFLICT => CallError::Conflict { code, message },
            StatusCode::NOT_FOUND => CallError::NotFound(message),
            StatusCode::UNAUTHORIZED | StatusCode::FORBIDDEN => CallError::Unauthorized(message),
            StatusCode::TOO_MANY_REQUESTS | StatusCode::REQUEST_TIMEOUT => {
                CallError::Unreachable(format!("{status}: {message}"))
            }
            s if s.is_server_error() => CallError::Unreachable(format!("{status}: {message}")),
            s => CallError::Rejected {
                status: s.as_u16(),
                message,
            },
        })
    }

    async fn json<T: serde::de::DeserializeOwned>(resp: reqwest::Response) -> Result<T, CallError> {
        // A body cut off by a dying server is a transient failure, like no answer at all.
        resp.json::<T>()
            .await
            .map_err(|e| CallError::Unreachable(format!("bad response body: {}", error_chain(&e))))
    }

    /// `POST /jobs/claim`: a lease, or [`Claimed::Empty`] with the server's pending count when
    /// there is nothing to lease now (204).
    pub async fn claim(&self, worker: &str) -> Result<Claimed, CallError> {
        let resp = self
            .post(
                "/jobs/claim",
                &ClaimRequest {
                    worker: worker.to_string(),
                },
            )
            .await?;
        if resp.status() == StatusCode::NO_CONTENT {
            let pending = resp
                .headers()
                .get(PENDING_HEADER)
                .and_then(|v| v.to_str().ok())
                .and_then(|v| v.trim().parse::<u64>().ok());
            return Ok(Claimed::Empty { pending });
        }
        Self::json(resp)
            .await
            .map(|lease| Claimed::Lease(Box::new(lease)))
    }

    /// `POST /jobs/{job}/heartbeat`.
    pub async fn heartbeat(
        &self,
        job: i64,
        lease_token: &str,
        progress: f64,
    ) -> Result<HeartbeatResponse, CallError> {
        let body = HeartbeatRequest {
            lease_token: lease_token.to_string(),
            progress: Some(progress),
        };
        let resp = self.post(&format!("/jobs/{job}/heartbeat"), &body).await?;
        Self::json(resp).await
    }

    /// `POST /jobs/{job}/result`.
    pub async fn result(
        &self,
        job: i64,
        body: &ResultRequest,
    ) -> Result<ResultResponse, CallError> {
        let resp = self.post(&format!("/jobs/{job}/result"), body).await?;
        Self::json(resp).await
    }

    /// `POST /jobs/{job}/fail`.
    pub async fn fail(&self, job: i64, body: &FailRequest) -> Result<FailResponse, CallError> {
        let resp = self.post(&format!("/jobs/{job}/fail"), body).await?;
        Self::json(resp).await
    }
}

/// An error and its sources on one line ("error sending request: connection refused").
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        let m = c.to_string();
        if !s.contains(&m) {
            s.push_str(": ");
            s.push_str(&m);
        }
        cur = c.source();
    }
    s
}
