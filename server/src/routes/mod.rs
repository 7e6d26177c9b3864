//! One module per resource: its routes, request/response types and SQL.

pub mod jobs;
pub mod ops;
pub mod results;
pub mod sweeps;
