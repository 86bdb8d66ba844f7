//! shadel's benchmark harness (`shadel bench SUITE.toml --out DIR`): runs a suite of scenes ×
//! methods × seeds ([`suite`]), scores every frame against CPU references in method-independent
//! regions ([`masks`], [`metrics`]) with GPU time and GPU-counted rays as the cost axes
//! ([`run`]), and writes a tidy CSV, a markdown report with equal-time and equal-rays tables,
//! plots, image strips and the images themselves ([`report`]). A suite splits over job runners
//! by [`shard`]: each shard runs a deterministic share of the runs, and their folders merge into
//! the report one run would write.
//!
//! ```no_run
//! use shadel_bench::{report, run, suite::Suite};
//! use shadel_engine::gpu::{GpuConfig, GpuContext};
//! let suite = Suite::load("benches/suite.toml".as_ref(), true).unwrap();
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let results = run::run_suite(&ctx, &suite, &mut |_, _, _| {}).unwrap();
//! report::write("out/bench".as_ref(), &suite, &results, &ctx.report().name).unwrap();
//! ```

pub mod image_io;
pub mod masks;
pub mod metrics;
pub mod report;
pub mod run;
pub mod shard;
pub mod suite;
