//! Integration tests and benchmarks of the flexrobot workspace live in `tests/` and `benches/`.
