//! Benchmark suites (`benches/suite.toml`): which scenes, which methods with which options, at
//! what size, for how many frames, with which seeds, against references at what spp.
//!
//! ```toml
//! size = [64, 64]
//! frames = 24
//! seeds = [1, 2, 3, 4]
//! reference_spp = 1024
//! exposure = 1.0
//! time_budgets_ms = [50, 100, 200, 400]     # optional: else fractions of the fastest run
//!
//! [quick]                                   # `--quick`: overrides for a smoke run
//! size = [24, 24]
//! frames = 4
//! seeds = [1, 2]
//! reference_spp = 16
//! same_frames = true                        # every method the suite's frames (no probe)
//! scenes = ["cornell", "moving"]
//!
//! [[scene]]
//! path = "../scenes/cornell.toml"            # relative to the suite file
//! name = "cornell-256"                       # optional (default: the file's stem)
//! series = "pixels"                          # optional: a growth series (pixels, triangles,
//!                                            # instances) the report fits costs against
//!
//! [[method]]
//! method = "os-htex"
//! samples = 2
//! ```

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::Deserialize;
use shadel_engine::options::{Method, RenderOptions, RenderOverrides};
use shadel_engine::scene::Scene;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteFile {
    size: [u32; 2],
    frames: u32,
    seeds: Vec<u32>,
    reference_spp: u32,
    #[serde(default = "one")]
    exposure: f32,
    #[serde(default)]
    bounces: Option<u32>,
    #[serde(default)]
    time_budgets_ms: Vec<f64>,
    #[serde(default)]
    ray_budgets: Vec<f64>,
    #[serde(default)]
    thresholds: Vec<f64>,
    #[serde(default)]
    same_frames: bool,
    quick: Option<QuickFile>,
    scene: Vec<SceneEntry>,
    method: Vec<MethodEntry>,
}

fn one() -> f32 {
    1.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct QuickFile {
    size: Option<[u32; 2]>,
    frames: Option<u32>,
    seeds: Option<Vec<u32>>,
    reference_spp: Option<u32>,
    same_frames: Option<bool>,
    scenes: Option<Vec<String>>,
}

/// What a growth series varies, and the report's x axis for it.
#[derive(Deserialize, serde::Serialize, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Series {
    /// The image's pixels.
    Pixels,
    /// The scene's triangles.
    Triangles,
    /// The scene's instances.
    Instances,
}

impl Series {
    pub fn name(self) -> &'static str {
        match self {
            Series::Pixels => "pixels",
            Series::Triangles => "triangles",
            Series::Instances => "instances",
        }
    }
}

/// One scene of a suite.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct SceneEntry {
    pub path: PathBuf,
    /// Its name in the report, the CSV and file names (default: the file's stem); two entries of
    /// one scene file (at two sizes, say) need names of their own.
    pub name: Option<String>,
    /// A growth series it belongs to: the report fits each cost of each method against the
    /// series' variable over its scenes on log-log axes (the slope: how the cost grows).
    pub series: Option<Series>,
    /// Frames (default: the suite's).
    pub frames: Option<u32>,
    pub size: Option<[u32; 2]>,
}

/// One method of a suite: the method, a label for the report, and its options under the names
/// the CLI takes ([`RenderOverrides`]: `lod_bias = -1.0`, `primary = "ray"`, `fallback = false`;
/// each left out takes the scene's value or the engine's default). Size, frames and seed are the
/// suite's, not a method's.
#[derive(Clone, Debug, Deserialize)]
#[serde(try_from = "toml::Table")]
pub struct MethodEntry {
    pub method: Method,
    /// A name for the report (default: the method's).
    pub label: Option<String>,
    pub options: RenderOverrides,
}

impl TryFrom<toml::Table> for MethodEntry {
    type Error = String;
    fn try_from(mut t: toml::Table) -> Result<Self, String> {
        let method = match t.remove("method") {
            Some(toml::Value::String(m)) => m.parse::<Method>().map_err(|e| e.to_string())?,
            _ => return Err("a [[method]] needs `method = \"NAME\"`".into()),
        };
        let label = match t.remove("label") {
            None => None,
            Some(toml::Value::String(l)) => Some(l),
            Some(v) => return Err(format!("label {v}: expected a string")),
        };
        if let Some(key) = ["size", "frames", "seed"].into_iter().find(|k| t.contains_key(*k)) {
            return Err(format!(
                "method `{}`: `{key}` is set for the whole suite (or per scene), not per method",
                label.as_deref().unwrap_or(method.name())
            ));
        }
        let options = toml::Value::Table(t).try_into().map_err(|e: toml::de::Error| {
            format!("method `{}`: {}", label.as_deref().unwrap_or(method.name()), e.message())
        })?;
        Ok(MethodEntry { method, label, options })
    }
}

impl SceneEntry {
    /// Its name: `name`, else the file's stem.
    pub fn name(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
        })
    }
}

impl MethodEntry {
    pub fn label(&self) -> String {
        self.label.clone().unwrap_or_else(|| self.method.name().to_string())
    }

