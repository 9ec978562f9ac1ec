//! swath-sim: the world and the robots' bodies around the laws of `swath-core`.
//!
//! - [`scenario`]: TOML scenarios, validated in two stages into a [`scenario::Scenario`].
//! - [`wall::Wall`]: ellipse, sine, polyline and circle walls; ray casts and closest points
//!   through parry2d-f64.
//! - [`sensing`]: range sensors, the followers' relative sensor, the message link.
//! - [`actuators::DiffDrive`]: differential-drive wheel limits.
//! - [`motion::Integration`]: the motion model (the exact arc; forward Euler for reproductions).
//! - [`sim::Simulation`]: the time loop (world → sensors → controllers → limits → exact arc),
//!   observed through the [`sim::Observer`] trait.
//! - [`crowd::Crowd`]: many formations in one world sharing one wall, whose rays see every
//!   robot, stepped in phases in parallel.
//! - [`bench`](mod@bench) and [`chains`]: the workloads and the long-chain study of issue 5.
//! - [`metrics`] and [`record`]: ground-truth metrics and the streaming, atomic run folder.
//!
//! ```
//! use swath_sim::scenario::load;
//! use swath_sim::sim::Simulation;
//!
//! let (scenario, _) = load("straight-wall", &["duration=5".into(), "metrics.settle_time=1".into()], None)?;
//! let metrics = Simulation::new(scenario)?.run(&mut ())?;
//! assert_eq!(metrics.followers.len(), 2);
//! assert!(metrics.leader.wall_err.unwrap().max < 1e-9); // it starts on its path
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod actuators;
pub mod bench;
pub mod chains;
pub mod coverage;
pub mod crowd;
pub mod csv_reader;
pub mod metrics;
pub mod mission;
pub mod motion;
pub mod record;
pub mod rng;
pub mod scenario;
pub mod sensing;
pub mod sim;
pub mod wall;

/// The README's Rust examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;
