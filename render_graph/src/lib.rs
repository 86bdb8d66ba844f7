//! shadel-rg: a declarative compute render graph on Vulkan (ash).
//!
//! A graph is data ([`Graph`]): resources (buffers and images; transient, persistent with an
//! optional history, or imported from the engine) and compute nodes (shader, specialization and
//! push constants, bindings as (resource, version, access), a dispatch size, an optional feature
//! condition). [`compile`](fn@compile) turns it into a schedule in named, separately tested steps: validate,
//! cull, order, alias, synchronize, descriptor layouts. [`export`] writes the schedule as
//! Graphviz dot or JSON. [`Executor`] makes the resources and pipelines and records frames into
//! the engine's command buffer with a debug label per node and timestamps per node or per phase
//! ([`Timing`]), returning [`FrameTimings`]. The crate knows nothing about scenes or Htex.
//!
//! ```
//! use shadel_rg::*;
//! static SPIRV: [u8; 0] = [];
//! let sh = |name| Shader { name, spirv: &SPIRV };
//! let mut g = GraphBuilder::new();
//! let mut values = g.buffer("values", BufferDesc { size: 4096 }, Lifetime::Transient);
//! let mut sums = g.buffer("sums", BufferDesc { size: 4096 }, Lifetime::Transient);
//! let mut debug = g.buffer("debug", BufferDesc { size: 64 }, Lifetime::Transient);
//! g.node("fill", sh("fill")).write(&mut values).dispatch(Dispatch::Fixed([16, 1, 1]));
//! g.node("scan", sh("scan")).read(&values).write(&mut sums);
//! g.node("inspect", sh("inspect")).read(&values).write(&mut debug); // nobody reads `debug`
//! g.output(&sums);
//!
//! let compiled = compile(&g.build(), &[]).unwrap();
//! assert!(compiled.runs("fill") && compiled.runs("scan") && !compiled.runs("inspect"));
//! assert!(!compiled.allocates("debug"));
//! // `scan` reads what `fill` wrote: one read-after-write barrier before it.
//! assert_eq!(compiled.sync.before[1][0].hazard, Hazard::ReadAfterWrite);
//! println!("{}", export::to_dot(&compiled));
//! ```

pub mod compile;
pub mod desc;
pub mod execute;
pub mod export;
pub mod file;
pub mod pipeline;
pub mod reflect;
pub mod vkutil;

pub use compile::{compile, Barrier, CompileError, CompiledGraph, CullReason, Hazard};
pub use desc::*;
pub use execute::{
    timestamp_ms, ExecuteError, Executor, ExternalSet, FaceCull, FrameTimings, Imported,
    RasterDraw, RgDevice, Timing,
};
