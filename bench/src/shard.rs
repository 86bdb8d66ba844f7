//! A suite split over job runners: `shadel bench SUITE --shard I/N --out DIR` runs a
//! deterministic share of the suite's runs (scene × method × seed; a scene's seed with all its
//! methods, [`run_groups`]) and writes a shard folder;
//! `shadel bench merge DIR… --out OUT` reads the folders back into the results one unsharded run
//! would have and writes its report. What a shard folder holds:
//!
//! - `results.csv`: the shard's rows, as [`crate::report::csv`] writes them (floats in their
//!   shortest round-trip form, so the merged errors are the shard's bit for bit);
//! - `shard.json`: the shard, the suite's text, the device, and per scene what the CSV lacks
//!   (masks, their shares, each run's memory, warm-up and over-shading);
//! - `{scene}_reference.exr` and `{scene}_{label}.exr` of each method's first run there (the
//!   images the report shows are the first seed's).
//!
//! ```
//! use shadel_bench::shard::Shard;
//! let s: Shard = "2/3".parse().unwrap();
//! assert_eq!((s.index, s.count), (2, 3));
//! assert!("0/3".parse::<Shard>().is_err() && "4/3".parse::<Shard>().is_err());
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::image_io::read_exr;
use crate::metrics::Region;
use crate::report::{csv, write_images, CSV_HEADER};
use crate::run::{image_path, reference_path, FrameRecord, Run, RunKey, SceneResult, METRICS};
use crate::suite::Suite;

/// What `shard.json` says it is; a folder that says otherwise is refused.
pub const FORMAT: &str = "shadel-bench-shard/2";

/// Shard `index` of `count`, 1-based as `--shard I/N` writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parsed = s.split_once('/').and_then(|(i, n)| {
            Some(Shard { index: i.trim().parse().ok()?, count: n.trim().parse().ok()? })
        });
        match parsed {
            Some(sh) if sh.count >= 1 && (1..=sh.count).contains(&sh.index) => Ok(sh),
            _ => Err(format!("{s:?}: expected I/N with 1 ≤ I ≤ N, e.g. 1/4")),
        }
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The suite's runs in groups that a shard takes whole, in the suite's order, with each group's
/// estimated cost: per scene and seed, every method. Their frames stay interleaved in one
/// process, so the report's method-against-method times (and a static scene's equal-time frame
/// counts, probed in that process) compare like with like (absolute times drift between
/// processes). The cost is pixels × frames × methods: on a static scene the equal-time counts
/// give every method the slowest one's time, so frames × pixels measures it there too; the
/// references are not counted (each shard renders, or reads from the cache, those of its own
/// scenes).
pub fn run_groups(suite: &Suite) -> Vec<(Vec<RunKey>, f64)> {
    let mut out = Vec::new();
    for (scene, entry) in suite.scenes.iter().enumerate() {
        let (w, h) = entry.size.map_or(suite.size, |s| (s[0], s[1]));
        let frames = entry.frames.unwrap_or(suite.frames) as f64;
        for seed in 0..suite.seeds.len() {
            let runs: Vec<RunKey> =
                (0..suite.methods.len()).map(|method| RunKey { scene, method, seed }).collect();
            let cost = w as f64 * h as f64 * frames * runs.len() as f64;
            out.push((runs, cost));
        }
    }
    out
}

/// The shard (1-based) of every run, balanced by cost: the costliest group of [`run_groups`]
/// first (ties in the suite's order), each to the shard with the least cost so far (ties to the
/// lowest index). Only the suite decides it, so every job computes the same split.
pub fn assign(suite: &Suite, count: u32) -> BTreeMap<RunKey, u32> {
    let mut groups = run_groups(suite);
    // Stable: equal costs keep the suite's order.
    groups.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut load = vec![0.0f64; count.max(1) as usize];
    let mut out = BTreeMap::new();
    for (runs, cost) in groups {
        let least = (0..load.len()).min_by(|&a, &b| load[a].total_cmp(&load[b])).unwrap_or(0);
        load[least] += cost;
        out.extend(runs.into_iter().map(|k| (k, least as u32 + 1)));
    }
    out
}

