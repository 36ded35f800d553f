//! The ekf crate's integration tests, one module per behaviour, built as
//! one test binary, not one per file (each linked the whole crate; CI's test build
//! was mostly links).
//!
//! Run one behaviour with `cargo test -p ekf --test integration <module name>`.

mod bad_shapes_are_errors_not_panics;
mod errors_name_the_state_component;
mod filters_equal_kalman_on_linear_system;
mod ukf_sigma_points_are_the_textbook_ones;
