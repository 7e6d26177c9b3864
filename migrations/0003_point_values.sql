-- grainfrac sweep server schema, version 3: the per-point value lists in chunks.
-- The peak stress, E and ν of every result of a point (little-endian f64 bytes, in storing
-- order) feed the order statistics and the Weibull fit. They were one blob per point in
-- point_stats, which every stored result rewrote whole: at 1,000 realizations a point 24 KB per
-- result, growing with each, so quadratic in time and WAL bytes. Now a result appends to its
-- point's last chunk of at most 1,024 values (8 KB per list).

CREATE TABLE point_values (
    point_id  INTEGER NOT NULL REFERENCES points(id),
    sweep_id  INTEGER NOT NULL REFERENCES sweeps(id),
    chunk     INTEGER NOT NULL,
    peak      BLOB    NOT NULL,
    e         BLOB    NOT NULL,
    nu        BLOB    NOT NULL,
    PRIMARY KEY (point_id, chunk)
);
CREATE INDEX point_values_sweep ON point_values (sweep_id);

-- Existing lists become chunk 0 of their point (of any length: later results go to chunk
-- (n − 1) / 1024, so the lists stay complete and the new chunks short).
INSERT INTO point_values (point_id, sweep_id, chunk, peak, e, nu)
SELECT point_id, sweep_id, 0, peak_values, e_values, nu_values FROM point_stats WHERE n > 0;

ALTER TABLE point_stats DROP COLUMN peak_values;
ALTER TABLE point_stats DROP COLUMN e_values;
ALTER TABLE point_stats DROP COLUMN nu_values;
