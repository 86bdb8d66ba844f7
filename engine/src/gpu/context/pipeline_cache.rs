//! The context's `VkPipelineCache`, kept on disk between runs: one file per device (vendor,
//! device id, pipeline-cache UUID), loaded when the context is made and written back when it
//! goes. Where a driver compiles at pipeline creation, a warm file makes the first frame cost
//! what a steady one does; within a process the cache also shares the compiled code of identical
//! pipelines (e.g. one node's pipeline in several graphs).
//!
//! The file lives in `SHADEL_PIPELINE_CACHE` when set (a folder; `off` or empty: memory only),
//! else `$XDG_CACHE_HOME/shadel/` or `~/.cache/shadel/`, named `pipelines-VENDOR-DEVICE-UUID.bin`.
//! It is framed (magic, length, checksum) and written atomically; a file that is damaged,
//! truncated or made by another driver is ignored with a warning, never handed to the driver.

use std::path::{Path, PathBuf};

use ash::vk;
use shadel_scene::hashing::checksum;

const MAGIC: &[u8; 8] = b"SHDLPCv2";
const HEADER: usize = 8 + 8 + 8;

/// Where the cache of a device with these properties lives (None: memory only).
pub(crate) fn cache_path(props: &vk::PhysicalDeviceProperties) -> Option<PathBuf> {
    let dir = match std::env::var_os("SHADEL_PIPELINE_CACHE") {
        Some(v) if v.is_empty() || v == "off" => return None,
        Some(v) => PathBuf::from(v),
        None => std::env::var_os("XDG_CACHE_HOME")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?
            .join("shadel"),
    };
    let uuid: String = props.pipeline_cache_uuid.iter().map(|b| format!("{b:02x}")).collect();
    Some(dir.join(format!("pipelines-{:04x}-{:04x}-{uuid}.bin", props.vendor_id, props.device_id)))
}

/// The file's framing around the driver's data.
pub(crate) fn frame(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(data.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum(data).to_le_bytes());
    out.extend_from_slice(data);
    out
}

/// The driver's data in a cache file, if the file is whole and was made for this device
/// (Vulkan's own header: length ≥ 32, version ONE, vendor, device, UUID); else why not.
pub(crate) fn unframe<'a>(
    file: &'a [u8],
    props: &vk::PhysicalDeviceProperties,
) -> Result<&'a [u8], String> {
    if file.len() < HEADER || &file[..8] != MAGIC {
        return Err("not a shadel pipeline cache".into());
    }
    let len = u64::from_le_bytes(file[8..16].try_into().unwrap()) as usize;
    let sum = u64::from_le_bytes(file[16..24].try_into().unwrap());
    let data = &file[HEADER..];
    if data.len() != len {
        return Err(format!("truncated ({} of {len} bytes)", data.len()));
    }
    if checksum(data) != sum {
        return Err("checksum mismatch".into());
    }
    let word =
        |i: usize| data.get(4 * i..4 * i + 4).map(|w| u32::from_le_bytes(w.try_into().unwrap()));
    let header_ok = word(0).is_some_and(|n| n >= 32)
        && word(1) == Some(vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32)
        && word(2) == Some(props.vendor_id)
        && word(3) == Some(props.device_id)
        && data.get(16..32) == Some(&props.pipeline_cache_uuid[..]);
    if !header_ok {
        return Err("made by another device or driver".into());
    }
    Ok(data)
}

/// Makes the context's cache, seeded from `path` when it holds a valid cache for this device.
pub(crate) fn create(
    device: &ash::Device,
    props: &vk::PhysicalDeviceProperties,
    path: Option<&Path>,
) -> vk::PipelineCache {
    let file = path.and_then(|p| std::fs::read(p).ok());
    let seed = match (&file, path) {
        (Some(bytes), Some(p)) => match unframe(bytes, props) {
            Ok(data) => {
                log::info!("pipeline cache: {} ({} KiB)", p.display(), data.len() / 1024);
                data
            }
            Err(why) => {
                log::warn!("pipeline cache {} ignored: {why}", p.display());
                &[][..]
            }
        },
        _ => &[][..],
    };
    // SAFETY: the parent device (or instance) is live and the create info is complete and outlives
    // the call; the new object is owned and destroyed by the value made here.
    let make = |data: &[u8]| unsafe {
        device
            .create_pipeline_cache(&vk::PipelineCacheCreateInfo::default().initial_data(data), None)
    };
    // A driver that still refuses the data gets an empty cache (and without one, none at all).
    make(seed).or_else(|_| make(&[])).unwrap_or(vk::PipelineCache::null())
}

/// Writes the cache back (atomically). Failures only warn: the cache is an optimization.
pub(crate) fn save(device: &ash::Device, cache: vk::PipelineCache, path: Option<&Path>) {
    let (Some(path), false) = (path, cache == vk::PipelineCache::null()) else { return };
    // SAFETY: the cache was created on this live device and no pipeline is being created from it
    // now.
    let data = match unsafe { device.get_pipeline_cache_data(cache) } {
        Ok(d) if !d.is_empty() => d,
        _ => return,
    };
    let written = path
        .parent()
        .map_or(Ok(()), std::fs::create_dir_all)
        .and_then(|_| shadel_scene::atomic_file::write(path, &frame(&data)));
    if let Err(e) = written {
        log::warn!("pipeline cache {} not written: {e}", path.display());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn props() -> vk::PhysicalDeviceProperties {
        vk::PhysicalDeviceProperties {
            vendor_id: 0x10005,
            device_id: 7,
            pipeline_cache_uuid: [3; 16],
            ..Default::default()
        }
    }

    fn driver_data(p: &vk::PhysicalDeviceProperties) -> Vec<u8> {
        let mut d = Vec::new();
        for w in [32u32, 1, p.vendor_id, p.device_id] {
            d.extend_from_slice(&w.to_le_bytes());
        }
        d.extend_from_slice(&p.pipeline_cache_uuid);
        d.extend_from_slice(b"compiled code");
        d
    }

    #[test]
    fn round_trip_and_every_refusal() {
        let p = props();
        let data = driver_data(&p);
        let file = frame(&data);
        assert_eq!(unframe(&file, &p).unwrap(), &data[..]);
        assert!(unframe(&file[..file.len() - 1], &p).unwrap_err().contains("truncated"));
        let mut flipped = file.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert!(unframe(&flipped, &p).unwrap_err().contains("checksum"));
        assert!(unframe(b"garbage", &p).unwrap_err().contains("not a shadel"));
        let other = vk::PhysicalDeviceProperties { device_id: 8, ..p };
        assert!(unframe(&file, &other).unwrap_err().contains("another device"));
        let other_uuid = vk::PhysicalDeviceProperties { pipeline_cache_uuid: [4; 16], ..p };
        assert!(unframe(&file, &other_uuid).unwrap_err().contains("another device"));
    }
}