impl Shard {
    /// The runs of `suite` this shard takes.
    pub fn runs(&self, suite: &Suite) -> BTreeSet<RunKey> {
        assign(suite, self.count)
            .into_iter()
            .filter(|&(_, s)| s == self.index)
            .map(|(k, _)| k)
            .collect()
    }
}

#[derive(Serialize, Deserialize)]
struct ShardFile {
    format: String,
    shard: String,
    suite_path: PathBuf,
    suite_text: String,
    quick: bool,
    device: String,
    scenes: Vec<ShardScene>,
}

#[derive(Serialize, Deserialize)]
struct ShardScene {
    name: String,
    path: PathBuf,
    size: (u32, u32),
    frames: u32,
    dynamic: bool,
    disoccluded_share: f64,
    seam_share: f64,
    /// The last frame's masks as run lengths, alternating, the first of unmasked pixels.
    disoccluded: Vec<u32>,
    seams: Vec<u32>,
    triangles: u64,
    instances: usize,
    series: Option<crate::suite::Series>,
    #[serde(default)]
    events: Vec<u32>,
    runs: Vec<ShardRun>,
}

#[derive(Serialize, Deserialize)]
struct ShardRun {
    label: String,
    seed: u32,
    warmup_ms: f64,
    memory_bytes: u64,
    overshading: Option<f64>,
    pool_use: Option<f64>,
}

fn run_lengths(mask: &[bool]) -> Vec<u32> {
    let mut out = Vec::new();
    let (mut current, mut n) = (false, 0u32);
    for &m in mask {
        if m != current {
            out.push(n);
            (current, n) = (m, 0);
        }
        n += 1;
    }
    out.push(n);
    out
}

fn from_run_lengths(runs: &[u32], len: usize, what: &str) -> Result<Vec<bool>> {
    let mut out = Vec::with_capacity(len);
    for (i, &n) in runs.iter().enumerate() {
        out.extend(std::iter::repeat_n(i % 2 == 1, n as usize));
    }
    if out.len() != len {
        bail!("{what}: the mask has {} pixels, the image {len}", out.len());
    }
    Ok(out)
}

