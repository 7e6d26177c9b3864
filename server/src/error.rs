//! One error type for every handler: 4xx with a message users can act on, 500s logged with
//! detail and never leaked.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use grainfrac_api::{ErrorBody, ErrorDetail};

/// Everything a handler can fail with.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// 400: the body is not JSON at all.
    #[error("{0}")]
    MalformedJson(String),
    /// 422: valid JSON with a wrong, missing or unknown field.
    #[error("{field}: {message}")]
    Invalid {
        /// Stable code (`invalid_field`, `invalid_scene`, `unknown_path`, ...).
        code: &'static str,
        /// Offending field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// 400 for malformed requests without a field or parameter to name.
    #[error("{0}")]
    BadRequest(String),
    /// 401: missing or wrong bearer token.
    #[error("{0}")]
    Unauthorized(String),
    /// 404.
    #[error("{0}")]
    NotFound(String),
    /// 409: the request conflicts with the current state (lost lease, cancelled sweep).
    #[error("{message}")]
    Conflict {
        /// Stable code (`lease_lost`, `sweep_cancelled`, ...).
        code: &'static str,
        /// What happened.
        message: String,
    },
    /// 409 naming the field or header whose value conflicts (an `Idempotency-Key` already used
    /// for another request).
    #[error("{field}: {message}")]
    ConflictOn {
        /// Stable code (`idempotency_key_reused`).
        code: &'static str,
        /// The conflicting field or header.
        field: String,
        /// What happened.
        message: String,
    },
    /// 413.
    #[error("{0}")]
    TooLarge(String),
    /// 405: the path exists, the method does not.
    #[error("{0}")]
    MethodNotAllowed(String),
    /// 500 from the database.
    #[error("database error: {0}")]
    Db(#[from] sqlx::Error),
    /// 500 from anything else.
    #[error("internal error: {0}")]
    Internal(String),
}

impl AppError {
    /// A 422 naming `field`.
    pub fn invalid(
        code: &'static str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        AppError::Invalid {
            code,
            field: field.into(),
            message: message.into(),
        }
    }

    fn parts(&self) -> (StatusCode, &'static str, Option<String>) {
        match self {
            AppError::MalformedJson(_) => (StatusCode::BAD_REQUEST, "malformed_json", None),
            AppError::Invalid { code, field, .. } => {
                (StatusCode::UNPROCESSABLE_ENTITY, code, Some(field.clone()))
            }
            AppError::BadRequest(_) => (StatusCode::BAD_REQUEST, "bad_request", None),
            AppError::Unauthorized(_) => (StatusCode::UNAUTHORIZED, "unauthorized", None),
            AppError::NotFound(_) => (StatusCode::NOT_FOUND, "not_found", None),
            AppError::Conflict { code, .. } => (StatusCode::CONFLICT, code, None),
            AppError::ConflictOn { code, field, .. } => {
                (StatusCode::CONFLICT, code, Some(field.clone()))
            }
            AppError::TooLarge(_) => (StatusCode::PAYLOAD_TOO_LARGE, "body_too_large", None),
            AppError::MethodNotAllowed(_) => {
                (StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed", None)
            }
            AppError::Db(_) | AppError::Internal(_) => {
                (StatusCode::INTERNAL_SERVER_ERROR, "internal", None)
            }
        }
    }
}

/// Build the JSON error response for a status, code and message.
pub fn error_response(
    status: StatusCode,
    code: &str,
    message: String,
    field: Option<String>,
) -> Response {
    let body = ErrorBody {
        error: ErrorDetail {
            code: code.to_string(),
            message,
            field,
        },
    };
    (status, axum::Json(body)).into_response()
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let (status, code, field) = self.parts();
        let message = if status.is_server_error() {
            tracing::error!(error = %self, "request failed");
            "internal server error (logged on the server)".to_string()
        } else {
            match &self {
                AppError::Invalid { message, .. } | AppError::ConflictOn { message, .. } => {
                    message.clone()
                }
                other => other.to_string(),
            }
        };
        error_response(status, code, message, field)
    }
}

/// Handler result.
pub type AppResult<T> = Result<T, AppError>;
