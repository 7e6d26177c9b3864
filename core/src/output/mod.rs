//! Result files: summary.json, curve.csv, result.h5 + result.xdmf.