    /// The render options of this method on `scene`.
    pub fn options(
        &self,
        scene: &Scene,
        (width, height): (u32, u32),
        frames: u32,
        bounces: Option<u32>,
        seed: u32,
    ) -> Result<RenderOptions> {
        let mut o = RenderOptions {
            width,
            height,
            frames,
            seed,
            ..RenderOptions::for_scene(scene, self.method)
        };
        if let Some(b) = bounces {
            o.bounces = b;
        }
        self.options
            .apply(&mut o)
            .map_err(|e| anyhow::anyhow!("method `{}`: {e}", self.label()))?;
        Ok(o)
    }
}

/// Checks that `names` (of `kind`) can name files and CSV rows: letters, digits, '-', '_' and
/// '.' only, none empty, no two alike (`twice` says so).
fn file_names(kind: &str, twice: &str, names: impl Iterator<Item = String>) -> Result<(), String> {
    let mut names: Vec<String> = names.collect();
    if let Some(bad) = names.iter().find(|n| {
        n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
    }) {
        return Err(format!("{kind} {bad:?}: use letters, digits, '-', '_' and '.' only"));
    }
    let n = names.len();
    names.sort();
    names.dedup();
    if names.len() != n {
        return Err(twice.to_string());
    }
    Ok(())
}

/// A loaded suite (after `--quick` overrides).
#[derive(Clone, Debug)]
pub struct Suite {
    pub path: PathBuf,
    pub size: (u32, u32),
    pub frames: u32,
    pub seeds: Vec<u32>,
    pub reference_spp: u32,
    /// Tone-mapping exposure (a multiplier before sRGB encoding) for FLIP and the image strips.
    pub exposure: f32,
    pub bounces: Option<u32>,
    pub time_budgets_ms: Vec<f64>,
    pub ray_budgets: Vec<f64>,
    /// relMSE thresholds of the time-and-rays-to-reach table.
    pub thresholds: Vec<f64>,
    /// Every method runs `frames` frames, also on static scenes, where each would otherwise run
    /// as many as take it the slowest one's time and rays. For judging a variant's cost (the
    /// frame-by-frame table) in a fraction of the time: the equal-time errors then compare
    /// different budgets.
    pub same_frames: bool,
    pub scenes: Vec<SceneEntry>,
    pub methods: Vec<MethodEntry>,
    /// How the scenes are loaded (the CLI's `--smooth-angle`).
    pub load: shadel_engine::scene::LoadOptions,
    /// The suite file as read, and whether `[quick]` applied: what a shard records, so that
    /// `shadel bench merge` rebuilds this suite without the file ([`Suite::parse`]).
    pub text: String,
    pub quick: bool,
}

impl Suite {
    /// Reads `path`; `quick` applies its `[quick]` table.
    pub fn load(path: &Path, quick: bool) -> Result<Suite> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Suite::parse(&text, path, quick)
    }

    /// A suite from its file's `text`, as if read from `path` (scene paths are relative to its
    /// folder).
    pub fn parse(text: &str, path: &Path, quick: bool) -> Result<Suite> {
        let f: SuiteFile = toml::from_str(text).with_context(|| format!("{}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut scenes: Vec<SceneEntry> =
            f.scene.iter().map(|s| SceneEntry { path: dir.join(&s.path), ..s.clone() }).collect();
        let (mut size, mut frames, mut seeds, mut spp, mut same_frames) =
            (f.size, f.frames, f.seeds, f.reference_spp, f.same_frames);
        if quick {
            let q = f
                .quick
                .as_ref()
                .with_context(|| format!("{}: --quick needs a [quick] table", path.display()))?;
            size = q.size.unwrap_or(size);
            frames = q.frames.unwrap_or(frames);
            seeds = q.seeds.clone().unwrap_or(seeds);
            spp = q.reference_spp.unwrap_or(spp);
            same_frames = q.same_frames.unwrap_or(same_frames);
            if let Some(names) = &q.scenes {
                scenes.retain(|s| names.iter().any(|n| *n == s.name()));
                for s in scenes.iter_mut() {
                    s.frames = None;
                    s.size = None;
                }
            }
        }
        let what = |m: &str| format!("{}: {m}", path.display());
        if size[0] == 0
            || size[1] == 0
            || frames < 2
            || seeds.is_empty()
            || spp == 0
            || scenes.is_empty()
            || f.method.is_empty()
        {
            bail!(what(
                "needs a size, at least 2 frames, a seed, a reference spp, a scene and a method"
            ));
        }
        if !(f.exposure.is_finite() && f.exposure > 0.0) {
            bail!(what("exposure must be positive"));
        }
        // Labels and scene names name output files and CSV rows.
        file_names(
            "method label",
            "two methods share a label; give one a `label`",
            f.method.iter().map(|m| m.label()),
        )
        .map_err(|e| anyhow::anyhow!(what(&e)))?;
        file_names(
            "scene name",
            "two scenes share a name; give one a `name`",
            scenes.iter().map(|s| s.name()),
        )
        .map_err(|e| anyhow::anyhow!(what(&e)))?;
        let thresholds =
            if f.thresholds.is_empty() { vec![0.1, 0.03, 0.01, 0.003] } else { f.thresholds };
        Ok(Suite {
            path: path.into(),
            size: (size[0], size[1]),
            frames,
            seeds,
            reference_spp: spp,
            exposure: f.exposure,
            bounces: f.bounces,
            time_budgets_ms: f.time_budgets_ms,
            ray_budgets: f.ray_budgets,
            thresholds,
            same_frames,
            scenes,
            methods: f.method,
            load: Default::default(),
            text: text.to_string(),
            quick,
        })
    }
}
