//! The dashboard: one HTML page, its script and its style sheet, all compiled into the binary
//! (no CDN, no build step), served at `/` (sweep list) and `/sweeps/{id}` (one sweep). The page
//! reads only this server's own `/api/v1` and draws its charts as SVG in the browser, so it
//! works with no internet.

use axum::Router;
use axum::http::header::{CACHE_CONTROL, CONTENT_TYPE};
use axum::response::{Html, IntoResponse};
use axum::routing::get;

use crate::state::AppState;

/// The page shell; the script fills it from the API.
pub const INDEX_HTML: &str = include_str!("../../dashboard/index.html");
/// The dashboard's script: API polling, views and SVG charts.
pub const APP_JS: &str = include_str!("../../dashboard/app.js");
/// The dashboard's style sheet.
pub const APP_CSS: &str = include_str!("../../dashboard/app.css");
/// The favicon (a grain mosaic).
pub const FAVICON_SVG: &str = include_str!("../../dashboard/favicon.svg");

/// The dashboard routes: the page at `/` and `/sweeps/{id}`, its assets under `/dashboard/`.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(page))
        .route("/sweeps/{id}", get(page))
        .route("/dashboard/app.js", get(app_js))
        .route("/dashboard/app.css", get(app_css))
        .route("/dashboard/favicon.svg", get(favicon))
}

async fn page() -> Html<&'static str> {
    Html(INDEX_HTML)
}

/// An embedded asset with its type; revalidated on every load so an upgraded binary's page
/// is never mixed with a cached older script.
fn asset(kind: &'static str, body: &'static str) -> impl IntoResponse {
    ([(CONTENT_TYPE, kind), (CACHE_CONTROL, "no-cache")], body)
}

async fn app_js() -> impl IntoResponse {
    asset("text/javascript; charset=utf-8", APP_JS)
}

async fn app_css() -> impl IntoResponse {
    asset("text/css; charset=utf-8", APP_CSS)
}

async fn favicon() -> impl IntoResponse {
    asset("image/svg+xml", FAVICON_SVG)
}
