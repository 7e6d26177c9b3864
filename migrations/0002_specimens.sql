-- grainfrac sweep server schema, version 2: the specimen picture of a realization.
-- One row per job at most, written in the same transaction as the job's results row and only
-- when that row is newly stored. The SVG text is kept byte for byte as the worker posted it.

CREATE TABLE specimens (
    job_id  INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    svg     TEXT    NOT NULL
);