/// Writes shard `shard`'s folder into `dir` (which exists): see the module's docs.
pub fn write(
    dir: &Path,
    suite: &Suite,
    shard: Shard,
    results: &[SceneResult],
    device: &str,
) -> Result<()> {
    use shadel_engine::atomic_file::write as write_file;
    let path = dir.join("results.csv");
    write_file(&path, csv(results).as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    let mut scenes = Vec::new();
    for r in results {
        write_images(dir, r)?;
        scenes.push(ShardScene {
            name: r.name.clone(),
            path: r.path.clone(),
            size: r.size,
            frames: r.frames,
            dynamic: r.dynamic,
            disoccluded_share: r.disoccluded_share,
            seam_share: r.seam_share,
            disoccluded: run_lengths(&r.disoccluded),
            seams: run_lengths(&r.seams),
            triangles: r.triangles,
            instances: r.instances,
            series: r.series,
            events: r.events.clone(),
            runs: r
                .runs
                .iter()
                .map(|x| ShardRun {
                    label: x.label.clone(),
                    seed: x.seed,
                    warmup_ms: x.warmup_ms,
                    memory_bytes: x.memory_bytes,
                    overshading: x.overshading,
                    pool_use: x.pool_use,
                })
                .collect(),
        });
    }
    let file = ShardFile {
        format: FORMAT.into(),
        shard: shard.to_string(),
        suite_path: suite.path.clone(),
        suite_text: suite.text.clone(),
        quick: suite.quick,
        device: device.into(),
        scenes,
    };
    let path = dir.join("shard.json");
    write_file(&path, serde_json::to_string_pretty(&file)?.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// The frames of every run in a shard's `results.csv`: (scene, label, seed) → records by frame.
fn read_frames(path: &Path) -> Result<BTreeMap<(String, String, u32), Vec<FrameRecord>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines().enumerate();
    if lines.next().map(|(_, l)| l) != Some(CSV_HEADER) {
        bail!("{}: the first line is not the harness's header ({CSV_HEADER})", path.display());
    }
    let mut out: BTreeMap<(String, String, u32), Vec<FrameRecord>> = BTreeMap::new();
    for (i, line) in lines {
        let bad = |why: &str| anyhow::anyhow!("{} line {}: {why}: {line:?}", path.display(), i + 1);
        let cols: Vec<&str> = line.split(',').collect();
        let [scene, label, seed, frame, region, metric, value] = cols[..] else {
            bail!(bad("expected 7 columns"));
        };
        let seed: u32 = seed.parse().map_err(|_| bad("the seed is not a number"))?;
        let frame: usize = frame.parse().map_err(|_| bad("the frame is not a number"))?;
        let value: f64 = value.parse().map_err(|_| bad("the value is not a number"))?;
        let frames = out.entry((scene.into(), label.into(), seed)).or_default();
        if frame > frames.len() {
            bail!(bad("frames out of order"));
        }
        if frame == frames.len() {
            frames.push(FrameRecord::default());
        }
        let rec = &mut frames[frame];
        match (region, metric) {
            ("all", "ms") => rec.ms = value,
            ("all", "front_ms") => rec.front_ms = value,
            ("all", "draw_ms") => rec.draw_ms = value,
            ("all", "rays") => rec.rays = value as u64,
            ("all", "cum_ms" | "cum_rays") => {}
            _ => {
                let region = Region::ALL
                    .iter()
                    .map(|r| r.name())
                    .find(|&r| r == region)
                    .ok_or_else(|| bad("unknown region"))?;
                let metric = METRICS
                    .iter()
                    .copied()
                    .find(|&m| m == metric)
                    .ok_or_else(|| bad("unknown metric"))?;
                rec.errors.insert((region, metric), value);
            }
        }
    }
    Ok(out)
}

/// Reads shard folders back into one run's results: the suite (from the text the shards
/// recorded), the results in the suite's order, and the device (the shards' names, joined where
/// they differ). Refuses folders of different suites, a shard given twice or missing, and a
/// shard whose runs are not the ones its index takes.
pub fn merge(dirs: &[PathBuf]) -> Result<(Suite, Vec<SceneResult>, String)> {
    let mut shards = Vec::new();
    for d in dirs {
        let path = d.join("shard.json");
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!("{}: not a shard folder (cannot read shard.json)", d.display())
        })?;
        let f: ShardFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: malformed", path.display()))?;
        if f.format != FORMAT {
            bail!("{}: format {:?}, this shadel reads {FORMAT:?}", path.display(), f.format);
        }
        let shard: Shard =
            f.shard.parse().map_err(|e| anyhow::anyhow!("{}: shard {e}", path.display()))?;
        shards.push((d.clone(), shard, f));
    }
    let Some((first_dir, first, head)) = shards.first() else { bail!("merge needs shard folders") };
    for (d, s, f) in &shards[1..] {
        if f.suite_text != head.suite_text || f.quick != head.quick || s.count != first.count {
            bail!(
                "{} (shard {s} of {}{}) and {} (shard {first} of {}{}) are not shards of one run",
                d.display(),
                f.suite_path.display(),
                if f.quick { " --quick" } else { "" },
                first_dir.display(),
                head.suite_path.display(),
                if head.quick { " --quick" } else { "" },
            );
        }
    }
    for (k, (d, s, _)) in shards.iter().enumerate() {
        if let Some((other, _, _)) = shards[..k].iter().find(|(_, t, _)| t == s) {
            bail!("shard {s} is given twice: {} and {}", other.display(), d.display());
        }
    }
    if let Some(i) = (1..=first.count).find(|&i| shards.iter().all(|(_, s, _)| s.index != i)) {
        bail!("shard {i}/{} is missing", first.count);
    }
    let suite = Suite::parse(&head.suite_text, &head.suite_path, head.quick)?;
    let split = assign(&suite, first.count);
    let label_index = |l: &str| suite.methods.iter().position(|m| m.label() == l);
    let seed_index = |s: u32| suite.seeds.iter().position(|&x| x == s);
    let mut devices: Vec<String> = Vec::new();
    // Scene index → (its metadata, its runs by (method, seed) index).
    type RunsByKey = BTreeMap<(usize, usize), Run>;
    let mut scenes: BTreeMap<usize, (SceneResult, RunsByKey)> = BTreeMap::new();
    for (dir, shard, f) in &shards {
        if !devices.contains(&f.device) {
            devices.push(f.device.clone());
        }
        let mut frames = read_frames(&dir.join("results.csv"))?;
        let mut taken = BTreeSet::new();
        for sc in &f.scenes {
            let what = format!("{}: scene {}", dir.display(), sc.name);
            let scene = suite
                .scenes
                .iter()
                .position(|e| e.name() == sc.name)
                .with_context(|| format!("{what}: not in the suite"))?;
            let pixels = (sc.size.0 * sc.size.1) as usize;
            let reference = if scenes.contains_key(&scene) {
                Vec::new()
            } else {
                let (w, h, px) = read_exr(&reference_path(dir, &sc.name))?;
                if (w, h) != sc.size {
                    bail!(
                        "{what}: the reference is {w}×{h}, the scene {}×{}",
                        sc.size.0,
                        sc.size.1
                    );
                }
                px
            };
            let entry = scenes.entry(scene).or_insert_with(|| {
                (
                    SceneResult {
                        name: sc.name.clone(),
                        path: sc.path.clone(),
                        size: sc.size,
                        frames: sc.frames,
                        dynamic: sc.dynamic,
                        runs: Vec::new(),
                        reference,
                        disoccluded: Vec::new(),
                        seams: Vec::new(),
                        disoccluded_share: sc.disoccluded_share,
                        seam_share: sc.seam_share,
                        triangles: sc.triangles,
                        instances: sc.instances,
                        series: sc.series,
                        events: sc.events.clone(),
                    },
                    BTreeMap::new(),
                )
            });
            if entry.0.disoccluded.is_empty() {
                entry.0.disoccluded = from_run_lengths(&sc.disoccluded, pixels, &what)?;
                entry.0.seams = from_run_lengths(&sc.seams, pixels, &what)?;
            }
            for run in &sc.runs {
                let who = format!("{what}, {} seed {}", run.label, run.seed);
                let key = RunKey {
                    scene,
                    method: label_index(&run.label)
                        .with_context(|| format!("{who}: no such method in the suite"))?,
                    seed: seed_index(run.seed)
                        .with_context(|| format!("{who}: no such seed in the suite"))?,
                };
                if split.get(&key) != Some(&shard.index) {
                    bail!("{who}: shard {shard} does not take this run (was the suite changed?)");
                }
                let records = frames
                    .remove(&(sc.name.clone(), run.label.clone(), run.seed))
                    .with_context(|| format!("{who}: no rows in results.csv"))?;
                let image = if run.seed == suite.seeds[0] {
                    let (w, h, px) = read_exr(&image_path(dir, &sc.name, &run.label))?;
                    if (w, h) != sc.size {
                        bail!("{who}: the image is {w}×{h}, the scene {}×{}", sc.size.0, sc.size.1);
                    }
                    px
                } else {
                    Vec::new()
                };
                taken.insert(key);
                entry.1.insert(
                    (key.method, key.seed),
                    Run {
                        label: run.label.clone(),
                        seed: run.seed,
                        frames: records,
                        warmup_ms: run.warmup_ms,
                        memory_bytes: run.memory_bytes,
                        overshading: run.overshading,
                        pool_use: run.pool_use,
                        image,
                    },
                );
            }
        }
        if let Some(((scene, label, seed), _)) = frames.into_iter().next() {
            bail!("{}: results.csv has rows of {scene} {label} seed {seed}, which shard.json does not list", dir.display());
        }
        if let Some(missing) =
            split.iter().find(|&(k, &s)| s == shard.index && !taken.contains(k)).map(|(k, _)| *k)
        {
            bail!(
                "{}: shard {shard} lacks the run of {} {} seed {} (an interrupted job?)",
                dir.display(),
                suite.scenes[missing.scene].path.display(),
                suite.methods[missing.method].label(),
                suite.seeds[missing.seed]
            );
        }
    }
    // As one run orders them: scenes in the suite's order, each scene's runs method by method,
    // seed by seed.
    let results = scenes
        .into_values()
        .map(|(mut r, runs)| {
            r.runs = runs.into_values().collect();
            r
        })
        .collect();
    Ok((suite, results, devices.join(" + ")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn suite(scenes: &[(u32, u32)], methods: usize, seeds: usize) -> Suite {
        let mut text = String::from("size = [8, 8]\nframes = 4\nreference_spp = 1\nseeds = [");
        text += &(1..=seeds).map(|s| s.to_string()).collect::<Vec<_>>().join(", ");
        text += "]\n";
        for (i, (size, frames)) in scenes.iter().enumerate() {
            text += &format!(
                "[[scene]]\npath = \"s{i}.toml\"\nsize = [{size}, {size}]\nframes = {frames}\n"
            );
        }
        for m in 0..methods {
            text += &format!("[[method]]\nmethod = \"pt\"\nlabel = \"m{m}\"\n");
        }
        Suite::parse(&text, Path::new("suite.toml"), false).unwrap()
    }

    #[test]
    fn every_run_goes_to_exactly_one_shard_and_the_loads_are_balanced() {
        let s = suite(&[(64, 24), (128, 24), (64, 48), (32, 8)], 5, 4);
        let groups = run_groups(&s);
        let runs: usize = groups.iter().map(|g| g.0.len()).sum();
        assert_eq!(runs, 4 * 5 * 4);
        for n in 1..=7 {
            let split = assign(&s, n);
            assert_eq!(split.len(), runs);
            let mut load = vec![0.0; n as usize];
            for (g, c) in &groups {
                // A scene's seed runs its methods in one process.
                assert!(g.iter().all(|k| split[k] == split[&g[0]]));
                load[split[&g[0]] as usize - 1] += c;
            }
            // Greedy in decreasing cost: no shard exceeds the mean by more than the largest group.
            let mean = load.iter().sum::<f64>() / n as f64;
            let largest = groups.iter().map(|g| g.1).fold(0.0, f64::max);
            assert!(load.iter().all(|&l| l <= mean + largest), "{n}: {load:?}");
            let union: BTreeSet<RunKey> =
                (1..=n).flat_map(|i| Shard { index: i, count: n }.runs(&s)).collect();
            assert_eq!(union.len(), runs);
            assert_eq!(assign(&s, n), split, "the split is the suite's alone");
        }
    }

    #[test]
    fn masks_survive_their_run_lengths() {
        for mask in
            [vec![], vec![true], vec![false, false], vec![true, true, false, true, false, false]]
        {
            assert_eq!(from_run_lengths(&run_lengths(&mask), mask.len(), "t").unwrap(), mask);
        }
        assert!(from_run_lengths(&[3, 1], 5, "t").is_err());
    }

    #[test]
    fn shard_names_parse_and_print_alike() {
        for s in ["1/1", "3/8"] {
            assert_eq!(s.parse::<Shard>().unwrap().to_string(), s);
        }
        for bad in ["", "1", "1/0", "2/1", "a/b", "1/2/3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
