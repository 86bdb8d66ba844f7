//! Graphs declared in TOML. Versions are assigned in declaration order, as the builder does:
//! a node reads the latest version written by the nodes above it; `name@N` names a version
//! explicitly (so a file can say anything the data can, cycles included, and validation
//! catches it). `name.history` is the history view of a persistent resource.
//!
//! ```toml
//! outputs = ["image"]              # top-level keys come before the [[tables]]
//!
//! [[resource]]
//! name = "values"
//! buffer = { size = 4096 }
//! lifetime = "imported"            # transient (default) | persistent | persistent-history | imported
//! before = "transfer"              # imported only: shader-read | shader-write | ... | none
//! after = "none"
//!
//! [[resource]]
//! name = "image"
//! image = { width = 64, height = 64, format = "rgba32f" }
//!
//! [[node]]
//! name = "scan"
//! shader = "rg_test_scan"          # resolved by the caller
//! spec = { N = 4096 }                                 # by the shader's constant name
//! uses = [{ read = "values" }, { write = "image" }]   # binding order
//! dispatch = { extent = "image", local = [8, 8] }     # or { threads = [w, h, 1] }, { fixed = [1, 1, 1] } or { indirect = "args", offset = 0 }
//! feature = "gi"                   # optional
//! phase = "front"                  # optional: what phase timing groups it in
//! external = true                  # binds the engine's set 1 (scene data)
//! ```

use std::collections::HashMap;

use ash::vk;
use serde::Deserialize;

use crate::desc::*;

