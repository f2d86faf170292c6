//! The whole-system tests in one test binary (`cargo test --test suite`; one module per file,
//! each file named after what it tests or after its issue, as before). One binary links the
//! library once instead of once per file, which took most of the test build's time. The
//! allocation-counting test keeps its own binary: its counting allocator would see every
//! other test's allocations.

mod common;

mod con2prim_roundtrip;
mod conservation;
mod dust_geodesics;
mod flrw_expansion;
mod issue_11_boundary;
mod issue_11_cold_start;
mod issue_11_exact_hook;
mod issue_11_kernels;
mod issue_11_lattices;
mod issue_11_problems_2d;
mod issue_11_reconstruction;
mod issue_13_matrix_forces;
mod issue_13_michel;
mod issue_14_block_steps;
mod issue_14_leapfrog;
mod issue_15_render;
mod issue_15_runs;
mod issue_15_yt;
mod issue_16_entropy;
mod issue_16_self_gravity;
mod issue_16_stars;
mod issue_3_marti_mueller_1;
mod issue_3_wall_shock;
mod issue_4_scenes;
mod issue_5_generators;
mod issue_5_michel;
mod issue_6_speed;
mod spacetimes_agree;
mod sr_limit;
mod symmetries;
