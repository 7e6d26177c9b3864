//! `ApiJson<T>`: a JSON body extractor whose errors name the offending field.
//!
//! axum's own `Json` reports errors as plain text; clients of this API get
//! `{"error": {"code", "message", "field"}}` instead: 400 when the body is not JSON, 422 when a
//! field is wrong, missing or unknown (with its dotted path), 413 past the body size limit.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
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
