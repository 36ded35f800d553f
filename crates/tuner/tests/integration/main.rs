//! The tuner crate's integration tests, one module per behaviour, built as
//! one test binary, not one per file (each linked the whole crate; CI's test build
//! was mostly links).
//!
//! Run one behaviour with `cargo test -p tuner --test integration <module name>`.

#[path = "../common/mod.rs"]
mod common;

mod als_bad_inputs_are_named_errors;
mod als_psd_recovers_full_covariances;
mod als_recovers_known_covariances;
mod als_time_varying_recovers_lti_covariances;
mod als_time_varying_recovers_robot_noise;
mod bad_inputs_give_named_errors;
mod identification_recovers_physical_parameters;
mod lambda_recovers_the_generating_noise;
mod multistart_finds_the_global_minimum;
mod noise_parameterisations_match_their_definitions;
mod riccati_gain_is_exact_or_a_named_error;
mod sim1_tuning_lowers_the_tool_error;
mod sqp_solves_bounded_problems;
