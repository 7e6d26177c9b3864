//! Bearer-token checks for the two kinds of client: submitters and workers.

use axum::extract::{Request, State};
use axum::http::header::{AUTHORIZATION, WWW_AUTHENTICATE};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::error::AppError;

/// The token a route group requires (`None`: open).
#[derive(Debug, Clone)]
pub struct Required {
    /// Expected token.
    pub token: Option<String>,
    /// Who should hold it, for the error message.
    pub who: &'static str,
}

/// Compare without an early exit, so timing does not reveal a prefix of the token.
fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The token of an `Authorization` header value of the `Bearer` scheme, the scheme's name
/// matched case-insensitively (RFC 7235 §2.1); `None` for another scheme or no token.
pub fn bearer_token(header: &str) -> Option<&str> {
    let (scheme, token) = header.trim_start().split_once(' ')?;
    let token = token.trim();
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

/// Middleware: 401 with a JSON error unless the request carries `Authorization: Bearer TOKEN`
/// (any case of `Bearer`).
pub async fn require_token(
    State(req_token): State<Required>,
    request: Request,
    next: Next,
) -> Response {
    let Some(expected) = req_token.token.as_deref() else {
        return next.run(request).await;
    };
    let given = request
        .headers()
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(bearer_token);
    match given {
        Some(t) if same(t.as_bytes(), expected.as_bytes()) => next.run(request).await,
        Some(_) => unauthorized(format!("wrong {} token", req_token.who)),
        None => unauthorized(format!(
            "missing bearer token: send `Authorization: Bearer <{} token>`",
            req_token.who
        )),
    }
}

fn unauthorized(message: String) -> Response {
    let mut r = AppError::Unauthorized(message).into_response();
    r.headers_mut()
        .insert(WWW_AUTHENTICATE, "Bearer".parse().expect("static header"));
    r
}

#[cfg(test)]
mod tests {
    use super::bearer_token;

    #[test]
    fn the_scheme_is_case_insensitive_and_the_token_is_required() {
        for h in ["Bearer abc", "bearer abc", "BEARER abc", "BeArEr   abc  "] {
            assert_eq!(bearer_token(h), Some("abc"), "{h:?}");
        }
        for h in ["Bearer", "Bearer ", "Basic abc", "Bearerabc", "abc", ""] {
            assert_eq!(bearer_token(h), None, "{h:?}");
        }
    }
}
