//! The workspace's cross-crate integration tests, one module per behaviour, built as one
//! test binary (linking two dozen binaries against the whole stack was most of CI's test
//! build). `real_time_path_allocates_nothing` stays a binary of its own: its counting
//! global allocator must see only its own test's allocations.
//!
//! Run one behaviour with `cargo test --test integration <module name>`.

#[path = "../common/mod.rs"]
mod common;

mod batches_equal_their_columns_alone;
mod default_noise_and_prior_are_physical;
mod discretisations_obey_their_theory;
mod filter_errors_name_robot_states;
mod flexibility_file_round_trips;
mod flexible_modes_lie_where_the_model_puts_them;
mod gyro_measures_the_tool_angular_velocity;
mod inverse_kinematics_round_trips;
mod long_runs_keep_the_filter_sound;
mod model_jacobians_match_finite_differences;
mod noise_free_sim_tracks_the_reference_path;
mod pose_bound_floors_position_and_orientation;
mod pose_ik_round_trips;
mod rigid_arm_obeys_lagrangian_mechanics;
mod robot_filter_equals_the_filter_it_wraps;
mod robot_helpers_return_errors_not_panics;
mod sim_controller_is_stable_in_discrete_time;
mod sim_trajectory_respects_limits;
mod simulated_data_follow_the_true_robot;
mod six_axis_default_is_the_robot_of_model6;
mod six_axis_scenarios_simulate_model6;
mod spatial_path_is_model6s;
mod static_equilibrium_holds_the_arm;
mod tool_pose_jacobian_differentiates_the_tool_pose;
mod urdf_errors_name_the_problem;
mod urdf_loader_reads_only_the_files_it_is_given;
mod urdf_model_equals_closed_form;
