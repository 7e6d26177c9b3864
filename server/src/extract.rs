//! Extractors whose errors are the API's envelope and name the offending field.
//!
//! axum's own `Json`, `Path` and `Query` report errors as plain text; clients of this API get
//! `{"error": {"code", "message", "field"}}` instead:
//! - [`ApiJson`]: 400 when the body is not JSON, 422 when a field is wrong, missing or unknown
//!   (with its dotted path), 413 past the body size limit;
//! - [`ApiPath`]: 422 naming the path parameter that does not parse (`/sweeps/abc`, an id past
//!   `i64`);
//! - [`ApiQuery`]: 422 naming the query parameter when the query string does not deserialize.

use axum::body::Bytes;
use axum::extract::path::ErrorKind;
use axum::extract::rejection::PathRejection;
use axum::extract::{FromRequest, FromRequestParts, RawPathParams, Request};
use axum::http::StatusCode;
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use crate::error::AppError;

/// A JSON request body of type `T`.
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = AppError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let bytes = Bytes::from_request(req, state).await.map_err(|e| {
            if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                AppError::TooLarge("request body is larger than the server's limit".into())
            } else {
                AppError::BadRequest(e.body_text())
            }
        })?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// Path parameters of type `T` (an integer, or a tuple of them for several).
#[derive(Debug, Clone)]
pub struct ApiPath<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiPath<T>
where
    S: Send + Sync,
    T: DeserializeOwned + Send,
{
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match axum::extract::Path::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Path(v)) => Ok(ApiPath(v)),
            Err(PathRejection::FailedToDeserializePathParams(e)) => {
                // A tuple reports the index of the parameter; name it from the matched route.
                let names: Vec<String> = RawPathParams::from_request_parts(parts, state)
                    .await
                    .map(|raw| raw.iter().map(|(k, _)| k.to_string()).collect())
                    .unwrap_or_default();
                Err(path_error(e.into_kind(), &names))
            }
            Err(other) => Err(AppError::Internal(format!("path parameters: {other}"))),
        }
    }
}

/// The 422 of a path parameter that does not parse; `names` are the route's parameter names.
fn path_error(kind: ErrorKind, names: &[String]) -> AppError {
    let (field, value, expected) = match kind {
        ErrorKind::ParseErrorAtKey {
            key,
            value,
            expected_type,
        } => (key, value, expected_type),
        ErrorKind::ParseErrorAtIndex {
            index,
            value,
            expected_type,
        } => (
            names.get(index).cloned().unwrap_or_else(|| "path".into()),
            value,
            expected_type,
        ),
        ErrorKind::ParseError {
            value,
            expected_type,
        } => (
            names.first().cloned().unwrap_or_else(|| "path".into()),
            value,
            expected_type,
        ),
        ErrorKind::InvalidUtf8InPathParam { key } => {
            return AppError::invalid("invalid_value", key, "not UTF-8 once percent-decoded");
        }
        other => return AppError::BadRequest(format!("invalid URL: {other}")),
    };
    let what = if expected.starts_with('i') || expected.starts_with('u') {
        format!("an integer ({expected})")
    } else {
        expected.to_string()
    };
    AppError::invalid("invalid_value", field, format!("{value:?} is not {what}"))
}

/// Query parameters of type `T`. Values are checked by the handler (naming the parameter); a
/// query string that does not deserialize at all (a parameter given twice) is a 422 too, naming
/// the parameter when serde does (else field `query`).
#[derive(Debug, Clone)]
pub struct ApiQuery<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiQuery<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match axum::extract::Query::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Query(v)) => Ok(ApiQuery(v)),
            Err(e) => {
                let text = e.body_text();
                let message = text
                    .strip_prefix("Failed to deserialize query string: ")
                    .unwrap_or(&text)
                    .to_string();
                let field = named_field(&message).unwrap_or_else(|| "query".into());
                Err(AppError::invalid("invalid_value", field, message))
            }
        }
    }
}

/// The field a serde message names (`duplicate field `state``).
fn named_field(message: &str) -> Option<String> {
    let start = message.find("field `")? + "field `".len();
    let rest = &message[start..];
    rest.split('`').next().map(str::to_string)
}

/// Parse `bytes` as `T`, mapping errors to 400 (not JSON) or 422 (naming the field).
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, AppError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let result: Result<T, _> = serde_path_to_error::deserialize(&mut de);
    let err = match result {
        Ok(v) => {
            // Trailing garbage after the value is malformed JSON too.
            return match de.end() {
                Ok(()) => Ok(v),
                Err(e) => Err(AppError::MalformedJson(format!("malformed JSON: {e}"))),
            };
        }
        Err(e) => e,
    };
    let path = err.path().to_string();
    let inner = err.into_inner();
    if !inner.is_data() {
        return Err(AppError::MalformedJson(format!("malformed JSON: {inner}")));
    }
    let message = strip_position(&inner.to_string());
    let base = if path == "." { String::new() } else { path };
    let field = match quoted_after(&message, "missing field `")
        .or_else(|| quoted_after(&message, "unknown field `"))
    {
        Some(name) if base.is_empty() => name.to_string(),
        Some(name) if !base.ends_with(name) => format!("{base}.{name}"),
        _ => base,
    };
    Err(AppError::invalid("invalid_field", field, message))
}

fn quoted_after<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    rest.split('`').next()
}

/// serde_json appends " at line L column C"; the field path already locates the problem.
fn strip_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grainfrac_api::SweepRequest;

    fn field_of(text: &str) -> (String, String) {
        match parse_json::<SweepRequest>(text.as_bytes()) {
            Err(AppError::Invalid { field, message, .. }) => (field, message),
            other => panic!("expected a 422, got {other:?}"),
        }
    }

    #[test]
    fn errors_name_the_field() {
        let (f, m) = field_of(r#"{"name":"a","scene":{},"realizations":1}"#);
        assert_eq!(f, "seed", "{m}");
        let (f, _) = field_of(r#"{"name":"a","scene":{},"realizations":1,"seed":1,"colour":2}"#);
        assert_eq!(f, "colour");
        let (f, m) = field_of(
            r#"{"name":"a","scene":{},"realizations":1,"seed":1,"axes":[{"path":"x","min":1,"max":2,"samples":2,"sampling":"halton"}]}"#,
        );
        assert_eq!(f, "axes[0].sampling");
        assert!(m.contains("halton"), "{m}");
        let (f, _) = field_of(r#"{"name":"a","scene":{},"realizations":-1,"seed":1}"#);
        assert_eq!(f, "realizations");
    }

    #[test]
    fn syntax_errors_are_malformed() {
        assert!(matches!(
            parse_json::<SweepRequest>(b"{\"name\": "),
            Err(AppError::MalformedJson(_))
        ));
        assert!(matches!(
            parse_json::<SweepRequest>(br#"{"name":"a","scene":{},"realizations":1,"seed":1} x"#),
            Err(AppError::MalformedJson(_))
        ));
    }
}
