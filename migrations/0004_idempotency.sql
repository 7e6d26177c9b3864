-- grainfrac sweep server schema, version 4: idempotent sweep submission.
-- `POST /api/v1/sweeps` may carry an `Idempotency-Key` header. The sweep it creates keeps the
-- key and a SHA-256 of the canonical request body, so that the same key with the same body
-- answers the existing sweep (200) instead of queueing it again, and the same key with another
-- body is refused (409). Sweeps submitted without a key keep NULL in both (NULLs never collide
-- in a UNIQUE index).

ALTER TABLE sweeps ADD COLUMN idempotency_key TEXT;
ALTER TABLE sweeps ADD COLUMN request_sha256 TEXT;
CREATE UNIQUE INDEX sweeps_idempotency_key ON sweeps (idempotency_key);