/// Why a graph file could not be read. Each names the element.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FileError {
    #[error("graph file: {0}")]
    Syntax(String),
    #[error("graph file: {element}: {message}")]
    Invalid { element: String, message: String },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GraphFile {
    #[serde(default)]
    resource: Vec<ResourceFile>,
    #[serde(default)]
    node: Vec<NodeFile>,
    #[serde(default)]
    outputs: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ResourceFile {
    name: String,
    buffer: Option<BufferFile>,
    image: Option<ImageFile>,
    #[serde(default = "transient")]
    lifetime: String,
    before: Option<String>,
    after: Option<String>,
}

fn transient() -> String {
    "transient".into()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BufferFile {
    size: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ImageFile {
    width: u32,
    height: u32,
    format: String,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum UseFile {
    Read(String),
    Write(String),
    ReadWrite(String),
}

#[derive(Deserialize)]
#[serde(untagged, deny_unknown_fields)]
enum DispatchFile {
    Fixed { fixed: [u32; 3] },
    Threads { threads: [u32; 3] },
    Extent { extent: String, local: [u32; 2], element_bytes: Option<u32> },
    Indirect { indirect: String, offset: Option<u64> },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeFile {
    name: String,
    shader: String,
    entry_point: Option<String>,
    /// Specialization constants by name: `spec = { N = 4096 }`.
    #[serde(default)]
    spec: std::collections::BTreeMap<String, u32>,
    #[serde(default)]
    uses: Vec<UseFile>,
    dispatch: Option<toml::Value>,
    feature: Option<String>,
    #[serde(default)]
    external: bool,
    phase: Option<String>,
}

fn parse_access(element: &str, s: &str) -> Result<Access, FileError> {
    Ok(match s {
        "shader-read" => Access::ShaderRead,
        "shader-write" => Access::ShaderWrite,
        "shader-read-write" => Access::ShaderReadWrite,
        "indirect-read" => Access::IndirectRead,
        "transfer" => Access::Transfer,
        "none" => Access::None,
        other => {
            return Err(FileError::Invalid {
                element: element.into(),
                message: format!("unknown access `{other}` (shader-read, shader-write, shader-read-write, indirect-read, transfer, none)"),
            })
        }
    })
}

fn parse_format(element: &str, s: &str) -> Result<vk::Format, FileError> {
    Ok(match s {
        "r32ui" => vk::Format::R32_UINT,
        "r32f" => vk::Format::R32_SFLOAT,
        "rgba8" => vk::Format::R8G8B8A8_UNORM,
        "rg32ui" => vk::Format::R32G32_UINT,
        "rg32f" => vk::Format::R32G32_SFLOAT,
        "rgba16f" => vk::Format::R16G16B16A16_SFLOAT,
        "rgba32ui" => vk::Format::R32G32B32A32_UINT,
        "rgba32f" => vk::Format::R32G32B32A32_SFLOAT,
        other => {
            return Err(FileError::Invalid {
                element: element.into(),
                message: format!("unknown image format `{other}`"),
            })
        }
    })
}

/// Parses a TOML graph. `shader` resolves shader names to SPIR-V.
pub fn load_toml(text: &str, shader: impl Fn(&str) -> Option<Shader>) -> Result<Graph, FileError> {
    let file: GraphFile = toml::from_str(text).map_err(|e| FileError::Syntax(e.to_string()))?;
    let mut b = GraphBuilder::new();
    let mut ids: HashMap<String, ResourceId> = HashMap::new();
    let mut version: HashMap<ResourceId, u32> = HashMap::new();
    for (i, r) in file.resource.iter().enumerate() {
        let element = format!("resource[{i}] `{}`", r.name);
        let lifetime = match r.lifetime.as_str() {
            "transient" => Lifetime::Transient,
            "persistent" => Lifetime::Persistent { history: false },
            "persistent-history" => Lifetime::Persistent { history: true },
            "imported" => Lifetime::Imported {
                before: parse_access(&element, r.before.as_deref().unwrap_or("none"))?,
                after: parse_access(&element, r.after.as_deref().unwrap_or("none"))?,
            },
            other => {
                return Err(FileError::Invalid {
                    element,
                    message: format!("unknown lifetime `{other}`"),
                })
            }
        };
        let id = match (&r.buffer, &r.image) {
            (Some(buf), None) => b.buffer(&r.name, BufferDesc { size: buf.size }, lifetime).id,
            (None, Some(img)) => {
                let format = parse_format(&element, &img.format)?;
                b.image(
                    &r.name,
                    ImageDesc { width: img.width, height: img.height, format },
                    lifetime,
                )
                .id
            }
            _ => {
                return Err(FileError::Invalid {
                    element,
                    message: "needs exactly one of `buffer` or `image`".into(),
                })
            }
        };
        ids.insert(r.name.clone(), id);
        if lifetime == (Lifetime::Persistent { history: true }) {
            ids.insert(format!("{}.history", r.name), ResourceId(id.0 + 1));
        }
    }
    // "name" → latest version; "name@N" → version N.
    let resolve = |element: &str,
                   s: &str,
                   version: &HashMap<ResourceId, u32>|
     -> Result<(ResourceId, u32), FileError> {
        let (name, explicit) = match s.rsplit_once('@') {
            Some((n, v)) => {
                let v = v.parse::<u32>().map_err(|_| FileError::Invalid {
                    element: element.into(),
                    message: format!("bad version in `{s}`"),
                })?;
                (n, Some(v))
            }
            None => (s, None),
        };
        let id = *ids.get(name).ok_or_else(|| FileError::Invalid {
            element: element.into(),
            message: format!("no resource named `{name}`"),
        })?;
        Ok((id, explicit.unwrap_or_else(|| version.get(&id).copied().unwrap_or(0))))
    };
    let mut graph_nodes = Vec::new();
    for (i, n) in file.node.iter().enumerate() {
        let element = format!("node[{i}] `{}`", n.name);
        let sh = shader(&n.shader).ok_or_else(|| FileError::Invalid {
            element: element.clone(),
            message: format!("unknown shader `{}`", n.shader),
        })?;
        let mut uses = Vec::new();
        let mut bumps = Vec::new();
        for u in &n.uses {
            let (s, access) = match u {
                UseFile::Read(s) => (s, Access::ShaderRead),
                UseFile::Write(s) => (s, Access::ShaderWrite),
                UseFile::ReadWrite(s) => (s, Access::ShaderReadWrite),
            };
            let (id, v) = resolve(&element, s, &version)?;
            uses.push(Use { resource: id, version: v, access });
            if access.writes() {
                bumps.push((id, v + 1));
            }
        }
        let dispatch = match &n.dispatch {
            None => Dispatch::Fixed([1, 1, 1]),
            Some(value) => {
                let d: DispatchFile = value.clone().try_into().map_err(|_| FileError::Invalid {
                    element: element.clone(),
                    message: format!("dispatch {value} is not {{ fixed = [x, y, z] }}, {{ threads = [x, y, z] }}, {{ extent = \"name\", local = [x, y] }} or {{ indirect = \"name\", offset = N }}"),
                })?;
                match d {
                    DispatchFile::Fixed { fixed } => Dispatch::Fixed(fixed),
                    DispatchFile::Threads { threads } => Dispatch::Threads(threads),
                    DispatchFile::Extent { extent, local, element_bytes } => {
                        let (id, _) = resolve(&element, &extent, &version)?;
                        Dispatch::FromExtent {
                            resource: id,
                            local,
                            element_bytes: element_bytes.unwrap_or(4),
                        }
                    }
                    DispatchFile::Indirect { indirect, offset } => {
                        let (id, v) = resolve(&element, &indirect, &version)?;
                        uses.push(Use { resource: id, version: v, access: Access::IndirectRead });
                        Dispatch::Indirect { buffer: id, offset: offset.unwrap_or(0) }
                    }
                }
            }
        };
        for (id, v) in bumps {
            version.insert(id, v);
        }
        graph_nodes.push(Node {
            name: n.name.clone(),
            shader: sh,
            fragment: None,
            entry_point: n.entry_point.clone().unwrap_or_else(|| "main".into()),
            spec_constants: n.spec.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            push_constants: Vec::new(),
            uses,
            dispatch,
            feature: n.feature.clone(),
            external: n.external,
            phase: n.phase.clone(),
        });
    }
    let mut graph = b.build();
    graph.nodes = graph_nodes;
    for o in &file.outputs {
        graph.outputs.push(resolve("outputs", o, &version)?);
    }
    Ok(graph)
}
