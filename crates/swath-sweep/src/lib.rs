//! swath-sweep: experiments at scale. One TOML file describes an experiment — a base scenario,
//! fixed overrides, grid axes, random axes and seeds per point ([`Experiment`]) — and
//! [`sweep()`] runs it on all cores into a folder of one record per run, resumable after a kill,
//! optionally one [`Shard`] of it, then writes the table of results ([`table`]) as CSV and
//! Parquet. [`merge()`] joins the folders of shards into the table an unsharded sweep writes,
//! byte for byte.
//!
//! The file format is in `docs/experiments.md`; the folder layout in [`sweep`](mod@sweep).
//!
//! ```
//! use std::path::Path;
//! use swath_sweep::{Experiment, Shard, SweepOptions, sweep};
//!
//! let text = r#"
//! scenario = "straight-wall"
//! set = ["duration=1.0", "metrics.settle_time=0.5"]
//! seeds = 2
//! [[grid]]
//! key = "formation.gains.a"
//! values = [1.0, 2.0]
//! "#;
//! let experiment = Experiment::from_toml_str(text, "doc", Path::new("."), "doc.toml")?;
//! assert_eq!(experiment.runs(), 4);
//! let out = tempfile::tempdir()?;
//! let options = SweepOptions { threads: 2, shard: Shard::ALL, stop: None };
//! let summary = sweep(&experiment, out.path(), &options, &|_| {})?;
//! assert_eq!((summary.runs, summary.failed), (4, 0));
//! let csv = std::fs::read_to_string(out.path().join("results.csv"))?;
//! assert!(csv.starts_with("run,point,seed,formation.gains.a,error,"));
//! assert_eq!(csv.lines().count(), 5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod error;
pub mod experiment;
mod random;
mod shard;
pub mod sweep;
pub mod table;

pub use error::SweepError;
pub use experiment::{Experiment, RunSpec};
pub use shard::{MAX_SHARDS, Shard};
pub use sweep::{MergeSummary, Progress, SweepOptions, SweepSummary, merge, sweep};
